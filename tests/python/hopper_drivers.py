"""The two Hoppers side by side: pybullet's HopperBulletEnv-v0 and our hopper.fmu (through FMPy).

Both drivers offer the same three calls: reset(seed or joint angles), step(action) returning
(observation, reward components, terminated), so the parity tests read as one loop.
"""
import contextlib
import importlib.util
import pathlib
import shutil
import sys
import tempfile
import types

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

COMPONENTS = ("alive", "progress", "electricity", "joints_at_limit")


def _import_pybullet_envs():
    """Imports pybullet_envs' Hopper without gym (its package __init__ needs old gym)."""
    if "pybullet_envs.gym_locomotion_envs" in sys.modules:
        return sys.modules["pybullet_envs.gym_locomotion_envs"]
    spec = importlib.util.find_spec("pybullet")
    site = pathlib.Path(spec.origin).parent
    package = types.ModuleType("pybullet_envs")
    package.__path__ = [str(site / "pybullet_envs")]
    sys.modules["pybullet_envs"] = package
    if "gym" not in sys.modules:
        gym = types.ModuleType("gym")
        gym.__version__ = "0.21.0"
        spaces = types.ModuleType("gym.spaces")
        utils = types.ModuleType("gym.utils")
        seeding = types.ModuleType("gym.utils.seeding")

        class Box:
            def __init__(self, low, high, dtype=np.float32):
                self.low, self.high, self.shape = low, high, np.shape(low)

        class Env:
            metadata = {}

        def np_random(seed=None):
            return np.random.RandomState(seed), seed

        spaces.Box, gym.Env, gym.spaces, gym.utils = Box, Env, spaces, utils
        seeding.np_random, utils.seeding = np_random, seeding
        sys.modules.update({"gym": gym, "gym.spaces": spaces, "gym.utils": utils, "gym.utils.seeding": seeding})
    if importlib.util.find_spec("pkg_resources") is None:
        # pybullet_envs imports parse_version from pkg_resources, which setuptools >= 81 no longer ships.
        from packaging.version import Version

        shim = types.ModuleType("pkg_resources")
        shim.parse_version = Version
        sys.modules["pkg_resources"] = shim
    sys.path.insert(0, str(site / "pybullet_envs"))
    import pybullet_envs.gym_locomotion_envs as envs

    return envs


class PybulletHopper:
    """pybullet's own HopperBulletEnv-v0."""

    def __init__(self, seed=0):
        envs = _import_pybullet_envs()
        self.env = envs.HopperBulletEnv()
        self.env.seed(seed)
        self.env.reset()  # the first reset's potential counts 10 parts; later ones 11

    def reset(self, angles=None):
        obs = self.env.reset()
        if angles is not None:
            robot = self.env.robot
            for joint, q in zip(robot.ordered_joints, angles):
                joint.reset_current_position(q, 0)
            robot.initial_z = None
            obs = robot.calc_state()
            self.env.potential = robot.calc_potential()
        return np.asarray(obs, dtype=np.float64)

    def angles(self):
        return [j.get_position() for j in self.env.robot.ordered_joints]

    def step(self, action):
        obs, _, done, _ = self.env.step(np.asarray(action, dtype=np.float64))
        return np.asarray(obs, dtype=np.float64), np.asarray(self.env.rewards[:4]), bool(done)

    def torso(self):
        return np.asarray(self.env.robot.body_real_xyz)

    def close(self):
        self.env.close()


class FmuSession:
    """One FMU instance driven through FMPy, by variable name."""

    def __init__(self, fmu_path):
        self.dir = tempfile.mkdtemp()
        md = read_model_description(str(fmu_path))
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.types = {v.name: v.type for v in md.modelVariables}
        extract(str(fmu_path), self.dir)
        self.fmu = FMU2Slave(guid=md.guid, unzipDirectory=self.dir,
                             modelIdentifier=md.coSimulation.modelIdentifier, instanceName="test")
        self.fmu.instantiate()
        self.time = 0.0
        self.fresh = True

    def start(self, seed, **parameters):
        if not self.fresh:
            self.fmu.reset()
        self.fresh = False
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.setInteger([self.vr["seed"]], [seed])
        for name, value in parameters.items():
            self.fmu.setReal([self.vr[name]], [value])
        self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()
        self.time = 0.0

    def get(self, *names):
        return self.fmu.getReal([self.vr[n] for n in names])

    def step(self, inputs, h):
        self.fmu.setReal([self.vr[n] for n in inputs], list(inputs.values()))
        self.fmu.doStep(currentCommunicationPoint=self.time, communicationStepSize=h)
        self.time += h

    def close(self):
        self.fmu.terminate()
        self.fmu.freeInstance()
        shutil.rmtree(self.dir, ignore_errors=True)


@contextlib.contextmanager
def fmu_session(fmu_path):
    session = FmuSession(fmu_path)
    try:
        yield session
    finally:
        session.close()


class FmuHopper:
    """Our hopper.fmu, driven as any FMI 2.0 host would."""

    ANGLES = ("joint.thigh_angle", "joint.leg_angle", "joint.foot_angle")

    def __init__(self, fmu_path):
        self.session = FmuSession(fmu_path)
        names = self.session.vr
        self.observations = [n for n in names if n.startswith("obs.")]
        self.components = [f"reward.{c}" for c in COMPONENTS]

    def reset(self, seed=0, angles=None, noise_scale=0.1):
        parameters = {"noise_scale": noise_scale}
        if angles is not None:
            parameters = {"noise_scale": 0.0, **dict(zip(("initial.thigh_angle", "initial.leg_angle", "initial.foot_angle"), angles))}
        self.session.start(seed, **parameters)
        self.steps = 0
        return np.asarray(self.session.get(*self.observations))

    def angles(self):
        return self.session.get(*self.ANGLES)

    def step(self, action):
        commands = dict(zip(("thigh_torque", "leg_torque", "foot_torque"), (float(a) for a in action)))
        # Time as k * h, never accumulated.
        self.session.time = self.steps * 0.0165
        self.session.step(commands, 0.0165)
        self.steps += 1
        obs = np.asarray(self.session.get(*self.observations))
        components = np.asarray(self.session.get(*self.components))
        terminated = bool(self.session.fmu.getBoolean([self.session.vr["terminated"]])[0])
        return obs, components, terminated

    def close(self):
        self.session.close()
