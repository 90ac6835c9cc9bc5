#!/usr/bin/env bash
# Do two dsrnet binaries behave the same? Runs both on the same small jobs and compares every
# output file byte for byte: the benchmark table of the shipped models and both baselines at
# N = 2..128, a smoke training run, its distillation, a transfer, a teacher-network run at
# N = 8 with updates, and `pipeline --quick`. For refactors that must not change results.
#
#   bash tools/same_behaviour.sh OLD_BINARY NEW_BINARY [WORK_DIR]
#
# Run from the repository root (it reads configs/ and models/). Exits non-zero on any
# difference. Wall-clock files (task_times.json) and the report's wall-time line are skipped; the distillation's
# metrics.jsonl is compared sorted (its parallel fits write lines in any order).
set -uo pipefail
old=${1:?old binary}; new=${2:?new binary}; work=${3:-$(mktemp -d)}
status=0
run() { # run <binary> <out>
  local b=$1 o=$2
  mkdir -p "$o"
  "$b" eval --model models/pathway-v1/teacher.dsr --model models/pathway-v1/student.dsr \
    --controller orca --controller straight --uavs 2,4,8,16,32,64,128 --episodes 60 \
    --out "$o/eval" >"$o/eval.log" 2>&1
  "$b" train --config configs/smoke.toml --out "$o/smoke" >"$o/smoke.log" 2>&1
  "$b" distill --teacher "$o/smoke/model.dsr" --config configs/distill-smoke.toml \
    --out "$o/distill" >"$o/distill.log" 2>&1
  "$b" transfer --from "$o/smoke/best.bin" --uavs 3 --steps 1000 --out "$o/transfer" \
    >"$o/transfer.log" 2>&1
  "$b" train --config configs/teacher-4.toml --uavs 8 --steps 16000 --out "$o/t8" \
    >"$o/t8.log" 2>&1
  "$b" pipeline --quick --out "$o/pq" >"$o/pq.log" 2>&1
}
run "$old" "$work/old"
run "$new" "$work/new"
for f in eval/metrics.csv smoke/model.dsr smoke/best.dsr smoke/checkpoint.bin smoke/best.bin \
  smoke/eval.csv distill/student.dsr transfer/model.dsr transfer/checkpoint.bin t8/model.dsr \
  t8/checkpoint.bin t8/eval.csv; do
  if cmp -s "$work/old/$f" "$work/new/$f"; then echo "same: $f"; else echo "DIFFERENT: $f"; status=1; fi
done
if diff -r -q -x task_times.json -x metrics.jsonl -x report.md -x '*.log' "$work/old/pq" "$work/new/pq"; then
  echo "same: pipeline --quick folder (but wall times)"
else
  status=1
fi
# The report states the invocation's wall time; every other line must match.
wall='s/This invocation took [0-9,]* s wall/This invocation took N s wall/'
if ! cmp -s <(sed "$wall" "$work/old/pq/report.md") <(sed "$wall" "$work/new/pq/report.md"); then
  echo "DIFFERENT: pq/report.md (beyond its wall time)"; status=1
fi
if ! cmp -s <(sort "$work/old/pq/distill/metrics.jsonl") <(sort "$work/new/pq/distill/metrics.jsonl"); then
  echo "DIFFERENT: pq/distill/metrics.jsonl (sorted)"; status=1
fi
exit $status
