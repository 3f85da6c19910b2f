"""Model Exchange: fmu-env (through fmu_sac) against FMPy's CVode on the test FMUs of
trainer/fmu-env/tests/c, at rtol = 1e-6 (benchmarks/model_exchange_vs_fmpy.py makes the table).

The bound is derived, not tuned: each RL step restarts the integration (inputs are held per
step), so each side's global error is at most its local tolerance rtol * max|y| per RL step, and
the two sides may differ by twice that sum. An event time moves by the state error over the
speed at which the indicator crosses zero; the slowest crossing in these models is the bouncing
ball's last bounce, at v_min = 0.1.
"""
import pathlib
import sys

import pytest

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[2] / "benchmarks"))
import model_exchange_vs_fmpy as bench  # noqa: E402

RTOL = 1e-6
SLOWEST_CROSSING = 0.1


@pytest.mark.parametrize("model", bench.MODELS)
def test_trajectories_and_events_match_fmpy_cvode(model, tmp_path):
    row = bench.compare(model, "esdirk34", RTOL, 1, str(tmp_path))
    bound = 2 * row["steps"] * RTOL * max(1.0, row["scale"])
    assert row["max_error"] <= bound, row
    assert row["events_ours"] == row["events_fmpy"], row
    assert row["event_time_error"] <= bound / SLOWEST_CROSSING, row


def test_a_model_exchange_error_reaches_python_as_fmu_error(tmp_path):
    import fmu_sac

    path = bench.build_fmu("time_events", str(tmp_path), defines=["NAN_DERIVATIVES"])
    env = fmu_sac.FmuEnv(path)
    env.reset(seed=0)
    with pytest.raises(fmu_sac.FmuError, match="derivative of continuous state 0"):
        for _ in range(20):
            env.step([0.0])
