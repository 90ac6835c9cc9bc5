#!/usr/bin/env bash
# Deployment checks for dsrnet, called by .ci/run as `bash .ci/deploy.sh`.
#
# Proves the runtime runs on UAV processors and decides exactly as on the host:
#   1. host (x86_64): a test student model and its golden decisions on a fixed observation set,
#      each with the boundary guard's choice for it (`guard` lines), which every target must
#      reproduce too
#   2. aarch64 Linux (companion computer), under qemu-user: the runtime's tests, the golden
#      decisions, and the C ABI test program cross-compiled with aarch64-linux-gnu-gcc
#   3. Cortex-M7 (flight controller, thumbv7em-none-eabihf), under qemu-system-arm
#      (mps2-an500): firmware with the model in flash, golden decisions, flash/RAM figures
#   4. C ABI: the committed header is cbindgen's output; the C test program (golden decisions
#      and bad input) against the static library, also under valgrind; the library also
#      builds without std for thumbv7em, referencing no allocator
#   5. fixtures of the other model shapes, each a seeded random student with its own host
#      golden decisions, checked on aarch64, through the C ABI (x86_64 and aarch64) and in a
#      Cortex-M7 firmware image of its own (flash/RAM reported, never enforced: the budget
#      check above is the shipped model's): per-kind attention (.dsr format version 2) and
#      action set 2 (17 actions, so 17 Q-values per decision line)
#
# Runs as root on a fresh Debian 12 machine (CI=true, no stdin) and installs what it needs;
# idempotent; stops at the first failure with a message saying what failed.
#
# Environment (all optional):
#   DSRNET_DEPLOY_MODEL    .dsr file to deploy (default: models/pathway-v1/student.dsr when it
#                          exists, else a seeded random student, seed DSRNET_DEPLOY_SEED=7)
#   DSRNET_DEPLOY_BUDGETS  `report` (default) prints whether the Cortex-M7 firmware meets the
#                          64 KiB flash / 16 KiB RAM targets; `enforce` also fails when not
#   CARGO_TARGET_DIR       host target dir (default: target/); artifacts go to $it/deploy
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$PWD
start_s=$(date +%s)
step() { echo; echo "=== deploy: $* ($(( $(date +%s) - start_s )) s)"; }
fail() { echo "deploy: FAILED: $*" >&2; exit 1; }

export CARGO_TERM_COLOR=never
HOST_TARGET_DIR=${CARGO_TARGET_DIR:-$ROOT/target}
OUT=$HOST_TARGET_DIR/deploy
mkdir -p "$OUT"
FLASH_TARGET_BYTES=65536
RAM_TARGET_BYTES=16384
CBINDGEN_VERSION=0.29.4
BUDGETS=${DSRNET_DEPLOY_BUDGETS:-report}
case "$BUDGETS" in report|enforce) ;; *) fail "DSRNET_DEPLOY_BUDGETS must be report or enforce, not '$BUDGETS'";; esac

# ---------------------------------------------------------------------------------------------
step "toolchains"
APT_PACKAGES="gcc libc6-dev gcc-aarch64-linux-gnu libc6-dev-arm64-cross qemu-user qemu-system-arm binutils-arm-none-eabi valgrind"
missing=""
for tool in cc aarch64-linux-gnu-gcc qemu-aarch64 qemu-system-arm arm-none-eabi-size arm-none-eabi-readelf valgrind; do
  command -v "$tool" >/dev/null 2>&1 || missing="$missing $tool"
done
[ -e /usr/aarch64-linux-gnu/lib/libc.so.6 ] || missing="$missing aarch64-libc"
if [ -n "$missing" ]; then
  echo "installing Debian packages (missing:$missing)"
  [ "$(id -u)" = 0 ] || fail "need root to apt-get install $APT_PACKAGES"
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -q || fail "apt-get update"
  # shellcheck disable=SC2086
  apt-get install -y -q --no-install-recommends $APT_PACKAGES </dev/null || fail "apt-get install $APT_PACKAGES"
fi
rustup target add aarch64-unknown-linux-gnu thumbv7em-none-eabihf || fail "rustup target add"
if [ "$(cbindgen --version 2>/dev/null || true)" != "cbindgen $CBINDGEN_VERSION" ]; then
  echo "installing cbindgen $CBINDGEN_VERSION"
  CARGO_TARGET_DIR=$HOST_TARGET_DIR/cbindgen-build cargo install -q cbindgen --locked --version "$CBINDGEN_VERSION" \
    || fail "cargo install cbindgen"
fi
rustc --version
qemu-aarch64 --version | head -1
qemu-system-arm --version | head -1
aarch64-linux-gnu-gcc --version | head -1
cbindgen --version

# ---------------------------------------------------------------------------------------------
step "host (x86_64): model and golden decisions"
cargo build -q -p dsrnet-deploy-golden || fail "build dsrnet-golden"
GOLDEN_TOOL=$HOST_TARGET_DIR/debug/dsrnet-golden
MODEL=${DSRNET_DEPLOY_MODEL:-}
if [ -z "$MODEL" ] && [ -f models/pathway-v1/student.dsr ]; then MODEL=$ROOT/models/pathway-v1/student.dsr; fi
if [ -z "$MODEL" ]; then
  MODEL=$OUT/student-seed${DSRNET_DEPLOY_SEED:-7}.dsr
  "$GOLDEN_TOOL" model --seed "${DSRNET_DEPLOY_SEED:-7}" --out "$MODEL"
fi
MODEL=$(realpath "$MODEL")
[ -f "$MODEL" ] || fail "model $MODEL not found"
GOLDEN=$OUT/golden.txt
"$GOLDEN_TOOL" write --model "$MODEL" --out "$GOLDEN"
echo "model: $MODEL ($(stat -c %s "$MODEL") bytes); golden: $GOLDEN ($(grep -c '^out ' "$GOLDEN") cases, $(grep -c '^guard ' "$GOLDEN") guard lines, $(grep -c '^guard .* 1$' "$GOLDEN") overridden)"
compare() { "$GOLDEN_TOOL" compare --golden "$GOLDEN" --actual "$1" --label "$2" || fail "$2 decisions differ from the host's"; }

# ---------------------------------------------------------------------------------------------
step "aarch64 Linux (qemu-user): runtime tests"
export CARGO_TARGET_AARCH64_UNKNOWN_LINUX_GNU_LINKER=aarch64-linux-gnu-gcc
export CARGO_TARGET_AARCH64_UNKNOWN_LINUX_GNU_RUNNER="qemu-aarch64 -L /usr/aarch64-linux-gnu"
cargo test -q -p dsrnet-runtime --features std --target aarch64-unknown-linux-gnu \
  || fail "dsrnet-runtime tests on aarch64"

step "aarch64 Linux (qemu-user): golden decisions"
cargo build -q -p dsrnet-deploy-golden --target aarch64-unknown-linux-gnu || fail "build dsrnet-golden for aarch64"
AARCH64_TOOL=$HOST_TARGET_DIR/aarch64-unknown-linux-gnu/debug/dsrnet-golden
readelf -h "$AARCH64_TOOL" | grep -q AArch64 || fail "$AARCH64_TOOL is not an aarch64 binary"
qemu-aarch64 -L /usr/aarch64-linux-gnu "$AARCH64_TOOL" decide --model "$MODEL" > "$OUT/aarch64.txt" \
  || fail "dsrnet-golden decide under qemu-aarch64"
compare "$OUT/aarch64.txt" aarch64-linux

# ---------------------------------------------------------------------------------------------
step "C ABI: header up to date"
cbindgen --quiet --config ffi/cbindgen.toml --crate dsrnet-ffi --output "$OUT/dsrnet.h" || fail "cbindgen"
if ! diff -u ffi/include/dsrnet.h "$OUT/dsrnet.h"; then
  fail "ffi/include/dsrnet.h is out of date: regenerate with cbindgen --config ffi/cbindgen.toml --crate dsrnet-ffi --output ffi/include/dsrnet.h"
fi
echo "ffi/include/dsrnet.h matches cbindgen's output"

CFLAGS="-std=c11 -O2 -Wall -Wextra -Werror -Wno-unused-parameter"
RUST_NATIVE_LIBS="-lgcc_s -lutil -lrt -lpthread -lm -ldl -lc"

step "C ABI (x86_64): test program against the static library"
cargo build -q -p dsrnet-ffi --release || fail "build dsrnet-ffi"
cc $CFLAGS -I ffi/include deploy/c/test_decide.c "$HOST_TARGET_DIR/release/libdsrnet_ffi.a" \
  $RUST_NATIVE_LIBS -o "$OUT/test_decide" || fail "compile deploy/c/test_decide.c"
"$OUT/test_decide" "$MODEL" "$GOLDEN" > "$OUT/c-x86_64.txt" || { grep -Ev '^(out|guard) ' "$OUT/c-x86_64.txt"; fail "C test program (x86_64)"; }
grep -Ev '^(out|guard) ' "$OUT/c-x86_64.txt"
compare "$OUT/c-x86_64.txt" c-abi-x86_64
# The same run under valgrind: no invalid read or write, no leak, on either side of the ABI.
valgrind -q --error-exitcode=3 --leak-check=full "$OUT/test_decide" "$MODEL" "$GOLDEN" > "$OUT/c-x86_64-valgrind.txt" \
  || fail "C test program under valgrind (status $?)"
echo "valgrind: $(tail -n 1 "$OUT/c-x86_64-valgrind.txt"), no memory error, no leak"

step "C ABI (aarch64, qemu-user): test program against the static library"
cargo build -q -p dsrnet-ffi --release --target aarch64-unknown-linux-gnu || fail "build dsrnet-ffi for aarch64"
aarch64-linux-gnu-gcc $CFLAGS -I ffi/include deploy/c/test_decide.c \
  "$HOST_TARGET_DIR/aarch64-unknown-linux-gnu/release/libdsrnet_ffi.a" $RUST_NATIVE_LIBS \
  -o "$OUT/test_decide-aarch64" || fail "cross-compile deploy/c/test_decide.c"
qemu-aarch64 -L /usr/aarch64-linux-gnu "$OUT/test_decide-aarch64" "$MODEL" "$GOLDEN" > "$OUT/c-aarch64.txt" \
  || { grep -Ev '^(out|guard) ' "$OUT/c-aarch64.txt"; fail "C test program (aarch64)"; }
grep -Ev '^(out|guard) ' "$OUT/c-aarch64.txt" | tail -n 1
compare "$OUT/c-aarch64.txt" c-abi-aarch64

step "C ABI (thumbv7em-none-eabihf): static library without std"
cargo build -q -p dsrnet-ffi --release --target thumbv7em-none-eabihf --no-default-features --features panic-handler \
  || fail "build dsrnet-ffi for thumbv7em without std"
FFI_M7=$HOST_TARGET_DIR/thumbv7em-none-eabihf/release/libdsrnet_ffi.a
ls -l "$FFI_M7"
# No heap: nothing in the archive calls an allocator (the `alloc` crate is not even linked).
ALLOC_SYMBOLS='^(__rust_alloc|__rust_alloc_zeroed|__rust_realloc|__rust_dealloc|malloc|calloc|realloc|free)$'
ffi_syms=$(arm-none-eabi-readelf -sW "$FFI_M7" 2>/dev/null) || fail "readelf $FFI_M7"
if echo "$ffi_syms" | awk '$7 == "UND" { print $8 }' | grep -E "$ALLOC_SYMBOLS"; then
  fail "the no_std C library references an allocator"
fi
echo "$ffi_syms" | awk '$7 != "UND" && $5 == "GLOBAL" && $8 ~ /^dsr_/ { print $8 }' | sort | tr '\n' ' '
echo "(exported; no allocator symbol referenced)"

# ---------------------------------------------------------------------------------------------
step "Cortex-M7 (qemu-system-arm mps2-an500): firmware"
FW_TARGET_DIR=$HOST_TARGET_DIR/cortex-m7
# Not --locked: a dependency the runtime gains must not break this build before someone
# refreshes deploy/cortex-m7/Cargo.lock (cargo then adds it, pinned versions stay pinned).
(cd deploy/cortex-m7 && DSRNET_MODEL="$MODEL" CARGO_TARGET_DIR="$FW_TARGET_DIR" cargo build -q --release) \
  || fail "build the Cortex-M7 firmware"
ELF=$FW_TARGET_DIR/thumbv7em-none-eabihf/release/dsrnet-deploy-cortex-m7
# run_firmware <elf> <name>: boots the image, output in $OUT/<name>.txt (and .err); fails
# unless it exited with status 0 after printing `done`.
run_firmware() {
  local status
  set +e
  # -icount shift=0: QEMU's virtual clock advances 1 ns per guest instruction, so the
  # firmware's SysTick readings count instructions (calibrated below); without it they follow
  # the host.
  timeout 120 qemu-system-arm -machine mps2-an500 -cpu cortex-m7 -icount shift=0 -semihosting-config enable=on,target=native \
    -nographic -monitor none -serial none -kernel "$1" > "$OUT/$2.txt" 2> "$OUT/$2.err"
  status=$?
  set -e
  cat "$OUT/$2.err" >&2
  if [ "$status" != 0 ]; then
    grep -Ev '^(out|guard) ' "$OUT/$2.txt" || true
    fail "$2 firmware exited with status $status (124 = timeout)"
  fi
  grep -qx done "$OUT/$2.txt" || fail "$2 firmware did not finish"
}
run_firmware "$ELF" cortex-m7
grep -Ev '^(out|guard) ' "$OUT/cortex-m7.txt" || true
fw_syms=$(arm-none-eabi-readelf -sW "$ELF") || fail "readelf $ELF"
if echo "$fw_syms" | awk '{ print $8 }' | grep -E "$ALLOC_SYMBOLS"; then
  fail "the firmware contains an allocator"
fi
compare "$OUT/cortex-m7.txt" cortex-m7

step "Cortex-M7: flash and RAM"
arm-none-eabi-size -A "$ELF" | grep -E '^(section|\.vector_table|\.text|\.rodata|\.data|\.bss|\.uninit) '
sec() { arm-none-eabi-size -A "$ELF" | awk -v s="$1" '$1 == s { print $2 }' | head -n 1; }
num() { local v; v=$(sec "$1"); echo "${v:-0}"; }
flash=$(( $(num .vector_table) + $(num .text) + $(num .rodata) + $(num .data) ))
static_ram=$(( $(num .data) + $(num .bss) + $(num .uninit) ))
read -r _ _ load_stack _ decide_stack _ _ < <(grep '^stack_high_water_bytes' "$OUT/cortex-m7.txt") \
  || fail "no stack figure in the firmware output"
stack=$(( load_stack > decide_stack ? load_stack : decide_stack ))
ram=$(( static_ram + stack ))
model_bytes=$(stat -c %s "$MODEL")
kib() { awk -v b="$1" 'BEGIN { printf "%.1f KiB", b / 1024 }'; }
# The embedded file: address and size of the static the firmware reads its weights from.
weights_sym="not found"
if read -r m_addr m_size m_type _ < <(arm-none-eabi-nm -S -C "$ELF" | grep 'MODEL::{{nested}}'); then
  weights_sym="address 0x$m_addr, $(( 16#$m_size )) bytes, symbol type $m_type (read-only data)"
fi
echo "flash: $flash bytes ($(kib $flash)) = vector table + code $(( $(num .text) )) + read-only data $(num .rodata) (model file $model_bytes, used in place) + .data $(num .data)"
echo "RAM:   $ram bytes ($(kib $ram)) = static $static_ram (.data + .bss: Scratch, Model) + stack high-water $stack (load $load_stack, decide $decide_stack)"
echo "model in flash: $weights_sym"
budget_ok=1
if [ "$flash" -le "$FLASH_TARGET_BYTES" ]; then echo "flash target $(kib $FLASH_TARGET_BYTES): met";
else echo "flash target $(kib $FLASH_TARGET_BYTES): MISSED by $(( flash - FLASH_TARGET_BYTES )) bytes"; budget_ok=0; fi
if [ "$ram" -le "$RAM_TARGET_BYTES" ]; then echo "RAM target $(kib $RAM_TARGET_BYTES): met";
else echo "RAM target $(kib $RAM_TARGET_BYTES): MISSED by $(( ram - RAM_TARGET_BYTES )) bytes"; budget_ok=0; fi
read -r _ _ tick_min _ tick_max _ tick_total _ n_dec < <(grep '^systick_ticks_per_decide' "$OUT/cortex-m7.txt") \
  || fail "no SysTick figure in the firmware output"
read -r _ _ guard_min _ guard_max _ guard_total _ _ < <(grep '^systick_ticks_per_guard' "$OUT/cortex-m7.txt") \
  || fail "no guard SysTick figure in the firmware output"
read -r _ _ cal_instr _ cal_ticks < <(grep '^systick_calibration' "$OUT/cortex-m7.txt") \
  || fail "no SysTick calibration in the firmware output"
awk -v mn="$tick_min" -v mx="$tick_max" -v tot="$tick_total" -v n="$n_dec" -v ci="$cal_instr" -v ct="$cal_ticks" \
    -v gmn="$guard_min" -v gmx="$guard_max" -v gtot="$guard_total" 'BEGIN {
  ipt = ci / ct
  printf "instructions per decide (QEMU -icount, %.1f instructions per SysTick tick by calibration; NOT cycles): min %.0f, mean %.0f, max %.0f\n", ipt, mn * ipt, tot / n * ipt, mx * ipt
  printf "instructions per boundary-guard choice (same clock, after each decide): min %.0f, mean %.0f, max %.0f\n", gmn * ipt, gtot / n * ipt, gmx * ipt
}'
if [ "$budget_ok" = 0 ] && [ "$BUDGETS" = enforce ]; then fail "Cortex-M7 memory targets missed (DSRNET_DEPLOY_BUDGETS=enforce)"; fi

# ---------------------------------------------------------------------------------------------
# fixture_checks <name> <what> <dsrnet-golden model options..>: a seeded random student of
# another shape than the shipped one and its host golden decisions, checked on aarch64
# (qemu-user), through the C ABI (x86_64, aarch64) and in a Cortex-M7 firmware image of its
# own. Artifacts are named after <name> (student-<name>-seed7.dsr, golden-<name>.txt,
# cortex-m7-<name>.txt, ..); the image has its own target dir, so the shipped model's ELF
# above stays the one on record. Its flash and RAM are printed, never enforced.
compare_with() { "$GOLDEN_TOOL" compare --golden "$1" --actual "$2" --label "$3" || fail "$3 decisions differ from the host's"; }
fixture_checks() {
  local name=$1 what=$2
  shift 2
  local model=$OUT/student-$name-seed${DSRNET_DEPLOY_SEED:-7}.dsr golden=$OUT/golden-$name.txt

  step "$what fixture: host golden decisions"
  "$GOLDEN_TOOL" model --seed "${DSRNET_DEPLOY_SEED:-7}" "$@" --out "$model" || fail "write the $what fixture"
  "$GOLDEN_TOOL" write --model "$model" --out "$golden" || fail "$what golden decisions"

  step "$what fixture: aarch64 Linux (qemu-user) and the C ABI (x86_64, aarch64)"
  qemu-aarch64 -L /usr/aarch64-linux-gnu "$AARCH64_TOOL" decide --model "$model" > "$OUT/aarch64-$name.txt" \
    || fail "dsrnet-golden decide ($what) under qemu-aarch64"
  compare_with "$golden" "$OUT/aarch64-$name.txt" "aarch64-linux-$name"
  "$OUT/test_decide" "$model" "$golden" > "$OUT/c-x86_64-$name.txt" \
    || { grep -Ev '^(out|guard) ' "$OUT/c-x86_64-$name.txt"; fail "C test program (x86_64, $what)"; }
  grep -E '^c_abi( model| golden| guard|:)' "$OUT/c-x86_64-$name.txt" || true
  compare_with "$golden" "$OUT/c-x86_64-$name.txt" "c-abi-x86_64-$name"
  qemu-aarch64 -L /usr/aarch64-linux-gnu "$OUT/test_decide-aarch64" "$model" "$golden" > "$OUT/c-aarch64-$name.txt" \
    || { grep -Ev '^(out|guard) ' "$OUT/c-aarch64-$name.txt"; fail "C test program (aarch64, $what)"; }
  grep -Ev '^(out|guard) ' "$OUT/c-aarch64-$name.txt" | tail -n 1
  compare_with "$golden" "$OUT/c-aarch64-$name.txt" "c-abi-aarch64-$name"

  step "$what fixture: Cortex-M7 (qemu-system-arm mps2-an500), a firmware image of its own"
  local fw_dir=$HOST_TARGET_DIR/cortex-m7-$name
  (cd deploy/cortex-m7 && DSRNET_MODEL="$model" CARGO_TARGET_DIR="$fw_dir" cargo build -q --release) \
    || fail "build the $what Cortex-M7 firmware"
  # Local: `num` reads the sections of $ELF, and the global one stays the shipped model's.
  local ELF=$fw_dir/thumbv7em-none-eabihf/release/dsrnet-deploy-cortex-m7
  run_firmware "$ELF" "cortex-m7-$name"
  grep -E '^(model|stack_high_water_bytes|done)' "$OUT/cortex-m7-$name.txt" || true
  compare_with "$golden" "$OUT/cortex-m7-$name.txt" "cortex-m7-$name"
  local fx_flash fx_static_ram fx_load_stack fx_decide_stack fx_stack fx_ram
  fx_flash=$(( $(num .vector_table) + $(num .text) + $(num .rodata) + $(num .data) ))
  fx_static_ram=$(( $(num .data) + $(num .bss) + $(num .uninit) ))
  read -r _ _ fx_load_stack _ fx_decide_stack _ _ < <(grep '^stack_high_water_bytes' "$OUT/cortex-m7-$name.txt") \
    || fail "no stack figure in the $what firmware output"
  fx_stack=$(( fx_load_stack > fx_decide_stack ? fx_load_stack : fx_decide_stack ))
  fx_ram=$(( fx_static_ram + fx_stack ))
  echo "$what firmware (report only): flash $fx_flash bytes ($(kib $fx_flash)), RAM $fx_ram bytes ($(kib $fx_ram)) = static $fx_static_ram + stack high-water $fx_stack (load $fx_load_stack, decide $fx_decide_stack), model file $(stat -c %s "$model") bytes"
}

fixture_checks per-kind "per-kind attention (format version 2)" --attention per-kind
fixture_checks action-set-2 "action set 2 (17 actions)" --action-set 2

step "done: aarch64 Linux, Cortex-M7 and the C ABI decide exactly like the host (shipped model, per-kind and action-set-2 fixtures)"
