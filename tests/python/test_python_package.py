"""The Python package fmu_sac (python/, built by maturin): gymnasium's own checker as the judge of
the environments, FMPy as an independent FMI host to compare rollouts with, and the shipped
policy's golden evaluation as the judge of Policy."""
import json
import pathlib
import shutil
import subprocess
import zipfile

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

try:
    import fmu_sac
except ImportError as error:  # a failure, not a skip: CI installs the package first
    raise ImportError("the package fmu_sac is not installed: pip install ./python") from error

from conftest import ROOT  # noqa: E402
from hopper_drivers import FmuHopper  # noqa: E402

POLICIES = ROOT / "models" / "hopper" / "policies"
FMU_ENV_TESTS = ROOT / "trainer" / "fmu-env" / "tests" / "c"


@pytest.fixture(scope="session")
def first_order3_fmu(tmp_path_factory) -> pathlib.Path:
    """fmu-env's FMI 3.0 test model (tests/c/first_order_fmi3.c and its XML), built here with gcc."""
    if shutil.which("cc") is None:
        pytest.fail("cc (gcc) is needed to build the FMI 3.0 test FMU")
    out = tmp_path_factory.mktemp("fmi3")
    library = out / "first_order3.so"
    subprocess.run(["cc", "-shared", "-fPIC", "-O2", "-o", str(library), str(FMU_ENV_TESTS / "first_order_fmi3.c"), "-lm"], check=True)
    path = out / "first_order3.fmu"
    binding = 'observations = ["x"]\nreward = "-(x^2) - 0.01 * u^2"\nmax_episode_steps = 20\n'
    with zipfile.ZipFile(path, "w") as archive:
        archive.write(FMU_ENV_TESTS / "first_order_fmi3.xml", "modelDescription.xml")
        archive.write(library, "binaries/x86_64-linux/first_order3.so")
        archive.writestr("resources/rl_binding.toml", binding)
    return path


@pytest.mark.parametrize("name", ["pendulum_fmu", "hopper_fmu", "first_order3_fmu"])
def test_gymnasiums_checker_passes(name, request):
    env = fmu_sac.FmuEnv(request.getfixturevalue(name))
    check_env(env, skip_render_check=True)
    env.close()


def test_spaces_come_from_the_binding(hopper_fmu, first_order3_fmu):
    env = fmu_sac.FmuEnv(hopper_fmu)
    assert env.observation_space.shape == (15,) and env.observation_space.dtype == np.float32
    assert env.action_space.dtype == np.float32
    np.testing.assert_array_equal(env.action_space.low, [-1, -1, -1])
    np.testing.assert_array_equal(env.action_space.high, [1, 1, 1])
    env.close()
    env = fmu_sac.FmuEnv(first_order3_fmu)
    assert (env.action_space.low[0], env.action_space.high[0]) == (-3.0, 1.0)
    assert env.spec_dict["fmi_version"] == "3.0" and env.spec_dict["max_episode_steps"] == 20
    env.close()


def test_a_random_rollout_equals_fmpy_driving_the_same_fmu(hopper_fmu):
    """Same seed, same actions: FmuEnv's observations are FMPy's rounded to float32, its rewards FMPy's."""
    env, oracle = fmu_sac.FmuEnv(hopper_fmu), FmuHopper(hopper_fmu)
    rng = np.random.default_rng(7)
    ours, _ = env.reset(seed=123)
    np.testing.assert_array_equal(ours, oracle.reset(seed=123).astype(np.float32))
    for step in range(300):
        action = rng.uniform(-1, 1, 3).astype(np.float32)
        ours, reward, terminated, truncated, info = env.step(action)
        theirs, _, ended = oracle.step(action)
        np.testing.assert_array_equal(ours, theirs.astype(np.float32), err_msg=f"step {step}")
        assert reward == oracle.session.get("reward")[0] and terminated == ended and not truncated
        if terminated:
            break
    env.close()
    oracle.close()


def test_the_episode_is_truncated_at_the_default_experiments_length(pendulum_fmu):
    env = fmu_sac.FmuEnv(pendulum_fmu)
    env.reset(seed=0)
    steps, truncated = 0, False
    while not truncated:
        _, _, terminated, truncated, _ = env.step(np.zeros(1, dtype=np.float32))
        steps += 1
        assert not terminated
    assert steps == env.spec_dict["max_episode_steps"] == 200
    with pytest.raises(fmu_sac.FmuError, match="the episode is over"):
        env.step(np.zeros(1))
    env.close()


def test_the_vector_env_equals_single_envs_and_autoresets_on_the_next_step(first_order3_fmu):
    seeds = [3, 400, 77]
    vector, singles = fmu_sac.VectorEnv(first_order3_fmu, 3), [fmu_sac.FmuEnv(first_order3_fmu) for _ in seeds]
    assert vector.metadata["autoreset_mode"] == gym.vector.AutoresetMode.NEXT_STEP
    observations, _ = vector.reset(seed=seeds)
    assert observations.shape == (3, 1) and observations.dtype == np.float32
    for i, env in enumerate(singles):
        np.testing.assert_array_equal(observations[i], env.reset(seed=seeds[i])[0])
    # instance 0 falls below x = -2.5 (the FMU terminates), instance 1 runs into the 20-step limit
    actions = np.array([[-3.0], [1.0], [0.0]], dtype=np.float32)
    ended_at = [None, None, None]
    for step in range(1, 26):
        observations, rewards, terminated, truncated, _ = vector.step(actions)
        for i, env in enumerate(singles):
            if ended_at[i] is None:
                o, r, te, tr, _ = env.step(actions[i])
                np.testing.assert_array_equal(observations[i], o, err_msg=f"instance {i}, step {step}")
                assert (rewards[i], terminated[i], truncated[i]) == (r, te, tr)
                ended_at[i] = step if te or tr else None
            elif ended_at[i] == step - 1:  # the next step resets it: first observation, reward 0, no flags
                assert rewards[i] == 0.0 and not terminated[i] and not truncated[i]
    assert ended_at[0] is not None and ended_at[0] < 20, ended_at
    assert ended_at[1] == 20 and ended_at[2] == 20, ended_at
    vector.close()


def test_policy_reproduces_the_golden_evaluation_bit_for_bit(hopper_fmu):
    """The shipped policy driven from Python gives hopper-sac.golden.json's returns exactly
    (returns summed in float64 in step order, as trainer eval sums them)."""
    golden = json.loads((POLICIES / "hopper-sac.golden.json").read_text())
    policy = fmu_sac.Policy(POLICIES / "hopper-sac.fpol")
    assert (policy.observation_size, policy.action_size) == (15, 3)
    env = fmu_sac.FmuEnv(hopper_fmu)
    for episode in golden["episodes"][:3]:
        observation, _ = env.reset(seed=episode["seed"])
        ret, length, done = 0.0, 0, False
        while not done and length < 1000:
            observation, reward, terminated, truncated, _ = env.step(policy.act(observation))
            ret, length, done = ret + reward, length + 1, terminated or truncated
        assert (ret, length) == (episode["return"], episode["length"]), episode["seed"]
    env.close()


def test_policy_act_on_a_batch_is_row_by_row_act():
    policy = fmu_sac.Policy(POLICIES / "hopper-sac.fpol")
    batch = np.random.default_rng(1).normal(size=(37, 15)).astype(np.float32)
    actions = policy.act(batch)
    assert actions.shape == (37, 3) and actions.dtype == np.float32
    for row, action in zip(batch, actions):
        np.testing.assert_array_equal(policy.act(row), action)
    np.testing.assert_array_equal(policy.act(batch.astype(np.float64)), actions)
    # the native class row by row on an array that is not C-contiguous: the same bits
    np.testing.assert_array_equal(policy._policy.act_batch(np.asfortranarray(batch)), actions)
    batch[5, 2] = np.nan
    with pytest.raises(fmu_sac.FmuError, match="row 5"):
        policy.act(batch)
    with pytest.raises(fmu_sac.FmuError, match="row 5"):
        policy._policy.act_batch(np.asfortranarray(batch))


def test_bad_inputs_raise_clear_exceptions(hopper_fmu, tmp_path):
    with pytest.raises(fmu_sac.FmuError, match="cannot read"):
        fmu_sac.FmuEnv(tmp_path / "missing.fmu")
    (tmp_path / "not.fmu").write_bytes(b"not a zip")
    with pytest.raises(fmu_sac.FmuError, match="not an FMU"):
        fmu_sac.FmuEnv(tmp_path / "not.fmu")
    (tmp_path / "bad.toml").write_text('observations = ["no_such_variable"]\n')
    with pytest.raises(fmu_sac.FmuError, match="no_such_variable"):
        fmu_sac.FmuEnv(hopper_fmu, binding=tmp_path / "bad.toml")
    with pytest.raises(fmu_sac.FmuError, match="cannot read"):
        fmu_sac.Policy(tmp_path / "missing.fpol")
    (tmp_path / "bad.fpol").write_bytes(b"FPOL" + bytes(100))
    with pytest.raises(fmu_sac.FmuError, match="not a valid policy file"):
        fmu_sac.Policy(tmp_path / "bad.fpol")
    policy = fmu_sac.Policy(POLICIES / "hopper-sac.fpol")
    with pytest.raises(ValueError, match="shape"):
        policy.act(np.zeros(14, dtype=np.float32))
    with pytest.raises(fmu_sac.FmuError, match="not finite|non-finite|NaN"):
        policy.act(np.full(15, np.nan, dtype=np.float32))
    env = fmu_sac.FmuEnv(hopper_fmu)
    with pytest.raises(fmu_sac.FmuError, match="reset"):
        env.step(np.zeros(3))
    env.reset(seed=0)
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros(2))
    with pytest.raises(fmu_sac.FmuError, match="NaN"):
        env.step(np.array([0.0, np.nan, 0.0]))
    env.close()
    with pytest.raises(fmu_sac.FmuError, match="closed"):
        env.reset(seed=0)
    with pytest.raises(fmu_sac.FmuError, match="at least one instance"):
        fmu_sac.VectorEnv(hopper_fmu, 0)
