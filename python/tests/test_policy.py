"""Policy: batched decisions through the runtime, equal to Rust's, and errors as exceptions."""

from __future__ import annotations

from pathlib import Path
from typing import Mapping

import numpy as np
import pytest

import dsrnet


def recorded_batch(n_uavs: int, seed: int, steps: int) -> dict[str, np.ndarray]:
    """Observations of a real episode, every UAV flying straight forward."""
    env = dsrnet.PathwayEnv(n_uavs, seed=seed)
    obs, _ = env.reset()
    seen = [obs[a] for a in env.agents]
    for _ in range(steps):
        if not env.agents:
            break
        obs, *_ = env.step({a: 1 for a in env.agents})
        seen.extend(obs.values())
    return dsrnet.stack(seen)


def test_decide_is_the_argmax_of_the_runtimes_q_values(student_path: Path) -> None:
    policy = dsrnet.Policy.load(student_path)
    assert policy.param_count == 4057
    assert (policy.d_model, policy.n_heads, policy.mlp_hidden) == (16, 2, [32, 32])
    batch = recorded_batch(8, 0, 30)
    q = policy.q_values(batch)
    actions = policy.decide(batch)
    assert q.shape == (len(actions), dsrnet.N_ACTIONS) and q.dtype == np.float32
    assert actions.dtype == np.int64
    assert np.array_equal(actions, np.argmax(q, axis=1))
    assert policy.fallbacks == 0


def test_rows_may_come_in_any_order_and_any_dtype(student_path: Path) -> None:
    policy = dsrnet.Policy.load(student_path)
    batch = recorded_batch(8, 1, 10)
    q = policy.q_values(batch)
    # Present rows moved to the end (absent rows first): the mask says which are present.
    shuffled = {k: np.flip(v, axis=1) if k != "own" else v for k, v in batch.items()}
    assert np.allclose(policy.q_values(shuffled), q, atol=1e-5)
    as_f64 = {k: v.astype(np.float64) for k, v in batch.items()}
    assert np.array_equal(policy.q_values(as_f64), q)


def test_python_decisions_equal_the_rust_runtimes(student_path: Path) -> None:
    policy = dsrnet.Policy.load(student_path)
    # In Rust: `Model::decide` on the raw observations of every flying UAV (DiscreteController).
    rust = dsrnet.evaluate(policy, 4, 3)
    # In Python: the same episodes, each step's features decided by `Policy.decide`.
    python = dsrnet.evaluate(policy.decide, 4, 3, name="policy")
    assert python.csv_row == rust.csv_row
    assert rust.episodes == 3 and 0.0 <= rust.success.low <= rust.success.value <= rust.success.high


def test_featurize_is_the_envs_featurizer() -> None:
    env = dsrnet.PathwayEnv(16, seed=4)
    env.reset()
    for _ in range(40):
        env.step({a: 1 for a in env.agents})
    sim = env.sim
    ours = dsrnet.featurize(sim.own_states(), sim.raw_entities())
    theirs = sim.features()
    for k in theirs:
        assert np.array_equal(ours[k], theirs[k]), k
    own, ents = sim.own_states(), sim.raw_entities()
    own["vel_mps"][0, 0] = np.inf
    with pytest.raises(ValueError, match="observation 0 cannot be featurized: own state holds"):
        dsrnet.featurize(own, ents)
    own = sim.own_states()
    ents["counts"][0] += 1
    with pytest.raises(ValueError, match="counts must be non-negative and sum"):
        dsrnet.featurize(own, ents)


def test_non_finite_input_hovers_like_the_runtime(student_path: Path) -> None:
    policy = dsrnet.Policy.load(student_path)
    batch = recorded_batch(2, 0, 0)
    batch["own"][0, 0] = np.nan
    actions = policy.decide(batch)
    assert actions[0] == 0  # Hover, the runtime's safe fallback
    assert policy.fallbacks == 1


def test_bad_input_raises_with_the_runtimes_message(student_path: Path, tmp_path: Path) -> None:
    with pytest.raises(OSError, match="reading"):
        dsrnet.Policy.load(tmp_path / "missing.dsr")
    corrupt = bytearray(student_path.read_bytes())
    corrupt[-1] ^= 0x55
    bad = tmp_path / "corrupt.dsr"
    bad.write_bytes(bytes(corrupt))
    with pytest.raises(ValueError, match="loading model .*corrupt.dsr: "):
        dsrnet.Policy.load(bad)
    with pytest.raises(ValueError, match="loading model <bytes>"):
        dsrnet.Policy.from_bytes(b"DSRN but not really")

    policy = dsrnet.Policy.load(student_path)
    batch = recorded_batch(2, 0, 0)
    with pytest.raises(ValueError, match=r"obs\['own'\] has shape \[13\]"):
        policy.decide({k: v[0] for k, v in batch.items()})
    with pytest.raises(ValueError, match=r"obs\['entities'\] has shape \[2, 16, 9\]"):
        policy.decide({**batch, "entities": batch["entities"][:, :, :9]})
    with pytest.raises(ValueError, match="batch sizes differ"):
        policy.decide({**batch, "mask": batch["mask"][:1]})
    with pytest.raises(KeyError, match="no 'kind' array"):
        policy.decide({k: v for k, v in batch.items() if k != "kind"})
    with pytest.raises(ValueError, match="not numeric"):
        policy.decide({**batch, "own": [["a"] * 13] * 2})


def test_evaluate_rejects_what_it_cannot_fly(student_path: Path) -> None:
    with pytest.raises(ValueError, match="unknown baseline 'rvo'"):
        dsrnet.evaluate("rvo", 2, 1)
    with pytest.raises(TypeError, match="controller must be"):
        dsrnet.evaluate(42, 2, 1)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="unsupported swarm size 0"):
        dsrnet.evaluate("orca", 0, 1)
    with pytest.raises(ValueError, match="episodes must be at least 1"):
        dsrnet.evaluate("orca", 2, 0)
    with pytest.raises(ValueError, match="got 1 actions for 2 UAVs|for 2 flying UAVs"):
        dsrnet.evaluate(lambda obs: [1], 2, 1)

    def boom(obs: Mapping[str, np.ndarray]) -> np.ndarray:
        raise ZeroDivisionError("inside the controller")

    with pytest.raises(ZeroDivisionError, match="inside the controller"):
        dsrnet.evaluate(boom, 2, 1)
