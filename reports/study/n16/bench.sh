#!/usr/bin/env bash
# Step 3 of stage 2's ship rule (reports/study/README.md): the zero-shot teacher and all six
# N = 16 candidates (each transfer_n16 run's best snapshot and final state) on the benchmark
# seeds 0..499 at N = 16 and 32, through the runtime, with the crash kinds. Run once, after
# the pick (step 2) has been made on validation seeds.
#
#   bash reports/study/n16/bench.sh WORK_DIR OUT_DIR     # WORK_DIR/agenttd/runs holds the runs
#
# Environment: DSRNET (binary, default target/release/dsrnet).
set -euo pipefail
[ $# -eq 2 ] || { sed -n '2,8p' "$0"; exit 2; }
runs=$1/agenttd/runs
out=$2
dsrnet=${DSRNET:-target/release/dsrnet}
models=$out/models
mkdir -p "$models"
# The teacher every run started from (run.sh copied its best snapshot there).
cp "$1/agenttd/models/teacher.dsr" "$models/zero_shot_teacher.dsr"
args=(--model "$models/zero_shot_teacher.dsr")
for s in 0 1 2; do
  cp "$runs/transfer_n16_seed$s/best.dsr" "$models/n16_seed${s}_best.dsr"
  cp "$runs/transfer_n16_seed$s/model.dsr" "$models/n16_seed${s}_final.dsr"
  args+=(--model "$models/n16_seed${s}_best.dsr" --model "$models/n16_seed${s}_final.dsr")
done
"$dsrnet" eval "${args[@]}" --uavs 16,32 --episodes 500 --crashes --out "$out"
