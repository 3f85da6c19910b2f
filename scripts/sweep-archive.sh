#!/usr/bin/env bash
# Keeps a long sweep's finished runs across machines that do not keep the work tree.
#
#   scripts/sweep-archive.sh save    SWEEP_DIR ARCHIVE_DIR   # finished runs' logs -> ARCHIVE_DIR
#   scripts/sweep-archive.sh restore ARCHIVE_DIR SWEEP_DIR   # back, before the sweep goes on
#
# A finished run (its fit.exit reads 0) is kept without its checkpoints (checkpoint.bin,
# best.bin, actors/, policy.bin: megabytes each, the replay buffer among them): its config,
# command, episodes.csv, evals.csv, losses.csv and fit.exit are what `trainer sweep --collect`
# reads, and a run folder holding them with no checkpoint counts as finished, so the sweep's
# engines do not run it again. The sweep's plan.jsonl goes along (restore checks it against the
# one already there, if any). Nothing is overwritten: a run folder that exists at the
# destination is left as it is, and said so.
set -euo pipefail
mode=${1:-}
from=${2:-}
to=${3:-}
if [[ $mode != save && $mode != restore ]] || [[ -z $from || -z $to ]]; then
    echo "usage: $0 save SWEEP_DIR ARCHIVE_DIR | restore ARCHIVE_DIR SWEEP_DIR" >&2
    exit 2
fi
[[ -f $from/plan.jsonl ]] || { echo "$from/plan.jsonl not found: not a sweep folder" >&2; exit 1; }
mkdir -p "$to"
# plan.jsonl names the program by its absolute path, which may differ between builds: compare
# without it. Its other paths (the FMU, the run folders) are absolute too and must match: restore
# into a work tree at the same path.
without_program() { sed -E 's/"(command|resume_command)":\["[^"]*"/"\1":[""/g' "$1"; }
if [[ -f $to/plan.jsonl ]]; then
    if ! cmp -s <(without_program "$from/plan.jsonl") <(without_program "$to/plan.jsonl"); then
        echo "$to/plan.jsonl describes another sweep than $from/plan.jsonl: nothing copied" >&2
        exit 1
    fi
else
    cp "$from/plan.jsonl" "$to/plan.jsonl"
fi
kept=0
skipped=0
for name in $(grep -o '"name":"[^"]*"' "$from/plan.jsonl" | cut -d'"' -f4); do
    run=$from/$name
    [[ -f $run/fit.exit && $(tr -d '[:space:]' < "$run/fit.exit") == 0 ]] || continue
    if [[ -e $to/$name ]]; then
        skipped=$((skipped + 1))
        continue
    fi
    mkdir -p "$to/$name.partial"
    for file in config.toml command.txt episodes.csv evals.csv losses.csv fit.exit environment.toml binding.toml; do
        if [[ -f $run/$file ]]; then cp -p "$run/$file" "$to/$name.partial/"; fi
    done
    mv "$to/$name.partial" "$to/$name"
    kept=$((kept + 1))
done
echo "$mode: $kept finished runs copied from $from to $to; $skipped already there, left as they are"
