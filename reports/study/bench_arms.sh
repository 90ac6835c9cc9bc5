#!/usr/bin/env bash
# The study's per-arm benchmark: every finished transfer and scratch run of one swarm size N,
# its best snapshot (best.dsr) and its final state (model.dsr), on the benchmark seeds 0..499
# at that N, through the runtime, with the crash kinds. It reports; it picks nothing (what
# ships is decided by the rules in reports/study/README.md, on validation seeds).
#
#   bash reports/study/bench_arms.sh WORK_DIR N OUT_DIR   # WORK_DIR/agenttd/runs holds the runs
#
# A run counts as finished when its final state (model.dsr) exists; unfinished runs are
# listed and skipped. Environment: DSRNET (binary, default target/release/dsrnet).
set -euo pipefail
[ $# -eq 3 ] || { sed -n '2,10p' "$0"; exit 2; }
runs=$1/agenttd/runs
n=$2
out=$3
dsrnet=${DSRNET:-target/release/dsrnet}
case $n in '' | *[!0-9]*) echo "bench_arms.sh: N must be a swarm size, got '$n'" >&2; exit 2 ;; esac
models=$out/models
mkdir -p "$models"
args=()
for arm in transfer scratch; do
  for run in "$runs/${arm}_n${n}_seed"*; do
    [ -d "$run" ] || continue
    name=$(basename "$run")
    if [ ! -f "$run/model.dsr" ]; then
      echo "bench_arms.sh: $name has no final state yet, skipped" >&2
      continue
    fi
    cp "$run/best.dsr" "$models/${name#"${arm}_n${n}_"}_${arm}_best.dsr"
    cp "$run/model.dsr" "$models/${name#"${arm}_n${n}_"}_${arm}_final.dsr"
    args+=(--model "$models/${name#"${arm}_n${n}_"}_${arm}_best.dsr"
      --model "$models/${name#"${arm}_n${n}_"}_${arm}_final.dsr")
  done
done
[ ${#args[@]} -gt 0 ] || { echo "bench_arms.sh: no finished run of N = $n in $runs" >&2; exit 1; }
"$dsrnet" eval "${args[@]}" --uavs "$n" --episodes 500 --crashes --out "$out"
