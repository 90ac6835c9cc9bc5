"""Python against the Rust command line: the same seed gives the same episode, the same
metrics, the same ONNX file."""

from __future__ import annotations

import csv
import json
import subprocess
from pathlib import Path

import pytest

import dsrnet

N_UAVS = 4
EPISODES = 3


def run_rust_eval(rust_bin: Path, student_path: Path, out: Path) -> None:
    subprocess.run(
        [
            str(rust_bin),
            "eval",
            "--model",
            str(student_path),
            "--controller",
            "orca",
            "--uavs",
            str(N_UAVS),
            "--episodes",
            str(EPISODES),
            "--out",
            str(out),
            "--render",
        ],
        check=True,
        capture_output=True,
        text=True,
    )


def test_python_episodes_and_metrics_equal_rusts(
    rust_bin: Path, student_path: Path, tmp_path: Path
) -> None:
    run_rust_eval(rust_bin, student_path, tmp_path)

    # 1. The episode of seed 0 flown from Python through the PettingZoo API, each step's
    #    decisions by Policy.decide, against the trajectory `dsrnet eval --render` wrote.
    policy = dsrnet.Policy.load(student_path)
    env = dsrnet.PathwayEnv(N_UAVS, seed=0, render_mode="json")
    obs, _ = env.reset()
    while env.agents:
        actions = policy.decide(dsrnet.stack(obs[a] for a in env.agents))
        obs, *_ = env.step(dict(zip(env.agents, actions.tolist())))
    rendered = env.render()
    assert rendered is not None
    python_traj = json.loads(rendered)
    rust_traj = json.loads((tmp_path / f"student_n{N_UAVS}_seed0.json").read_text())
    assert len(python_traj["frames"]) == len(rust_traj["frames"]) > 1
    assert python_traj == rust_traj

    # 2. The metrics rows: the student decided from Python (a callable), ORCA in Rust.
    with open(tmp_path / "metrics.csv", newline="") as f:
        rust_rows = {row[1]: ",".join(row) for row in csv.reader(f) if row[0] != "scenario"}
    student = dsrnet.evaluate(policy.decide, N_UAVS, EPISODES, name="student")
    orca = dsrnet.evaluate("orca", N_UAVS, EPISODES)
    assert student.csv_row == rust_rows["student"]
    assert orca.csv_row == rust_rows["orca"]


def test_a_guarded_policy_flies_as_dsrnet_eval_guard_does(
    rust_bin: Path, student_path: Path, tmp_path: Path
) -> None:
    # 200 episodes of 2 UAVs (about a second): on these seeds the unguarded student hits a
    # side wall (1 % of UAVs), so the guarded row differs from the unguarded one and the
    # comparison is not of two identical runs.
    n_uavs, episodes = 2, 200
    subprocess.run(
        [
            str(rust_bin),
            "eval",
            "--model",
            str(student_path),
            "--guard",
            "--uavs",
            str(n_uavs),
            "--episodes",
            str(episodes),
            "--out",
            str(tmp_path),
        ],
        check=True,
        capture_output=True,
        text=True,
    )
    with open(tmp_path / "metrics.csv", newline="") as f:
        rust_rows = {row[1]: ",".join(row) for row in csv.reader(f) if row[0] != "scenario"}
    assert rust_rows["student+guard"] != rust_rows["student"]
    policy = dsrnet.Policy.load(student_path)
    guarded = dsrnet.evaluate(policy, n_uavs, episodes, name="student+guard", guard=True)
    plain = dsrnet.evaluate(policy, n_uavs, episodes, name="student")
    assert guarded.csv_row == rust_rows["student+guard"]
    assert plain.csv_row == rust_rows["student"]
    with pytest.raises(ValueError, match="guards a dsrnet.Policy"):
        dsrnet.evaluate("orca", n_uavs, 1, guard=True)


def test_cli_export_onnx_writes_the_python_export(
    rust_bin: Path, student_path: Path, tmp_path: Path
) -> None:
    out = tmp_path / "student.onnx"
    subprocess.run(
        [str(rust_bin), "export-onnx", str(student_path), str(out)], check=True, capture_output=True
    )
    assert out.read_bytes() == dsrnet.export_onnx(student_path)
    bad = subprocess.run(
        [str(rust_bin), "export-onnx", str(tmp_path / "missing.dsr"), str(out)],
        capture_output=True,
        text=True,
    )
    assert bad.returncode != 0 and "reading" in bad.stderr
