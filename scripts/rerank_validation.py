#!/usr/bin/env python3
"""Re-rank a run's best evaluated actors on more validation episodes, and export the winner.

`trainer fit` scores every evaluated actor on `eval_episodes` validation episodes (seeds 1e9 + i).
Twenty episodes rank the returns well but say little about a fall rate of a few percent. This takes
the K actors with the highest training validation mean (evals.csv), evaluates each exported actor
through policy-runtime on E validation episodes (`trainer eval --seed 1000000000 --episodes E`:
seeds 1e9 .. 1e9 + E - 1, a superset of training's, still disjoint from the test seeds 1000-1099),
and exports the one with the highest mean over them (`trainer export --checkpoint step --step S`).
Nothing here reads a test seed.

    scripts/rerank_validation.py RUN FMU [--top 10] [--episodes 100] [--max-steps 1000]
                                 [--trainer target/release/trainer] [-o RUN/rerank.fpol]

Prints one line per candidate (step, training validation mean, re-ranked mean, std, and the falls:
episodes shorter than --max-steps) and writes the table as RUN/rerank.tsv; the exported file's
sidecar records `checkpoint = "step"`.
"""

import argparse
import csv
import json
import statistics
import subprocess
import sys
from pathlib import Path

VALIDATION_SEED = 1_000_000_000


def top_steps(run: Path, k: int) -> list[tuple[int, float]]:
    """The k evaluations with the highest mean in RUN/evals.csv, as (step, mean), best first."""
    path = run / "evals.csv"
    if not path.is_file():
        sys.exit(f"{path}: not found (RUN must be a `trainer fit` run folder)")
    try:
        with open(path, newline="") as f:
            rows = [(int(r["step"]), float(r["mean_return"])) for r in csv.DictReader(f)]
    except (KeyError, ValueError, TypeError) as e:
        sys.exit(f"{path}: not an evals.csv of `trainer fit` ({e!r})")
    rows = [r for r in rows if r[1] == r[1]]  # NaN means: no finished evaluation
    if not rows:
        sys.exit(f"{path}: no evaluations to rank")
    return sorted(rows, key=lambda r: (-r[1], r[0]))[:k]


def run_trainer(trainer: str, *args: str) -> str:
    result = subprocess.run([trainer, *args], capture_output=True, text=True)
    if result.returncode != 0:
        sys.exit(f"{trainer} {' '.join(args)} failed:\n{result.stderr}")
    return result.stdout


def score(trainer: str, run: Path, fmu: str, step: int, episodes: int, max_steps: int) -> dict:
    """The validation mean, std and falls of the evaluated actor of `step`."""
    policy = run / f"rerank-candidate-{step}.fpol"
    run_trainer(trainer, "export", str(run), "--checkpoint", "step", "--step", str(step), "-o", str(policy))
    out = run_trainer(trainer, "eval", str(policy), fmu, "--episodes", str(episodes),
                      "--seed", str(VALIDATION_SEED), "--max-steps", str(max_steps), "--json")
    policy.unlink()
    policy.with_suffix(".json").unlink()
    episodes_run = json.loads(out)["episodes"]
    returns = [e["return"] for e in episodes_run]
    return {
        "mean": statistics.fmean(returns),
        "std": statistics.pstdev(returns),
        "falls": sum(1 for e in episodes_run if e["length"] < max_steps),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run", type=Path)
    parser.add_argument("fmu")
    parser.add_argument("--top", type=int, default=10)
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--max-steps", type=int, default=1000)
    parser.add_argument("--trainer", default="target/release/trainer")
    parser.add_argument("-o", "--out", type=Path)
    args = parser.parse_args()
    if min(args.top, args.episodes, args.max_steps) < 1:
        sys.exit("--top, --episodes and --max-steps must be at least 1")
    out = args.out or args.run / "rerank.fpol"
    table = []
    for step, training_mean in top_steps(args.run, args.top):
        s = score(args.trainer, args.run, args.fmu, step, args.episodes, args.max_steps)
        table.append((step, training_mean, s))
        print(f"{step}\t{training_mean:.2f}\t{s['mean']:.2f}\t{s['std']:.2f}\t{s['falls']}", flush=True)
    step, _, chosen = max(table, key=lambda r: (r[2]["mean"], -r[0]))
    with open(args.run / "rerank.tsv", "w") as f:
        f.write("step\ttraining_validation_mean\tvalidation_mean\tvalidation_std\tvalidation_falls\n")
        for s, m, v in table:
            f.write(f"{s}\t{m:.2f}\t{v['mean']:.2f}\t{v['std']:.2f}\t{v['falls']}\n")
    run_trainer(args.trainer, "export", str(args.run), "--checkpoint", "step", "--step", str(step), "-o", str(out))
    print(f"chosen: step {step}, validation {chosen['mean']:.2f} ± {chosen['std']:.2f} "
          f"({chosen['falls']} falls of {args.episodes}) -> {out}")


if __name__ == "__main__":
    main()
