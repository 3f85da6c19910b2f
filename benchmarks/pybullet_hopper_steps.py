"""Anchor for `cargo run --release -p hopper-fmu --example steps_per_second`: pybullet's HopperBulletEnv-v0
control steps per second with random actions, with resets (at termination) and without.
Prints one JSON object."""
import json
import pathlib
import sys
import time

import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1] / "tests" / "python"))
from hopper_drivers import PybulletHopper  # noqa: E402


def measure(env, seconds, reset_on_done):
    rng = np.random.default_rng(0)
    env.reset()
    steps, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        _, _, done = env.step(rng.uniform(-1, 1, 3))
        steps += 1
        if done and reset_on_done:
            env.reset()
    return steps / (time.perf_counter() - start)


if __name__ == "__main__":
    seconds = float(sys.argv[1]) if len(sys.argv) > 1 else 3.0
    env = PybulletHopper()
    print(json.dumps({"with_resets": measure(env, seconds, True), "without_resets": measure(env, seconds, False)}))
