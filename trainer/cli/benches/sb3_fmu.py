"""Stable-Baselines3 SAC on an FMU through FMPy + gymnasium: the anchor of `trainer bench`.

Prints one JSON line: training steps/s (wall and per CPU-second of this process) after warm-up
with the report's Table 1 settings
(Adam 3e-4, gamma 0.99, buffer 1e6, 2x256 ReLU, batch 256, tau 0.005, one gradient step per
environment step), and the FMU's raw steps/s through this wrapper.

    pip install stable-baselines3 gymnasium fmpy   # (torch comes with stable-baselines3)
    python3 sb3_fmu.py target/fmu/hopper.fmu --steps 2000 --warmup 1000
"""

import argparse
import json
import os
import shutil
import sys
import time
import tomllib
import zipfile

import gymnasium as gym
import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave


class FmuEnv(gym.Env):
    """The FMU as a gymnasium environment, bound like fmu-env's default rules: Real inputs are
    the actions (scaled from [-1, 1] to [min, max]), Real outputs other than `reward` are the
    observations unless the FMU's resources/rl_binding.toml lists them, Boolean `terminated`,
    Integer parameter `seed`, DefaultExperiment step size and stop time."""

    def __init__(self, path):
        md = read_model_description(path)
        self.dir = extract(path)
        variables = {v.name: v for v in md.modelVariables}
        with zipfile.ZipFile(path) as z:
            names = z.namelist()
            binding = tomllib.loads(z.read("resources/rl_binding.toml").decode()) if "resources/rl_binding.toml" in names else {}
        inputs = [v for v in md.modelVariables if v.causality == "input" and v.type == "Real"]
        obs_names = binding.get("observations") or [
            v.name for v in md.modelVariables if v.causality == "output" and v.type == "Real" and v.name != "reward"
        ]
        self.action_vrs = [v.valueReference for v in inputs]
        self.low = np.array([float(v.min) for v in inputs])
        self.high = np.array([float(v.max) for v in inputs])
        self.obs_vrs = [variables[n].valueReference for n in obs_names]
        self.reward_vr = variables["reward"].valueReference
        self.terminated_vr = variables["terminated"].valueReference if "terminated" in variables else None
        self.seed_vr = variables["seed"].valueReference if "seed" in variables else None
        exp = md.defaultExperiment
        self.h = float(exp.stepSize)
        self.t0 = float(exp.startTime or 0.0)
        self.max_steps = round((float(exp.stopTime) - self.t0) / self.h)
        self.fmu = FMU2Slave(guid=md.guid, unzipDirectory=self.dir,
                             modelIdentifier=md.coSimulation.modelIdentifier, instanceName="sb3")
        self.fmu.instantiate()
        self.fresh = True
        self.action_space = gym.spaces.Box(-1.0, 1.0, (len(inputs),), np.float32)
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (len(obs_names),), np.float32)
        self.episode_seed = 0

    def _obs(self):
        return np.array(self.fmu.getReal(self.obs_vrs), dtype=np.float32)

    def reset(self, seed=None, options=None):
        super().reset(seed=seed)
        if seed is not None:
            self.episode_seed = seed
        if not self.fresh:
            self.fmu.reset()
        self.fresh = False
        if self.seed_vr is not None:
            self.fmu.setInteger([self.seed_vr], [self.episode_seed % 2**31])
        self.episode_seed += 1
        self.fmu.setupExperiment(startTime=self.t0)
        self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()
        self.t, self.steps = self.t0, 0
        return self._obs(), {}

    def step(self, action):
        a = np.clip(np.asarray(action, dtype=np.float64), -1.0, 1.0)
        self.fmu.setReal(self.action_vrs, list(self.low + (a + 1.0) * 0.5 * (self.high - self.low)))
        self.fmu.doStep(currentCommunicationPoint=self.t, communicationStepSize=self.h)
        self.t += self.h
        self.steps += 1
        reward = self.fmu.getReal([self.reward_vr])[0]
        terminated = bool(self.fmu.getBoolean([self.terminated_vr])[0]) if self.terminated_vr is not None else False
        return self._obs(), reward, terminated, self.steps >= self.max_steps, {}

    def close(self):
        self.fmu.terminate()
        self.fmu.freeInstance()
        shutil.rmtree(self.dir, ignore_errors=True)


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("fmu")
    parser.add_argument("--steps", type=int, default=2000, help="timed training steps after warm-up")
    parser.add_argument("--warmup", type=int, default=1000, help="random steps before learning (untimed)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--threads", type=int, default=0, help="torch threads (0: torch's default)")
    parser.add_argument("--curve", help="also write step,return,length of every training episode to this CSV")
    args = parser.parse_args()

    import torch
    from stable_baselines3 import SAC
    from stable_baselines3.common.callbacks import BaseCallback

    if args.threads > 0:
        torch.set_num_threads(args.threads)
    env = FmuEnv(args.fmu)

    obs, _ = env.reset(seed=args.seed)
    start = time.perf_counter()
    raw_steps = 2000
    for _ in range(raw_steps):
        obs, r, term, trunc, _ = env.step(env.action_space.sample())
        if term or trunc:
            env.reset()
    env_steps_per_s = raw_steps / (time.perf_counter() - start)

    class Clock(BaseCallback):
        """Starts the clock after warm-up; records finished episodes for --curve."""

        def _on_training_start(self):
            self.ret, self.len = 0.0, 0
            self.curve = open(args.curve, "w") if args.curve else None
            if self.curve:
                self.curve.write("step,return,length\n")

        def _on_step(self):
            if self.num_timesteps == args.warmup:
                self.start, self.cpu_start = time.perf_counter(), time.process_time()
            self.ret += float(self.locals["rewards"][0])
            self.len += 1
            if self.locals["dones"][0]:
                if self.curve:
                    self.curve.write(f"{self.num_timesteps},{self.ret},{self.len}\n")
                    self.curve.flush()
                self.ret, self.len = 0.0, 0
            return True

    clock = Clock()
    model = SAC("MlpPolicy", env, learning_rate=3e-4, buffer_size=1_000_000, batch_size=256, tau=0.005,
                gamma=0.99, train_freq=1, gradient_steps=1, learning_starts=args.warmup,
                policy_kwargs=dict(net_arch=[256, 256]), seed=args.seed, device="cpu", verbose=0)
    model.learn(total_timesteps=args.warmup + args.steps, callback=clock)
    train_steps_per_s = args.steps / (time.perf_counter() - clock.start)
    train_steps_per_cpu_s = args.steps / (time.process_time() - clock.cpu_start)
    if clock.curve:
        clock.curve.close()
    print(json.dumps({"train_steps_per_s": train_steps_per_s, "train_steps_per_cpu_s": train_steps_per_cpu_s,
                      "env_steps_per_s": env_steps_per_s,
                      "torch_threads": torch.get_num_threads(), "sb3": __import__("stable_baselines3").__version__}))
    env.close()


if __name__ == "__main__":
    sys.exit(main())
