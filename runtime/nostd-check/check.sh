#!/usr/bin/env bash
# no_std proof: build runtime/nostd-check for thumbv7em-none-eabihf (Cortex-M4F/M7) with the
# runtime's default features, no std, no allocator. Fails if std or an allocator is needed.
# Prints the section sizes of the linked binary for the record.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
target=thumbv7em-none-eabihf
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$here/../../target/nostd-check}"
rustup target add "$target" >/dev/null 2>&1 || true
cd "$here"
cargo build --release --target "$target"
elf="$CARGO_TARGET_DIR/$target/release/dsrnet-nostd-check"
echo "no_std proof: linked $elf"
if command -v arm-none-eabi-size >/dev/null 2>&1; then
  arm-none-eabi-size -A "$elf"
elif command -v readelf >/dev/null 2>&1; then
  # Sections that occupy flash (.text, .rodata) or RAM (.data, .bss), sizes in bytes.
  readelf -SW "$elf" | sed -n 's/^ *\[ *[0-9]*\] *//p' |
    while read -r name _type _addr _off size _rest; do
      case "$name" in
        .text | .rodata | .data | .bss) printf '%-8s %8d bytes\n' "$name" "$((16#$size))" ;;
      esac
    done
else
  echo "binary size: $(wc -c <"$elf") bytes (no size tool found)"
fi
