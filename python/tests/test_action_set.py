"""Action set 2 (17 actions, speed control) from Python: the policy's width and decisions,
the env's action space and checks, evaluation, and the ONNX export's output width."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import onnx
import pytest
from gymnasium import spaces
from pettingzoo.test import parallel_api_test

import dsrnet


def flown_batch(policy: dsrnet.Policy, n_uavs: int, seed: int) -> dict[str, np.ndarray]:
    """Every observation of one episode flown by `policy` in an env of its action set."""
    env = dsrnet.PathwayEnv(n_uavs, seed=seed, action_set=policy.action_set)
    obs, _ = env.reset()
    seen: list[dict[str, np.ndarray]] = []
    while env.agents:
        seen.extend(obs[a] for a in env.agents)
        actions = policy.decide(dsrnet.stack(obs[a] for a in env.agents))
        obs, *_ = env.step(dict(zip(env.agents, actions.tolist())))
    return dsrnet.stack(seen)


def test_the_names_cover_both_sets() -> None:
    assert (dsrnet.N_ACTIONS, dsrnet.MAX_ACTIONS) == (9, 17)
    assert len(dsrnet.ACTION_NAMES) == 17
    assert dsrnet.ACTION_NAMES[:9] == [
        "Hover",
        "Forward",
        "ForwardLeft",
        "ForwardRight",
        "Left",
        "Right",
        "Up",
        "Down",
        "Backward",
    ]
    assert dsrnet.ACTION_NAMES[9:] == ["Slow" + n for n in dsrnet.ACTION_NAMES[1:9]]


def test_a_set_2_policy_scores_17_actions_and_keeps_the_first_nine(
    student_path: Path, set_2_student_path: Path
) -> None:
    v1 = dsrnet.Policy.load(student_path)
    v2 = dsrnet.Policy.load(set_2_student_path)
    assert (v1.n_actions, v1.action_set) == (9, 1)
    assert (v2.n_actions, v2.action_set) == (17, 2)
    assert v2.param_count == 4057 + 8 * 33
    batch = flown_batch(v2, 8, 0)
    q1, q2 = v1.q_values(batch), v2.q_values(batch)
    assert q1.shape == (len(q1), 9) and q2.shape == (len(q1), 17)
    # The shared head rows compute the same bits.
    assert np.array_equal(q2[:, :9], q1)
    actions = v2.decide(batch)
    assert np.array_equal(actions, np.argmax(q2, axis=1))
    assert (actions >= 9).any(), "no half-speed decision in a whole episode"
    assert v2.fallbacks == 0


def test_python_decisions_of_a_set_2_policy_equal_the_rust_runtimes(
    set_2_student_path: Path,
) -> None:
    policy = dsrnet.Policy.load(set_2_student_path)
    rust = dsrnet.evaluate(policy, 4, 3)
    python = dsrnet.evaluate(policy.decide, 4, 3, name="policy", action_set=policy.action_set)
    assert python.csv_row == rust.csv_row
    assert dsrnet.evaluate(policy, 4, 3, action_set=2).csv_row == rust.csv_row
    with pytest.raises(ValueError, match="expected the policy's, 2, found 1"):
        dsrnet.evaluate(policy, 4, 1, action_set=1)
    # A set-1 callable (the default) may not answer with a half-speed action.
    with pytest.raises(ValueError, match=r"outside 0\.\.9 \(action set 1\)"):
        dsrnet.evaluate(lambda obs: np.full(len(obs["own"]), 12), 2, 1)


def test_the_env_takes_the_actions_of_its_set() -> None:
    v1, v2 = dsrnet.PathwayEnv(2, seed=0), dsrnet.PathwayEnv(2, seed=0, action_set=2)
    assert v1.action_space("uav_0") == spaces.Discrete(9) and v1.action_set == 1
    assert v2.action_space("uav_0") == spaces.Discrete(17) and v2.action_set == 2
    v1.reset()
    v2.reset()
    with pytest.raises(ValueError, match=r"action 9 of UAV 0 is outside 0\.\.9 \(action set 1\)"):
        v1.step({"uav_0": 9})
    with pytest.raises(ValueError, match=r"outside 0\.\.17 \(action set 2\)"):
        v2.step({"uav_0": 17})
    with pytest.raises(ValueError, match="expected 1 .9 actions. or 2 .17 actions., found 3"):
        dsrnet.PathwayEnv(2, action_set=3)
    # Half speed: from the same start, SlowForward covers about half of Forward's distance.
    fast, slow = (dsrnet.PathwayEnv(1, seed=4, action_set=2) for _ in range(2))
    fast.reset()
    slow.reset()
    start = fast.sim.own_states()["goal_rel_m"][0].copy()
    for _ in range(30):
        fast.step({"uav_0": dsrnet.ACTION_NAMES.index("Forward")})
        slow.step({"uav_0": dsrnet.ACTION_NAMES.index("SlowForward")})
    d_fast = np.linalg.norm(start - fast.sim.own_states()["goal_rel_m"][0])
    d_slow = np.linalg.norm(start - slow.sim.own_states()["goal_rel_m"][0])
    assert 0.45 < d_slow / d_fast < 0.55, (d_slow, d_fast)


def test_a_set_2_env_passes_the_pettingzoo_api_test() -> None:
    parallel_api_test(dsrnet.PathwayEnv(4, seed=3, action_set=2), num_cycles=300)


def test_the_onnx_export_of_a_set_2_policy_has_17_outputs(set_2_student_path: Path) -> None:
    # Parity under ONNX Runtime: test_onnx.py, whose models include this one.
    model = onnx.load_from_string(dsrnet.Policy.load(set_2_student_path).to_onnx())
    dims = model.graph.output[0].type.tensor_type.shape.dim
    assert dims[0].dim_param == "batch" and dims[1].dim_value == 17
    meta = {p.key: p.value for p in model.metadata_props}
    assert meta["action_set_version"] == "2"
