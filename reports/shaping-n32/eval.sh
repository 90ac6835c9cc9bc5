#!/usr/bin/env bash
# The shaping-n32 study's measurement (README.md here): for each seed, the control's and the
# shaped run's best snapshots flown together on the validation worlds at N = 16, 32 and 64,
# with crash kinds. Writes validation/seed<s>.csv and seed<s>_crashes.csv, named so that
# reports/obstacle-shaping/decide.py (the same two conditions) reads them.
#   bash reports/shaping-n32/eval.sh <stage-3 runs dir> <shaped runs dir> [seeds...]
set -euo pipefail
src=${1:?stage-3 runs dir}
shaped=${2:?shaped runs dir}
shift 2
seeds=${*:-0 1 2}
here=$(cd "$(dirname "$0")" && pwd)
bin=${DSRNET:-$here/../../target/release/dsrnet}
out=$here/validation
mkdir -p "$out"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
for s in $seeds; do
    best=$shaped/shaped_n32_seed$s/best.dsr
    [[ -f $best ]] || { echo "seed $s: $best missing (run not finished?)" >&2; exit 1; }
    # The file stems name the arms in the CSVs.
    ln -sf "$src/transfer_n32_seed$s/best.dsr" "$tmp/control_seed$s.dsr"
    ln -sf "$best" "$tmp/shaped_seed$s.dsr"
    "$bin" eval --model "$tmp/control_seed$s.dsr" --model "$tmp/shaped_seed$s.dsr" \
        --first-seed 900000 --episodes 500 --uavs 16,32,64 --crashes --out "$tmp/eval$s" >/dev/null
    cp "$tmp/eval$s/metrics.csv" "$out/seed$s.csv"
    cp "$tmp/eval$s/crashes.csv" "$out/seed$s""_crashes.csv"
    echo "seed $s: wrote $out/seed$s.csv"
done
