"""Shared fixtures: the shipped models, a per-kind model derived from the shipped student,
and the Rust `dsrnet` binary for cross-checks."""

from __future__ import annotations

import os
import struct
import zlib
from pathlib import Path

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


def per_kind_from_shared(dsr: bytes, seed: int) -> bytes:
    """The shared-attention model `dsr` rewritten as a per-kind one (`.dsr` format version 2,
    docs/FORMAT.md). Every trained weight is kept, so scores and Q-values have a trained
    model's scale; `attn.o.w` grows from [d, d] to [d, 2d]: its trained columns read the UAV
    pool and seeded random columns of the same spread read the obstacle pool (not a copy of
    the trained ones, so that a graph swapping the two pools computes different Q-values)."""
    magic, version, flags, spec_len, data_len, _ = struct.unpack_from("<4sHHIII", dsr)
    assert (magic, version, flags) == (b"DSRN", 1, 0), "expected a version-1 (shared) model"
    spec = dsr[20 : 20 + spec_len]
    data_start = -(-(20 + spec_len) // 16) * 16
    data = np.frombuffer(dsr, "<f4", data_len // 4, data_start)
    # Spec fields in wire order: d_model, n_heads, mlp_hidden, d_own, d_ent, n_actions,
    # feature and action-set versions, then the tensor table.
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

    rng = np.random.default_rng(seed)
    out_spec = bytearray()
    for v in head:
        _put_varint(out_spec, v)
    _put_varint(out_spec, len(tensors))
    weights, offset = [], 0
    for name, w in tensors:
        if name == "attn.o.w":
            obstacle = rng.normal(0.0, float(w.std()), w.shape).astype("<f4")
            w = np.concatenate([w, obstacle], axis=1)
        _put_varint(out_spec, len(name))
        out_spec += name.encode()
        _put_varint(out_spec, w.ndim)
        for s in w.shape:
            _put_varint(out_spec, s)
        _put_varint(out_spec, offset)
        offset += w.size
        weights.append(w.astype("<f4").ravel())
    _put_varint(out_spec, 1)  # the attention code of version 2: 1 = per-kind
    # The weights start at the next 16-byte file offset, the gap zero-filled.
    body = bytes(out_spec).ljust(-(-(20 + len(out_spec)) // 16) * 16 - 20, b"\0")
    body += np.concatenate(weights).tobytes()
    # Header: magic, format version 2, flags, spec_len, data_len, CRC-32 of everything after.
    header = struct.pack("<4sHHIII", b"DSRN", 2, 0, len(out_spec), 4 * offset, zlib.crc32(body))
    return header + body


@pytest.fixture(scope="session")
def per_kind_student_path(tmp_path_factory: pytest.TempPathFactory, student_path: Path) -> Path:
    """A per-kind model with the student's sizes and trained weights (`per_kind_from_shared`)."""
    path = tmp_path_factory.mktemp("models") / "per-kind-student.dsr"
    path.write_bytes(per_kind_from_shared(student_path.read_bytes(), seed=0))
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
