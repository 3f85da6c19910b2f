"""The Model Exchange oscillator (trainer/fmu-env/tests/c/oscillator.c): a learned policy against
zero force and a hand-tuned PD controller, on held-out starting states.

    python3 benchmarks/model_exchange_vs_fmpy.py --build-only target/me-fmus
    trainer fit target/me-fmus/oscillator.fmu --seed 1 --total-steps 30000 --run-dir runs/oscillator-me-seed1
    trainer export runs/oscillator-me-seed1 --checkpoint best -o runs/oscillator-me-seed1/best.fpol
    python3 benchmarks/oscillator_controllers.py target/me-fmus/oscillator.fmu runs/oscillator-me-seed1/best.fpol

Each controller runs the 200-step episodes of seeds 1000-1099 (the test seeds; `trainer fit`
validates on 1e9 + i) through fmu_sac.FmuEnv; the policy acts through fmu_sac.Policy, the same
bits as `trainer eval`. The PD gains (u = -(x + v), clipped to the force range) were set by hand
from the model's equations, not tuned on any seed.
"""

import argparse

import numpy as np

import fmu_sac

SEEDS = range(1000, 1100)


def zero(observation):
    return np.zeros(1)


def pd(observation):
    x, v = observation
    return np.clip([-(x + v)], -1.0, 1.0)


def episode_return(env, controller, seed):
    observation, _ = env.reset(seed=seed)
    total = 0.0
    while True:
        observation, reward, terminated, truncated, _ = env.step(controller(observation))
        total += reward
        if terminated or truncated:
            return total


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("fmu")
    parser.add_argument("policy")
    args = parser.parse_args()
    policy = fmu_sac.Policy(args.policy)
    env = fmu_sac.FmuEnv(args.fmu)
    controllers = [
        ("zero force", zero),
        ("PD, u = -(x + v) clipped", pd),
        ("SAC policy (%s)" % args.policy, lambda observation: policy.act(observation.astype(np.float32)).astype(np.float64)),
    ]
    print("| controller | mean return ± std over seeds 1000-1099 | worst |")
    print("|---|---|---|")
    for name, controller in controllers:
        returns = np.array([episode_return(env, controller, seed) for seed in SEEDS])
        print("| %s | %.2f ± %.2f | %.2f |" % (name, returns.mean(), returns.std(), returns.min()))
    env.close()


if __name__ == "__main__":
    main()
