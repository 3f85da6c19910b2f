"""The controller FMUs (`trainer export-fmu`, `trainer export RUN --fmu`) under FMPy, a master we
did not write: validation, simulation with inputs (outputs are policy_act's bits), the closed loop
with hopper.fmu (returns equal `trainer eval`'s golden returns bit for bit), and a mismatched
archive refused by fmi2Instantiate with the reason logged."""
import ctypes
import json
import os
import pathlib
import shutil
import subprocess
import tempfile

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi2 import FMU2Slave
from fmpy.validation import validate_fmu

from conftest import ROOT
from hopper_drivers import FmuSession

RELEASE = pathlib.Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target")) / "release"
POLICIES = ROOT / "models" / "hopper" / "policies"
HOPPER_STEP = 0.0165
MAX_STEPS = 1000  # trainer eval's episode limit (HopperBulletEnv-v0's)


def trainer(*args):
    binary = RELEASE / "trainer"
    if not binary.exists():
        pytest.fail(f"{binary} is missing: run `cargo xtask fmu` (it builds the workspace) first")
    done = subprocess.run([str(binary), *map(str, args)], capture_output=True, text=True)
    assert done.returncode == 0, f"trainer {args}: {done.stderr}"
    return done.stdout


@pytest.fixture(scope="module")
def scratch():
    path = pathlib.Path(tempfile.mkdtemp())
    yield path
    shutil.rmtree(path, ignore_errors=True)


@pytest.fixture(scope="module")
def hopper_controller(scratch, hopper_fmu):
    out = scratch / "hopper-controller.fmu"
    trainer("export-fmu", POLICIES / "hopper-sac.fpol", "--plant", hopper_fmu, "--out", out)
    return out


@pytest.fixture(scope="module")
def pendulum_run(scratch, pendulum_fmu):
    """A short pendulum training run, exported as a policy file and a controller FMU."""
    run = scratch / "pendulum-run"
    trainer("fit", pendulum_fmu, "--run-dir", run, "--total-steps", 600, "--warmup-steps", 300, "--eval-interval", 0)
    trainer("export", run, "--fmu", run / "controller.fmu")
    return run


class PolicyAct:
    """policy_act through the C ABI of policy-ffi (target/release/libpolicy_ffi.so)."""

    def __init__(self, policy):
        self.lib = ctypes.CDLL(str(RELEASE / "libpolicy_ffi.so"))
        self.handle = ctypes.c_void_p()
        assert self.lib.policy_load_file(str(policy).encode(), ctypes.byref(self.handle)) == 0

    def __call__(self, observation, actions):
        obs = (ctypes.c_float * len(observation))(*observation)
        out = (ctypes.c_float * actions)()
        assert self.lib.policy_act(self.handle, obs, len(observation), out, actions) == 0
        return np.array(list(out), dtype=np.float64)

    def close(self):
        assert self.lib.policy_free(self.handle) == 0


def controller_path(name, request):
    if name == "hopper":
        return request.getfixturevalue("hopper_controller"), POLICIES / "hopper-sac.fpol"
    run = request.getfixturevalue("pendulum_run")
    return run / "controller.fmu", run / "policy.bin"


@pytest.mark.parametrize("name", ["hopper", "pendulum"])
def test_fmpy_validate_reports_no_problems(name, request):
    fmu, _ = controller_path(name, request)
    assert validate_fmu(str(fmu)) == []


@pytest.mark.parametrize("name", ["hopper", "pendulum"])
def test_fmpy_simulates_with_inputs_and_the_outputs_are_policy_acts_bits(name, request):
    fmu, policy = controller_path(name, request)
    md = read_model_description(str(fmu))
    inputs = [v.name for v in md.modelVariables if v.causality == "input"]
    outputs = [v.name for v in md.modelVariables if v.causality == "output"]
    h = float(md.defaultExperiment.stepSize)
    # piecewise-constant inputs, one value per sample period, f32 values as a plant gives them
    rng = np.random.default_rng(0)
    steps = 20
    values = rng.uniform(-2, 2, size=(steps, len(inputs))).astype(np.float32).astype(np.float64)
    times = np.repeat(np.arange(steps) * h, 2)[1:]  # each value holds over [k h, (k + 1) h)
    rows = np.repeat(values, 2, axis=0)[:-1]
    signals = np.array([(t, *row) for t, row in zip(times, rows)],
                       dtype=[("time", np.float64)] + [(n, np.float64) for n in inputs])
    result = simulate_fmu(str(fmu), start_time=0.0, stop_time=(steps - 1) * h, output_interval=h,
                          input=signals, output=outputs)
    act = PolicyAct(policy)
    try:
        for k in range(1, steps):
            # the output at (k) h is the action for the inputs held during the step from (k - 1) h
            expected = act(values[k - 1], len(outputs))
            measured = np.array([result[n][k] for n in outputs])
            assert measured.tobytes() == expected.tobytes(), f"row {k}"
    finally:
        act.close()


class Controller:
    """The controller FMU driven by FMPy, one sample period per step."""

    def __init__(self, path):
        self.dir = tempfile.mkdtemp()
        md = read_model_description(str(path))
        extract(str(path), self.dir)
        self.inputs = [v.valueReference for v in md.modelVariables if v.causality == "input"]
        self.outputs = [v.valueReference for v in md.modelVariables if v.causality == "output"]
        self.h = float(md.defaultExperiment.stepSize)
        self.fmu = FMU2Slave(guid=md.guid, unzipDirectory=self.dir,
                             modelIdentifier=md.coSimulation.modelIdentifier, instanceName="controller")
        self.fmu.instantiate()
        self.fresh = True

    def start(self, observation):
        """A new episode whose first actions are computed from `observation` at initialisation."""
        if not self.fresh:
            self.fmu.reset()
        self.fresh = False
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        self.fmu.setReal(self.inputs, list(observation))
        self.fmu.exitInitializationMode()

    def outputs_now(self):
        return self.fmu.getReal(self.outputs)

    def step(self, k, observation):
        self.fmu.setReal(self.inputs, list(observation))
        self.fmu.doStep(currentCommunicationPoint=k * self.h, communicationStepSize=self.h)
        return self.fmu.getReal(self.outputs)

    def close(self):
        self.fmu.terminate()
        self.fmu.freeInstance()
        shutil.rmtree(self.dir, ignore_errors=True)


def closed_loop(plant, controller, seed, order="sequential"):
    """One episode as `trainer eval` runs it. "sequential": the controller steps first and the
    plant gets its fresh outputs (what `trainer eval` does); "parallel": both step from the same
    exchange at t_k (a Jacobi master), so the plant gets the actions of the previous observation."""
    names = plant.vr
    observations = [n for n in names if n.startswith("obs.")]
    torques = [names[n] for n in ("thigh_torque", "leg_torque", "foot_torque")]
    plant.start(seed)
    observation = plant.get(*observations)
    controller.start(observation)
    action = controller.outputs_now()
    ret, length = 0.0, 0
    while length < MAX_STEPS:
        if order == "sequential":
            action = controller.step(length, observation)
        plant.fmu.setReal(torques, list(action))
        if order == "parallel":
            action = controller.step(length, observation)
        plant.fmu.doStep(currentCommunicationPoint=length * HOPPER_STEP, communicationStepSize=HOPPER_STEP)
        length += 1
        observation = plant.get(*observations)
        ret += plant.get("reward")[0]
        if plant.fmu.getBoolean([names["terminated"]])[0]:
            break
    return ret, length


def test_closed_loop_under_fmpy_equals_the_golden_evaluation_bit_for_bit(hopper_fmu, hopper_controller):
    golden = json.loads((POLICIES / "hopper-sac.golden.json").read_text())["episodes"]
    plant, controller = FmuSession(hopper_fmu), Controller(hopper_controller)
    try:
        measured = [closed_loop(plant, controller, e["seed"]) for e in golden]
    finally:
        controller.close()
        plant.close()
    # equal floats are equal bits (no NaN here); repr is the shortest round trip, as in the JSON
    assert [(repr(r), n) for r, n in measured] == [(repr(e["return"]), e["length"]) for e in golden]


def test_an_archive_whose_policy_was_swapped_is_refused_with_the_reason_logged(hopper_controller, pendulum_run, capsys):
    md = read_model_description(str(hopper_controller))
    unzipped = tempfile.mkdtemp()
    try:
        extract(str(hopper_controller), unzipped)
        shutil.copy(pendulum_run / "policy.bin", pathlib.Path(unzipped) / "resources" / "policy.fpol")
        fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipped,
                        modelIdentifier=md.coSimulation.modelIdentifier, instanceName="swapped")
        with pytest.raises(Exception, match="Failed to instantiate"):
            fmu.instantiate()
        fmu.freeLibrary()
    finally:
        shutil.rmtree(unzipped, ignore_errors=True)
    assert "fmi2Instantiate: GUID mismatch" in capsys.readouterr().out


if __name__ == "__main__":
    # python3 tests/python/test_controller_fmu.py: the shipped Hopper policy's returns under the two
    # master orders, beside the golden `trainer eval` (needs target/fmu/hopper.fmu and the trainer).
    from conftest import FMU_DIR

    scratch_dir = pathlib.Path(tempfile.mkdtemp())
    path = scratch_dir / "hopper-controller.fmu"
    trainer("export-fmu", POLICIES / "hopper-sac.fpol", "--plant", FMU_DIR / "hopper.fmu", "--out", path)
    golden = json.loads((POLICIES / "hopper-sac.golden.json").read_text())["episodes"]
    plant, controller = FmuSession(FMU_DIR / "hopper.fmu"), Controller(path)
    print("| seed | trainer eval | sequential master | parallel (Jacobi) master | its length |")
    print("|---|---|---|---|---|")
    rows = []
    for e in golden:
        (s_ret, _), (p_ret, p_len) = (closed_loop(plant, controller, e["seed"], o) for o in ("sequential", "parallel"))
        rows.append((e["return"], s_ret, p_ret))
        print(f"| {e['seed']} | {e['return']:.3f} | {s_ret:.3f} | {p_ret:.3f} | {p_len} |")
    means = [float(np.mean(column)) for column in zip(*rows)]
    print(f"| mean | {means[0]:.3f} | {means[1]:.3f} | {means[2]:.3f} | |")
    controller.close()
    plant.close()
    shutil.rmtree(scratch_dir, ignore_errors=True)
