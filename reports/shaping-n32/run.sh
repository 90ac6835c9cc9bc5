#!/usr/bin/env bash
# The shaping-n32 study's shaped runs (README.md here): for each seed, the N = 32 step of the
# curriculum again, from the same source (the seed's N = 16 run's best snapshot), with the
# obstacle proximity penalty. The control arm is the finished stage-3 run itself. Two runs at
# a time; safe to re-run after an interruption (finished runs are skipped, the others resume
# bit-identically from their checkpoints, or start again if they had none).
#   bash reports/shaping-n32/run.sh <stage-3 runs dir> <out dir> [seeds...]
set -euo pipefail
src=${1:?stage-3 runs dir}
out=${2:?out dir}
shift 2
seeds=${*:-0 1 2}
here=$(cd "$(dirname "$0")" && pwd)
bin=${DSRNET:-$here/../../target/release/dsrnet}
mkdir -p "$out"

one() { # seed
    local s=$1 dir="$out/shaped_n32_seed$1"
    if [[ -f $dir/model.dsr ]]; then
        echo "seed $s: done"
    elif [[ -f $dir/checkpoint.bin ]]; then
        "$bin" train --resume --out "$dir" --quiet
    else
        rm -rf "$dir"
        "$bin" transfer --from "$src/transfer_n16_seed$s/best.bin" \
            --config "$here/shaped.toml" --seed "$s" --out "$dir" --quiet
    fi
}

pids=()
for s in $seeds; do
    one "$s" >"$out/shaped_n32_seed$s.log" 2>&1 &
    pids+=($!)
    # Two at a time: wait for the oldest before a third starts.
    if ((${#pids[@]} == 2)); then
        wait "${pids[0]}" || { echo "seed run failed; see $out/*.log" >&2; exit 1; }
        pids=("${pids[@]:1}")
    fi
done
for p in "${pids[@]}"; do
    wait "$p" || { echo "seed run failed; see $out/*.log" >&2; exit 1; }
done
