#!/usr/bin/env bash
# The Python package (python/, `dsrnet`), called by .ci/run as `bash .ci/python.sh`.
#
# In a fresh venv: installs the package with one `pip install ./python` (maturin builds the
# pyo3 extension against the workspace crates) plus the test tools, builds the `dsrnet`
# binary for the Rust-side cross-checks, runs pytest (PettingZoo's parallel_api_test, same
# episode in Python and Rust, Python decisions equal the runtime's, ONNX checker and ONNX
# Runtime parity), mypy (stubtest of the .pyi against the extension), then the example
# script. Exits non-zero on any failure.
#
# Environment (optional): DSRNET_VENV (default: target/python-venv), CARGO_TARGET_DIR.
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$PWD
start_s=$(date +%s)
step() { echo; echo "=== python: $* ($(( $(date +%s) - start_s )) s)"; }
fail() { echo "python: FAILED: $*" >&2; exit 1; }

TARGET_DIR=${CARGO_TARGET_DIR:-$ROOT/target}
VENV=${DSRNET_VENV:-$TARGET_DIR/python-venv}

step "venv ($VENV)"
PYTHON=$(command -v python3 || true)
[ -n "$PYTHON" ] || fail "python3 not found"
"$PYTHON" --version
if ! "$PYTHON" -m venv --help >/dev/null 2>&1; then
  [ "$(id -u)" = 0 ] || fail "python3 has no venv module and apt-get needs root"
  apt-get update -q && apt-get install -y -q --no-install-recommends python3-venv </dev/null
fi
[ -x "$VENV/bin/python" ] || "$PYTHON" -m venv "$VENV" || fail "python3 -m venv $VENV"
PY=$VENV/bin/python
"$PY" -m pip install -q --upgrade pip || fail "pip upgrade"

step "pip install ./python[test] (maturin builds the extension)"
"$PY" -m pip install -q "./python[test]" || fail "pip install ./python[test]"
"$PY" -m pip list 2>/dev/null | grep -i -E "^(dsrnet|numpy|gymnasium|pettingzoo|onnx|onnxruntime|pytest|mypy) "

step "dsrnet binary for the Rust-side cross-checks"
cargo build -q --bin dsrnet || fail "cargo build --bin dsrnet"
export DSRNET_BIN=$TARGET_DIR/debug/dsrnet

step "pytest"
# From the repository root, so `import dsrnet` is the installed package, not python/dsrnet.
"$PY" -m pytest -q -rs -p no:cacheprovider python/tests || fail "pytest"

step "mypy: the .pyi stub against the built extension, and the package's type hints"
export MYPY_CACHE_DIR=$VENV/mypy-cache  # not in the work tree
"$PY" -m mypy.stubtest dsrnet._dsrnet || fail "stubtest dsrnet._dsrnet"
"$PY" -m mypy --ignore-missing-imports python/dsrnet python/tests python/examples || fail "mypy"

step "example: python/examples/fly_student.py"
"$PY" python/examples/fly_student.py --uavs 2,4 --episodes 5 || fail "example"

step "done"
