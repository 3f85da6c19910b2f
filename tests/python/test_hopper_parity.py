"""hopper.fmu against pybullet 3.2.7's HopperBulletEnv-v0 (the oracle of the task).

The FMU drives Bullet 3.26 (vendored by rsbullet_sys) through the same C API calls, in the
same order, as pybullet_envs does with pybullet 3.2.7's Bullet, both in double precision, and
rounds to float32 where pybullet_envs does. Measured here the two are bit-identical for
1000 steps. The asserted tolerance, 1e-4 absolute per observation and reward component
(~100 float32 ulps at |x| ~ 1), is what the task promises across Bullet versions and
compilers: a different float order in Bullet (3.26 vs 3.2.7 solver changes, another
compiler's contraction choices) shows up first as last-bit differences that chaotic contact
dynamics then amplify over hundreds of steps, which is why long-run drift is reported, not
asserted.
"""
import numpy as np
import pytest

from hopper_drivers import COMPONENTS, FmuHopper, PybulletHopper

REFERENCE_Q = (-0.08912798874984336, 0.09307818744846408, 0.026538189116820654)
REFERENCE_OBS0 = [0, 0, 1, 0, 0, 0, 0, -0, 0.931911, 0, 1.071106, 0, 0.033789, 0, 0]
# Steps 1-4 of the spec's reference table (step 0's progress there used pybullet's first-reset
# potential over 10 parts; from the second reset on pybullet, like the FMU, uses 11).
REFERENCE_ROWS = {
    1: (0.799838, 1, 0.108255, -0.208417, -0.1),
    2: (1.632524, 1, 1.013548, -0.281024, -0.1),
    3: (1.893808, 1, 1.294021, -0.300213, -0.1),
    4: (2.402949, 1, 1.85763, -0.354681, -0.1),
}
REFERENCE_OBS4 = [-0.042524, 0, 1, -0.226029, 0, -0.387562, 0, -0.15991, 1.00075, -0.005947, 0.620766,
                  -1.160309, 0.666443, 0.809776, 1]
# The spec's "torso COM after step 4", (0.047584, 0, 1.207476), is pybullet's robot.body_xyz: the
# parts' mean x and the torso's z. The FMU's torso.x is the torso's own x (robot.body_real_xyz).
REFERENCE_MEAN_X4, REFERENCE_TORSO_Z4 = 0.047584, 1.207476
TOLERANCE = 1e-4


@pytest.fixture(scope="module")
def pair(hopper_fmu):
    pb, fmu = PybulletHopper(seed=0), FmuHopper(hopper_fmu)
    yield pb, fmu
    pb.close()
    fmu.close()


def test_reference_run_of_the_spec(pair):
    pb, fmu = pair
    obs = fmu.reset(angles=REFERENCE_Q)
    np.testing.assert_allclose(obs, REFERENCE_OBS0, atol=1e-6)
    for step in range(5):
        obs, components, terminated = fmu.step([0.5, -0.3, 0.2])
        assert not terminated
        if step in REFERENCE_ROWS:
            total, *expected = REFERENCE_ROWS[step]
            np.testing.assert_allclose(components, expected, atol=1e-6)
            assert abs(components.sum() - total) < 1e-6
    np.testing.assert_allclose(obs, REFERENCE_OBS4, atol=1e-6)
    pb.reset(REFERENCE_Q)
    for _ in range(5):
        pb.step([0.5, -0.3, 0.2])
    assert abs(pb.env.robot.body_xyz[0] - REFERENCE_MEAN_X4) < 1e-6
    torso_x, torso_z = fmu.session.get("torso.x", "torso.z")
    assert abs(torso_z - REFERENCE_TORSO_Z4) < 1e-6
    assert torso_x == pb.env.robot.body_real_xyz[0]


def test_first_50_steps_agree_with_pybullet(pair):
    pb, fmu = pair
    rng = np.random.default_rng(1)
    worst_obs = np.zeros(15)
    worst_components = np.zeros(4)
    for episode in range(4):
        obs_pb = pb.reset()
        obs_fmu = fmu.reset(angles=pb.angles())
        np.testing.assert_allclose(obs_fmu, obs_pb, atol=1e-6)
        for _ in range(50):
            action = rng.uniform(-1, 1, 3)
            (o1, c1, d1), (o2, c2, d2) = pb.step(action), fmu.step(action)
            worst_obs = np.maximum(worst_obs, np.abs(o1 - o2))
            worst_components = np.maximum(worst_components, np.abs(c1 - c2))
            assert d1 == d2
            if d1:
                break
    print("\nworst |obs difference| per observation:", np.array2string(worst_obs, precision=2))
    print("worst |reward component difference|:", dict(zip(COMPONENTS, worst_components.round(9))))
    assert worst_obs.max() < TOLERANCE
    assert worst_components.max() < TOLERANCE


def _random_episodes(env, n, seed, reset):
    rng = np.random.default_rng(seed)
    lengths, returns = [], []
    for episode in range(n):
        reset(env, episode)
        total, length = 0.0, 0
        while length < 1000:
            _, components, done = env.step(rng.uniform(-1, 1, 3))
            total += components.sum()
            length += 1
            if done:
                break
        lengths.append(length)
        returns.append(total)
    return np.array(lengths), np.array(returns)


def test_random_action_episodes_match_in_length_and_return(pair):
    pb, fmu = pair
    n = 200
    len_pb, ret_pb = _random_episodes(pb, n, 2, lambda env, i: env.reset())
    len_fmu, ret_fmu = _random_episodes(fmu, n, 3, lambda env, i: env.reset(seed=i))
    print(f"\nrandom actions, {n} episodes each: pybullet length {len_pb.mean():.2f} return {ret_pb.mean():.3f}; "
          f"FMU length {len_fmu.mean():.2f} return {ret_fmu.mean():.3f}")
    assert abs(len_fmu.mean() / len_pb.mean() - 1) < 0.05
    assert abs(ret_fmu.mean() / ret_pb.mean() - 1) < 0.05


def test_report_1000_step_drift(pair):
    """Drift of a 1000-step trajectory under a smooth open-loop action (reported; not asserted)."""
    pb, fmu = pair
    pb.reset()
    fmu.reset(angles=pb.angles())
    drift = []
    for k in range(1000):
        action = 0.8 * np.sin(0.05 * k + np.array([0.0, 2.0, 4.0]))
        (o1, _, _), (o2, _, _) = pb.step(action), fmu.step(action)
        drift.append(np.abs(o1 - o2).max())
    drift = np.array(drift)
    first = int(np.argmax(drift > 1e-4)) if (drift > 1e-4).any() else None
    print(f"\n1000-step drift: max |obs diff| at steps 50/200/500/1000 = "
          f"{drift[49]:.2e}/{drift[199]:.2e}/{drift[499]:.2e}/{drift[999]:.2e}; first step beyond 1e-4: {first}")
