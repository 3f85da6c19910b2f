"""Steps/s of fmu_sac's FmuEnv and VectorEnv against FMPy driving the same FMU through a gymnasium
wrapper (the SB3 anchor's, trainer/cli/benches/sb3_fmu.py), random actions, one run, one table.

    python3 benchmarks/python_envs.py target/fmu/hopper.fmu --steps 20000
"""

import argparse
import pathlib
import platform
import sys
import time

import numpy as np

import fmu_sac

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1] / "trainer" / "cli" / "benches"))
from sb3_fmu import FmuEnv as FmpyEnv  # noqa: E402


def cpu_model() -> str:
    for line in pathlib.Path("/proc/cpuinfo").read_text().splitlines():
        if line.startswith("model name"):
            return line.split(":", 1)[1].strip()
    return platform.processor() or "unknown CPU"


def single(env, steps: int, rng) -> float:
    """Environment steps per second of one env with random actions (resets included)."""
    env.reset(seed=0)
    low, high = env.action_space.low, env.action_space.high
    actions = rng.uniform(low, high, size=(steps,) + low.shape).astype(np.float32)
    start = time.perf_counter()
    for action in actions:
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            env.reset()
    return steps / (time.perf_counter() - start)


def vector(path: str, num_envs: int, steps: int, rng) -> float:
    """Environment steps per second (all instances together) of a VectorEnv."""
    env = fmu_sac.VectorEnv(path, num_envs)
    env.reset(seed=0)
    space = env.action_space
    rounds = max(1, steps // num_envs)
    actions = rng.uniform(space.low, space.high, size=(rounds,) + space.shape).astype(np.float32)
    start = time.perf_counter()
    for action in actions:
        env.step(action)
    rate = rounds * num_envs / (time.perf_counter() - start)
    env.close()
    return rate


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("fmu")
    parser.add_argument("--steps", type=int, default=20000, help="timed steps per row")
    parser.add_argument("--instances", type=int, nargs="+", default=[1, 2, 4, 8])
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    print(f"CPU: {cpu_model()}; {args.fmu}, random actions, {args.steps} steps per row")
    print("| host | instances | env steps/s | vs FMPy |")
    print("|---|---|---|---|")
    fmpy = single(FmpyEnv(args.fmu), args.steps, rng)
    ours = single(fmu_sac.FmuEnv(args.fmu), args.steps, rng)
    print(f"| FMPy 0.3 + gymnasium (one Python call per FMI call) | 1 | {fmpy:.0f} | 1.00x |")
    print(f"| fmu_sac.FmuEnv (calling thread) | 1 | {ours:.0f} | {ours / fmpy:.2f}x |")
    for n in args.instances:
        rate = vector(args.fmu, n, args.steps, rng)
        print(f"| fmu_sac.VectorEnv (a Rust thread per instance, GIL released) | {n} | {rate:.0f} | {rate / fmpy:.2f}x |")


if __name__ == "__main__":
    main()
