"""scripts/rerank_validation.py on a short real run of the pendulum FMU: it ranks the training
evaluations of evals.csv, scores the top K through `trainer eval` on the validation seeds, and exports
the winner with `trainer export --checkpoint step`; bad requests stop with a message, not a traceback."""
import csv
import json
import os
import pathlib
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parents[2]
TRAINER = pathlib.Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target")) / "release" / "trainer"
SCRIPT = ROOT / "scripts" / "rerank_validation.py"


def run(*args, check=True):
    done = subprocess.run([str(a) for a in args], capture_output=True, text=True)
    if check:
        assert done.returncode == 0, f"{args}: {done.stderr}"
    return done


def test_the_top_actors_are_scored_on_validation_seeds_and_the_best_exported(pendulum_fmu, tmp_path):
    folder = tmp_path / "run"
    run(TRAINER, "fit", pendulum_fmu, "--run-dir", folder, "--total-steps", 1200, "--warmup-steps", 300,
        "--eval-interval", 300, "--set", "eval_episodes=2")
    with open(folder / "evals.csv", newline="") as f:
        training = {int(r["step"]): float(r["mean_return"]) for r in csv.DictReader(f)}
    top2 = sorted(training, key=lambda s: -training[s])[:2]

    out = tmp_path / "chosen.fpol"
    run(sys.executable, SCRIPT, folder, pendulum_fmu, "--top", 2, "--episodes", 3, "--max-steps", 50,
        "--trainer", TRAINER, "-o", out)

    with open(folder / "rerank.tsv", newline="") as f:
        rows = list(csv.DictReader(f, delimiter="\t"))
    assert [int(r["step"]) for r in rows] == top2
    best = max(rows, key=lambda r: float(r["validation_mean"]))
    sidecar = json.loads(out.with_suffix(".json").read_text())
    assert (sidecar["checkpoint"], sidecar["steps"]) == ("step", int(best["step"]))
    # the score is `trainer eval` of that file on seeds 1e9 .. 1e9 + 2
    direct = json.loads(run(TRAINER, "eval", out, pendulum_fmu, "--episodes", 3, "--seed", 1_000_000_000,
                            "--max-steps", 50, "--json").stdout)
    assert f"{direct['mean']:.2f}" == best["validation_mean"]
    assert not list(folder.glob("rerank-candidate-*")), "candidates are removed after scoring"


def test_bad_requests_are_refused_by_name(pendulum_fmu, tmp_path):
    empty = tmp_path / "empty"
    empty.mkdir()
    done = run(sys.executable, SCRIPT, empty, pendulum_fmu, "--trainer", TRAINER, check=False)
    assert done.returncode != 0 and "evals.csv" in done.stderr and "Traceback" not in done.stderr
    done = run(sys.executable, SCRIPT, empty, pendulum_fmu, "--top", 0, check=False)
    assert done.returncode != 0 and "--top, --episodes and --max-steps must be at least 1" in done.stderr
