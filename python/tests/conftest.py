"""Shared fixtures: the shipped models, a per-kind and an action-set-2 model derived from the
shipped student, and the Rust `dsrnet` binary for cross-checks."""

from __future__ import annotations

import os
import struct
import zlib
from pathlib import Path
from typing import Optional

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
MODELS = ROOT / "models" / "pathway-v1"


@pytest.fixture(scope="session")
def student_path() -> Path:
    return MODELS / "student.dsr"


@pytest.fixture(scope="session")
def teacher_path() -> Path:
    return MODELS / "teacher.dsr"


def _put_varint(out: bytearray, v: int) -> None:
    while v >= 0x80:
        out.append(v & 0x7F | 0x80)
        v >>= 7
    out.append(v)


def _get_varint(b: bytes, at: int) -> tuple[int, int]:
    v = shift = 0
    while True:
        byte = b[at]
        at += 1
        v |= (byte & 0x7F) << shift
        if byte < 0x80:
            return v, at
        shift += 7


def _read_dsr(dsr: bytes) -> tuple[list[int], list[tuple[str, np.ndarray]]]:
    """A version-1 `.dsr` file's spec fields before the tensor table, in wire order
    (d_model, n_heads, the MLP length and widths, d_own, d_ent, n_actions, feature and
    action-set versions; docs/FORMAT.md), and its tensors by name, in table order."""
    magic, version, flags, spec_len, data_len, _ = struct.unpack_from("<4sHHIII", dsr)
    assert (magic, version, flags) == (b"DSRN", 1, 0), "expected a version-1 (shared) model"
    spec = dsr[20 : 20 + spec_len]
    data_start = -(-(20 + spec_len) // 16) * 16
    data = np.frombuffer(dsr, "<f4", data_len // 4, data_start)
    at, head = 0, []
    for _ in range(2):
        v, at = _get_varint(spec, at)
        head.append(v)
    n_mlp, at = _get_varint(spec, at)
    head.append(n_mlp)
    for _ in range(n_mlp + 5):
        v, at = _get_varint(spec, at)
        head.append(v)
    n_tensors, at = _get_varint(spec, at)
    tensors: list[tuple[str, np.ndarray]] = []
    for _ in range(n_tensors):
        n, at = _get_varint(spec, at)
        name = spec[at : at + n].decode()
        at += n
        rank, at = _get_varint(spec, at)
        shape = []
        for _ in range(rank):
            s, at = _get_varint(spec, at)
            shape.append(s)
        offset, at = _get_varint(spec, at)
        size = int(np.prod(shape))
        tensors.append((name, data[offset : offset + size].reshape(shape)))
    assert at == spec_len
    return head, tensors


def _write_dsr(
    head: list[int], tensors: list[tuple[str, np.ndarray]], attention_code: Optional[int]
) -> bytes:
    """A `.dsr` file of these spec fields and tensors (back to back, in this order): format
    version 1, or version 2 ending with `attention_code` when one is given."""
    out_spec = bytearray()
    for v in head:
        _put_varint(out_spec, v)
    _put_varint(out_spec, len(tensors))
    weights, offset = [], 0
    for name, w in tensors:
        _put_varint(out_spec, len(name))
        out_spec += name.encode()
        _put_varint(out_spec, w.ndim)
        for s in w.shape:
            _put_varint(out_spec, s)
        _put_varint(out_spec, offset)
        offset += w.size
        weights.append(w.astype("<f4").ravel())
    version = 1
    if attention_code is not None:
        _put_varint(out_spec, attention_code)
        version = 2
    # The weights start at the next 16-byte file offset, the gap zero-filled.
    body = bytes(out_spec).ljust(-(-(20 + len(out_spec)) // 16) * 16 - 20, b"\0")
    body += np.concatenate(weights).tobytes()
    # Header: magic, format version, flags, spec_len, data_len, CRC-32 of everything after.
    header = struct.pack(
        "<4sHHIII", b"DSRN", version, 0, len(out_spec), 4 * offset, zlib.crc32(body)
    )
    return header + body


def per_kind_from_shared(dsr: bytes, seed: int) -> bytes:
    """The shared-attention model `dsr` rewritten as a per-kind one (`.dsr` format version 2,
    docs/FORMAT.md). Every trained weight is kept, so scores and Q-values have a trained
    model's scale; `attn.o.w` grows from [d, d] to [d, 2d]: its trained columns read the UAV
    pool and seeded random columns of the same spread read the obstacle pool (not a copy of
    the trained ones, so that a graph swapping the two pools computes different Q-values)."""
    head, tensors = _read_dsr(dsr)
    rng = np.random.default_rng(seed)
    out = []
    for name, w in tensors:
        if name == "attn.o.w":
            obstacle = rng.normal(0.0, float(w.std()), w.shape).astype("<f4")
            w = np.concatenate([w, obstacle], axis=1)
        out.append((name, w))
    return _write_dsr(head, out, attention_code=1)  # 1 = per-kind


def set_2_from_set_1(dsr: bytes, seed: int) -> bytes:
    """The action-set-1 model `dsr` rewritten as an action-set-2 one (17 actions; still
    format version 1). Every weight is kept, so its first nine Q-values are the original
    model's; the eight half-speed head rows are the full-speed rows of the same directions
    (actions 1 to 8) plus seeded noise of a tenth of their spread, so that half-speed actions
    win some decisions and lose others."""
    head, tensors = _read_dsr(dsr)
    n_mlp = head[2]
    n_actions_at, action_set_at = 3 + n_mlp + 2, len(head) - 1
    assert (head[n_actions_at], head[action_set_at]) == (9, 1), "expected action set 1"
    head[n_actions_at], head[action_set_at] = 17, 2
    rng = np.random.default_rng(seed)
    out = []
    for name, w in tensors:
        if name in ("head.w", "head.b"):
            full = w[1:9]
            half = full + rng.normal(0.0, 0.1 * float(full.std()), full.shape)
            w = np.concatenate([w, half.astype("<f4")], axis=0)
        out.append((name, w))
    return _write_dsr(head, out, attention_code=None)


@pytest.fixture(scope="session")
def per_kind_student_path(tmp_path_factory: pytest.TempPathFactory, student_path: Path) -> Path:
    """A per-kind model with the student's sizes and trained weights (`per_kind_from_shared`)."""
    path = tmp_path_factory.mktemp("models") / "per-kind-student.dsr"
    path.write_bytes(per_kind_from_shared(student_path.read_bytes(), seed=0))
    return path


@pytest.fixture(scope="session")
def set_2_student_path(tmp_path_factory: pytest.TempPathFactory, student_path: Path) -> Path:
    """An action-set-2 model with the student's sizes and trained weights (`set_2_from_set_1`)."""
    path = tmp_path_factory.mktemp("models") / "set-2-student.dsr"
    path.write_bytes(set_2_from_set_1(student_path.read_bytes(), seed=0))
    return path


@pytest.fixture(scope="session")
def rust_bin() -> Path:
    """The `dsrnet` binary (DSRNET_BIN; `.ci/python.sh` builds it). Missing is a failure in
    CI and a skip elsewhere."""
    path = os.environ.get("DSRNET_BIN")
    if path and Path(path).is_file():
        return Path(path)
    message = "DSRNET_BIN does not name the dsrnet binary (cargo build --bin dsrnet)"
    if os.environ.get("CI"):
        pytest.fail(message)
    pytest.skip(message)
