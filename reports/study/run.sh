#!/usr/bin/env bash
# Runs one stage of the transfer study: for every arm config given, the pipeline's planned
# transfer (and, with --scratch, scratch) runs, two at a time, from one shared teacher run.
#
#   bash reports/study/run.sh TEACHER_RUN_DIR WORK_DIR [--scratch | --only REGEX] ARM.toml...
#
# TEACHER_RUN_DIR is a finished `dsrnet train --config configs/teacher-4.toml` run (its
# best.bin is where every transfer run starts). Each arm gets WORK_DIR/<arm>/, a pipeline
# report folder planned with `dsrnet pipeline --plan` (so the runs are exactly the pipeline's,
# config derivation included), with the teacher linked in as its finished teacher step.
# Runs checkpoint with their replay (`checkpoint_replay = true` in the arm configs), so the
# script can be started again after an interruption: finished runs are skipped, interrupted
# ones resume bit-identically. Checkpoints stay in WORK_DIR, outside the repository.
#
# Without options it runs the transfer runs; --scratch adds the scratch runs; --only runs the
# steps whose plan id matches REGEX (e.g. '^(transfer|scratch)_n16_': one size of a chain
# whose earlier sizes are done).
#
# Environment: DSRNET (binary, default target/release/dsrnet), JOBS (default 2).
set -euo pipefail
[ $# -ge 3 ] || { sed -n '2,18p' "$0"; exit 2; }
teacher=$(realpath "$1")
work=$2
shift 2
pattern='^transfer_'
case "${1:-}" in
  --scratch) pattern='^(transfer|scratch)_'; shift ;;
  --only) pattern=$2; shift 2 ;;
esac
dsrnet=$(realpath "${DSRNET:-target/release/dsrnet}")
jobs=${JOBS:-2}
[ -f "$teacher/best.bin" ] && [ -f "$teacher/best.dsr" ] || {
  echo "run.sh: $teacher has no best.bin/best.dsr (not a finished teacher run)" >&2; exit 1; }
mkdir -p "$work"
todo=()
for cfg in "$@"; do
  arm=$(basename "$cfg" .toml)
  out=$(realpath -m "$work/$arm")
  mkdir -p "$out/runs" "$out/models"
  "$dsrnet" pipeline --config "$cfg" --out "$out" --plan "$out/plan" >/dev/null
  [ -e "$out/runs/teacher_n4" ] || ln -s "$teacher" "$out/runs/teacher_n4"
  [ -e "$out/models/teacher.dsr" ] || cp "$teacher/best.dsr" "$out/models/teacher.dsr"
  while read -r id; do
    todo+=("$out $id")
  done < <(python3 -c 'import json,sys; [print(s["id"]) for s in json.load(open(sys.argv[1]))["steps"]]' \
             "$out/plan/plan.json" | grep -E "$pattern")
done
echo "run.sh: ${#todo[@]} runs, $jobs at a time"
# Chained sizes (transfer_n16 after transfer_n8 of the same seed) wait for their dependency:
# `--step` refuses to start early, so a refused step is retried after the others.
run_step() {
  local out=$1 id=$2
  local log="$out/plan/$id.log"
  # One process per run: a second driver started on the same WORK_DIR skips a run in progress.
  exec 9>"$out/plan/$id.lock"
  flock -n 9 || { echo "skipped: $out $id (running elsewhere)"; return 0; }
  for _ in $(seq 1 100); do
    # The plan's own command for the step, with this binary.
    if python3 -c 'import json,os,sys
p = json.load(open(sys.argv[1]))
argv = next(s["argv"] for s in p["steps"] if s["id"] == sys.argv[2])
os.execv(sys.argv[3], [sys.argv[3]] + argv[1:])' "$out/plan/plan.json" "$id" "$dsrnet" \
        >"$log" 2>&1; then
      echo "done: $out $id ($(tail -1 "$log"))"; return 0
    fi
    grep -q "needs step" "$log" || { echo "FAILED: $out $id (log: $log)" >&2; return 1; }
    sleep 30
  done
  return 1
}
export -f run_step
export dsrnet
printf '%s\n' "${todo[@]}" | xargs -P "$jobs" -L 1 bash -c 'run_step $0 $1'
