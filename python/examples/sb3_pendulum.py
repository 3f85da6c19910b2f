"""Stable-Baselines3 SAC on the Pendulum FMU through fmu_sac.FmuEnv (python/README.md's example)."""
import time

import fmu_sac
from stable_baselines3 import SAC

env = fmu_sac.FmuEnv("target/fmu/pendulum.fmu")
start = time.perf_counter()
model = SAC("MlpPolicy", env, seed=0, verbose=0).learn(total_timesteps=10_000)
returns = []
for seed in range(1000, 1010):  # held-out starting states
    obs, _ = env.reset(seed=seed)
    ret, done = 0.0, False
    while not done:
        obs, reward, terminated, truncated, _ = env.step(model.predict(obs, deterministic=True)[0])
        ret, done = ret + reward, terminated or truncated
    returns.append(ret)
print(f"10k steps in {time.perf_counter() - start:.0f} s; mean return over seeds 1000-1009: {sum(returns) / 10:.1f}")
