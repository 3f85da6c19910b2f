"""Both FMUs through FMPy, a third-party FMI host: validation, simulation, and Pendulum-v1 parity."""
import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.validation import validate_fmu


@pytest.mark.parametrize("name", ["pendulum", "hopper"])
def test_fmpy_validate_reports_no_problems(name, request):
    path = request.getfixturevalue(f"{name}_fmu")
    assert validate_fmu(str(path)) == []


def test_fmpy_simulates_the_pendulum_for_its_default_experiment(pendulum_fmu):
    result = simulate_fmu(str(pendulum_fmu), fmi_type="CoSimulation")
    assert len(result) == 201
    assert np.allclose(result["cos_theta"] ** 2 + result["sin_theta"] ** 2, 1.0)
    assert np.all(np.abs(result["angular_velocity"]) <= 8.0)


def test_fmpy_simulates_the_hopper_past_termination(hopper_fmu):
    result = simulate_fmu(str(hopper_fmu), fmi_type="CoSimulation", output=["torso.z", "terminated", "reward"])
    assert len(result) == 1001
    # With zero torques the hopper falls; generic tools keep simulating after `terminated`.
    assert result["terminated"].any()
    assert np.isfinite(result["torso.z"]).all()


CONTROL_STEP = {"pendulum": 0.05, "hopper": 0.0165}
OUTPUTS = {"pendulum": ["cos_theta", "angular_velocity", "reward"], "hopper": ["torso.z", "obs.forward_velocity", "reward"]}


@pytest.mark.parametrize("name", ["pendulum", "hopper"])
def test_fmpy_steps_off_the_control_grid_and_samples_the_control_steps(name, request):
    """Any positive communication step (stop 1.0 s, outputs every 0.01 s, neither on the control grid):
    the outputs at time t are those of the last control instant k * dt <= t, bit for bit the values of
    a run in whole control steps."""
    path, dt = str(request.getfixturevalue(f"{name}_fmu")), CONTROL_STEP[name]
    off_grid = simulate_fmu(path, fmi_type="CoSimulation", stop_time=1.0, output_interval=0.01, output=OUTPUTS[name])
    assert len(off_grid) == 101 and off_grid["time"][-1] == pytest.approx(1.0)
    steps = int(1.0 / dt)
    whole = simulate_fmu(path, fmi_type="CoSimulation", stop_time=steps * dt, output_interval=dt, output=OUTPUTS[name])
    assert len(whole) == steps + 1
    last_instant = np.floor(off_grid["time"] / dt + 1e-9).astype(int)
    for output in OUTPUTS[name]:
        np.testing.assert_array_equal(off_grid[output], whole[output][last_instant], err_msg=output)


def test_model_description_declares_what_the_issue_asks(hopper_fmu):
    md = read_model_description(str(hopper_fmu))
    assert md.coSimulation.canBeInstantiatedOnlyOncePerProcess is False
    assert float(md.defaultExperiment.stepSize) == 0.0165
    names = [v.name for v in md.modelVariables]
    assert sum(n.startswith("obs.") for n in names) == 15
    inputs = [v for v in md.modelVariables if v.causality == "input"]
    assert [(float(v.min), float(v.max)) for v in inputs] == [(-1.0, 1.0)] * 3
    outputs = [v for v in md.modelVariables if v.causality == "output"]
    assert len(md.outputs) == len(outputs) and len(md.initialUnknowns) == len(outputs)


def test_pendulum_matches_gymnasium_pendulum_v1(pendulum_fmu):
    gym = pytest.importorskip("gymnasium")
    from hopper_drivers import fmu_session

    env = gym.make("Pendulum-v1").unwrapped
    rng = np.random.default_rng(0)
    worst = 0.0
    with fmu_session(pendulum_fmu) as fmu:
        for seed in range(5):
            fmu.start(seed)
            theta, theta_dot = fmu.get("theta", "angular_velocity")
            env.reset(seed=0)
            env.state = np.array([theta, theta_dot])
            for _ in range(200):
                u = rng.uniform(-2, 2)
                obs, reward, _, _, _ = env.step([u])
                fmu.step({"torque": u}, 0.05)
                ours = fmu.get("cos_theta", "sin_theta", "angular_velocity", "reward")
                worst = max(worst, float(np.max(np.abs(np.append(obs, reward) - ours))))
    print(f"\nworst |Pendulum-v1 - pendulum.fmu| over 1000 steps: {worst:.2e}")
    # gymnasium computes in float32 (its observation dtype); we compute in float64.
    assert worst < 1e-4
