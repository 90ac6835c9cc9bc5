#!/usr/bin/env bash
# The obstacle-shaping study's runs (README.md here): for each seed, both arms from the seed's
# N = 32 curriculum run, two runs at a time. Safe to re-run after an interruption: a finished
# run (model.dsr) is skipped, one with a checkpoint resumes bit-identically, one stopped before
# its first checkpoint starts again.
#   bash reports/obstacle-shaping/run.sh <stage-3 runs dir> <out dir> [seeds...]
# <stage-3 runs dir> holds transfer_n32_seed<s>/best.bin (reports/study/README.md, stage 3).
set -euo pipefail
src=${1:?stage-3 runs dir}
out=${2:?out dir}
shift 2
seeds=${*:-0 1 2}
here=$(cd "$(dirname "$0")" && pwd)
bin=${DSRNET:-$here/../../target/release/dsrnet}
mkdir -p "$out"

one() { # arm seed
    local arm=$1 s=$2 dir="$out/$1_seed$2"
    if [[ -f $dir/model.dsr ]]; then
        echo "$arm seed $s: done"
    elif [[ -f $dir/checkpoint.bin ]]; then
        "$bin" train --resume --out "$dir" --quiet
    else
        rm -rf "$dir"
        "$bin" transfer --from "$src/transfer_n32_seed$s/best.bin" \
            --config "$here/$arm.toml" --seed "$s" --out "$dir" --quiet
    fi
}

for s in $seeds; do
    one control "$s" >"$out/control_seed$s.log" 2>&1 &
    a=$!
    one shaped "$s" >"$out/shaped_seed$s.log" 2>&1 &
    b=$!
    failed=0
    wait "$a" || failed=1
    wait "$b" || failed=1
    if ((failed)); then
        echo "seed $s: a run failed; see $out/*_seed$s.log" >&2
        exit 1
    fi
done
