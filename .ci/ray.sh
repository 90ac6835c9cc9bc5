#!/usr/bin/env bash
# The planned pipeline on Ray gives the local pipeline's report: `dsrnet pipeline --quick`
# on this machine's threads, then the same pipeline as `--plan`, run by tools/ray_pipeline.py
# on a local Ray instance (ray.init() on this machine), compared file by file
# (tools/compare_reports.py: everything but the wall-clock times); the plan's slurm.sh too,
# with a stand-in sbatch that runs each array here. Then the fault path: the
# teacher's Ray worker is killed once (tools/ray_pipeline.py --lose-worker), Ray must run the
# task again, the step must resume from its checkpoint (or find itself done) and the pipeline
# finish; its numbers are not compared (a resumed run refills its replay). Exits non-zero on
# any difference or failure.
set -euo pipefail
cd "$(dirname "$0")/.."
# ray 2.60.0 ships a manylinux wheel for CPython 3.11 on x86_64.
RAY_VERSION=2.60.0
work=${RAY_CI_DIR:-$(mktemp -d)}
python=${PYTHON:-python3}

if ! "$python" -c 'import venv, ensurepip' 2>/dev/null; then
  apt-get update -qq && apt-get install -y -qq python3-venv >/dev/null
fi
"$python" -m venv "$work/venv"
"$work/venv/bin/pip" install -q "ray==$RAY_VERSION"
py="$work/venv/bin/python"

# The dev build: its dependencies are the ones the test step already compiled (a release
# build with fat LTO would cost more than the rest of this script).
cargo build --quiet --bin dsrnet
dsrnet=$(pwd)/target/debug/dsrnet

ms() { echo $(( $(date +%s%N) / 1000000 )); }
t0=$(ms)
"$dsrnet" pipeline --quick --out "$work/local" >"$work/local.log" 2>&1 || { cat "$work/local.log"; exit 1; }
t1=$(ms)
"$dsrnet" pipeline --quick --out "$work/ray" --plan "$work/plan"
"$py" tools/ray_pipeline.py "$work/plan/plan.json" --dsrnet "$dsrnet" \
  || { tail -n 40 "$work"/plan/logs/*.log; exit 1; }
t2=$(ms)
echo "pipeline --quick wall time: local executor $((t1 - t0)) ms; plan + Ray driver (Ray's start included) $((t2 - t1)) ms"
"$py" tools/compare_reports.py "$work/local" "$work/ray"

# The Slurm script of the same plan, with a stand-in `sbatch` that runs every task of each
# array here, one after the other (the waves' order is the script's submission order).
mkdir -p "$work/bin"
cat >"$work/bin/sbatch" <<'SH'
#!/usr/bin/env bash
set -euo pipefail
for a in "$@"; do
  case "$a" in --array=0-*) last=${a#--array=0-} ;; --wrap=*) wrap=${a#--wrap=} ;; esac
done
for i in $(seq 0 "$last"); do SLURM_ARRAY_TASK_ID=$i bash -c "$wrap" >&2; done
echo "$RANDOM"
SH
chmod +x "$work/bin/sbatch"
"$dsrnet" pipeline --quick --out "$work/slurm" --plan "$work/plan-slurm"
PATH="$work/bin:$PATH" DSRNET="$dsrnet" bash "$work/plan-slurm/slurm.sh" >"$work/slurm.log" 2>&1 \
  || { cat "$work/slurm.log"; exit 1; }
echo "slurm.sh (stand-in sbatch):"
"$py" tools/compare_reports.py "$work/local" "$work/slurm"

"$dsrnet" pipeline --quick --out "$work/lost" --plan "$work/plan-lost"
"$py" tools/ray_pipeline.py "$work/plan-lost/plan.json" --dsrnet "$dsrnet" --lose-worker teacher_n2 \
  || { tail -n 40 "$work"/plan-lost/logs/*.log; exit 1; }
log="$work/plan-lost/logs/teacher_n2.log"
# The quick teacher trains in well under a second, so the kill lands either after its first
# checkpoint (the retry must resume from it) or after it finished (the retry must find it done).
if grep -q "killing this worker during its command" "$log"; then
  grep -q "resuming teacher n2" "$log" || { echo "the retried teacher did not resume"; cat "$log"; exit 1; }
  echo "lost worker: killed mid-run; the retried task resumed the teacher from its checkpoint"
elif grep -q "killing this worker after its command finished" "$log"; then
  grep -q "teacher n2: already done" "$log" || { echo "the retried teacher ran again"; cat "$log"; exit 1; }
  echo "lost worker: killed after the run finished; the retried task found it done"
else
  echo "the teacher's worker was not killed"; cat "$log"; exit 1
fi
test -s "$work/lost/report.md"
