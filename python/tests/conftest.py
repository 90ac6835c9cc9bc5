"""Shared fixtures: the shipped models and the Rust `dsrnet` binary for cross-checks."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
MODELS = ROOT / "models" / "pathway-v1"


@pytest.fixture(scope="session")
def student_path() -> Path:
    return MODELS / "student.dsr"


@pytest.fixture(scope="session")
def teacher_path() -> Path:
    return MODELS / "teacher.dsr"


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
