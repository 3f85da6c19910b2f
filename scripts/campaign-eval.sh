#!/bin/bash
# The robust-controller campaign's levers for one training run (models/hopper/policies/README.md):
# exports best, robust, best-avg5, latest and the top-10 re-ranked on validation, then evaluates each
# file on EPISODES validation episodes (seeds 1e9 + i) and EPISODES test episodes (seeds 1000 + i),
# and prints one table row per lever. Choosing happens on the validation columns only.
#
#   scripts/campaign-eval.sh RUN [FMU]      # FMU defaults to target/fmu/hopper.fmu
#   env: TRAINER (default target/release/trainer), EPISODES (default 100), OUT (default RUN/levers)
set -euo pipefail
if [ $# -lt 1 ] || [ $# -gt 2 ]; then
    echo "usage: scripts/campaign-eval.sh RUN [FMU]" >&2
    exit 2
fi
run=$1
fmu=${2:-target/fmu/hopper.fmu}
trainer=${TRAINER:-target/release/trainer}
episodes=${EPISODES:-100}
out=${OUT:-$run/levers}
for path in "$run/evals.csv" "$fmu" "$trainer"; do
    [ -e "$path" ] || { echo "campaign-eval: $path not found" >&2; exit 1; }
done
mkdir -p "$out"
"$trainer" export "$run" --checkpoint best -o "$out/best.fpol"
"$trainer" export "$run" --checkpoint robust -o "$out/robust.fpol"
"$trainer" export "$run" --checkpoint best --average 5 -o "$out/best-avg5.fpol"
"$trainer" export "$run" --checkpoint latest -o "$out/latest.fpol"
python3 "$(dirname "$0")/rerank_validation.py" "$run" "$fmu" --top 10 --episodes "$episodes" \
    -o "$out/rerank.fpol" --trainer "$trainer" | tail -1
for policy in "$out"/*.fpol; do
    "$trainer" eval "$policy" "$fmu" --episodes "$episodes" --seed 1000000000 --json > "$policy.val.json"
    "$trainer" eval "$policy" "$fmu" --episodes "$episodes" --seed 1000 --json > "$policy.test.json"
done
python3 - "$out" <<'PY'
import glob, json, sys
print("| lever | validation mean ± std (falls) | test mean ± std | falls | p10 | lowest |")
print("|---|---|---|---|---|---|")
for policy in sorted(glob.glob(sys.argv[1] + "/*.fpol")):
    row = {}
    for part in ["val", "test"]:
        report = json.load(open(f"{policy}.{part}.json"))
        episodes = report["episodes"]
        returns = sorted(e["return"] for e in episodes)
        falls = sum(1 for e in episodes if e["length"] < 1000)
        p10 = returns[max(len(returns) // 10 - 1, 0)]
        row[part] = (report["mean"], report["std"], falls, p10, returns[0])
    (vm, vs, vf, _, _), (tm, ts, tf, tp, tl) = row["val"], row["test"]
    name = policy.rsplit("/", 1)[-1]
    print(f"| {name} | {vm:.2f} ± {vs:.2f} ({vf}) | {tm:.2f} ± {ts:.2f} | {tf} | {tp:.2f} | {tl:.2f} |")
PY
