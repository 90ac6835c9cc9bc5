"""ONNX export: a valid graph whose Q-values match the runtime's within 1e-5 under ONNX Runtime,
for the shipped models (shared attention, action set 1), a per-kind one and a set-2 one."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import onnx
import onnxruntime as ort
import pytest

import dsrnet

TOLERANCE = 1e-5


def session(model: bytes) -> ort.InferenceSession:
    options = ort.SessionOptions()
    options.intra_op_num_threads = 1
    return ort.InferenceSession(model, options, providers=["CPUExecutionProvider"])


def ball(rng: np.random.Generator, n: int, radius: float) -> np.ndarray:
    """`n` points uniform in a ball of `radius`."""
    v = rng.normal(size=(n, 3))
    v /= np.linalg.norm(v, axis=1, keepdims=True) + 1e-12
    return v * radius * rng.random((n, 1)) ** (1 / 3)


def random_batch(rng: np.random.Generator, b: int) -> dict[str, np.ndarray]:
    """Random raw observations of what a pathway-v1 UAV can sense, through the runtime's
    featurizer: own position and goal anywhere in the corridor, any velocity up to the speed
    limit, 0 to 20 entities of random kinds within the 5 m sensing range (UAVs with their
    velocities, balls moving, pillar points still). In a quarter of the batch the present
    rows are scattered rather than first."""
    lo, hi = np.array([0.0, -6.0, 0.0]), np.array([40.0, 6.0, 6.0])
    pos = rng.uniform(lo, hi, (b, 3))
    vel = ball(rng, b, 2.0)
    counts = rng.integers(0, 21, b)
    m = int(counts.sum())
    kind = rng.integers(0, 2, m)
    owner = np.repeat(np.arange(b), counts)
    pillar = (kind == 1) & (rng.random(m) < 0.5)
    entity_vel = np.where((kind == 0)[:, None], ball(rng, m, 2.0), ball(rng, m, 1.5))
    entity_vel[pillar] = 0.0
    radius = np.where(kind == 0, 0.2, np.where(pillar, 0.0, 0.5))
    own = {
        "vel_mps": vel,
        "goal_rel_m": rng.uniform(lo, hi, (b, 3)) - pos,
        "wall_clearance_m": np.concatenate([pos - lo, hi - pos], axis=1)[:, [0, 3, 1, 4, 2, 5]],
        "radius_m": np.full(b, 0.2),
    }
    entities = {
        "counts": counts,
        "kind": kind,
        "rel_pos_m": ball(rng, m, 5.0),
        "rel_vel_mps": entity_vel - vel[owner],
        "radius_m": radius,
    }
    batch = dsrnet.featurize(own, entities)
    for i in np.flatnonzero(rng.random(b) < 0.25):
        order = rng.permutation(dsrnet.MAX_ENTITIES)
        for k in ("entities", "kind", "mask"):
            batch[k][i] = batch[k][i][order]
    return batch


def recorded_batch(policy: dsrnet.Policy, n_uavs: int, seed: int) -> dict[str, np.ndarray]:
    """Every observation of one episode flown by `policy` (in an env of its action set)."""
    env = dsrnet.PathwayEnv(n_uavs, seed=seed, action_set=policy.action_set)
    obs, _ = env.reset()
    seen: list[dict[str, np.ndarray]] = []
    while env.agents:
        seen.extend(obs[a] for a in env.agents)
        batch = dsrnet.stack(obs[a] for a in env.agents)
        actions = policy.decide(batch)
        obs, *_ = env.step(dict(zip(env.agents, actions.tolist())))
    return dsrnet.stack(seen)


@pytest.fixture(
    scope="module", params=["student", "teacher", "per-kind student", "set-2 student"]
)
def model_path(
    request: pytest.FixtureRequest,
    student_path: Path,
    teacher_path: Path,
    per_kind_student_path: Path,
    set_2_student_path: Path,
) -> Path:
    return {
        "student": student_path,
        "teacher": teacher_path,
        "per-kind student": per_kind_student_path,
        "set-2 student": set_2_student_path,
    }[request.param]


def test_the_per_kind_fixture_is_a_per_kind_model(per_kind_student_path: Path) -> None:
    policy = dsrnet.Policy.load(per_kind_student_path)
    # The student's 4,057 parameters plus the obstacle pool's d² columns of attn.o.w.
    assert policy.param_count == 4057 + 16 * 16
    model = onnx.load_from_string(policy.to_onnx())
    meta = {p.key: p.value for p in model.metadata_props}
    assert meta["attention"] == "per-kind"
    assert sum(n.op_type == "Softmax" for n in model.graph.node) == 2


def test_graph_passes_the_onnx_checker(model_path: Path, tmp_path: Path) -> None:
    out = tmp_path / "model.onnx"
    data = dsrnet.export_onnx(model_path, out)
    assert out.read_bytes() == data
    assert dsrnet.Policy.load(model_path).to_onnx() == data
    model = onnx.load(out)
    onnx.checker.check_model(model, full_check=True)
    assert [i.name for i in model.graph.input] == ["own", "entities", "kind", "mask"]
    assert [o.name for o in model.graph.output] == ["q_values"]
    batch_dim = model.graph.input[0].type.tensor_type.shape.dim[0]
    assert batch_dim.dim_param == "batch"
    assert model.opset_import[0].version == 17


def test_q_values_match_the_runtime_on_random_observations(model_path: Path) -> None:
    policy = dsrnet.Policy.load(model_path)
    sess = session(policy.to_onnx())
    rng = np.random.default_rng(0)
    worst_abs = worst_scaled = 0.0
    for b in (1, 7, 2000):
        batch = random_batch(rng, b)
        (q_onnx,) = sess.run(["q_values"], batch)
        q_rust = policy.q_values(batch)
        assert q_onnx.shape == (b, policy.n_actions)
        diff = np.abs(q_onnx - q_rust)
        worst_abs = max(worst_abs, float(diff.max()))
        # Crowded random scenes reach |Q| ~ 70 for the teacher (flown episodes stay below ~6).
        # Two summation orders differ in proportion to the activations' size, not to the one
        # Q-value: a Q near 0 can be the difference of large terms. The row's largest |Q|
        # tracks that size, so beyond 1 the tolerance scales with it.
        scale = np.maximum(1.0, np.abs(q_rust).max(axis=1, keepdims=True))
        worst_scaled = max(worst_scaled, float((diff / scale).max()))
    print(
        f"{model_path.name}: random observations: max |q_onnx - q_runtime| = {worst_abs:.2e}, "
        f"max of it / max(1, max_a |q_a|) = {worst_scaled:.2e}"
    )
    assert worst_scaled <= TOLERANCE


def test_q_values_match_the_runtime_on_recorded_observations(model_path: Path) -> None:
    policy = dsrnet.Policy.load(model_path)
    sess = session(policy.to_onnx())
    batch = recorded_batch(policy, 8, 0)
    (q_onnx,) = sess.run(None, batch)
    q_rust = policy.q_values(batch)
    worst = float(np.max(np.abs(q_onnx - q_rust)))
    print(f"{model_path.name}: max |q_onnx - q_runtime| on {len(q_rust)} recorded = {worst:.2e}")
    assert worst <= TOLERANCE
    # Decisions agree wherever the runtime's best action is not within the tolerance of a tie.
    top2 = np.sort(q_rust, axis=1)[:, -2:]
    clear = top2[:, 1] - top2[:, 0] > 2 * TOLERANCE
    assert np.array_equal(np.argmax(q_onnx, axis=1)[clear], policy.decide(batch)[clear])


def test_absent_rows_cannot_leak_into_the_output(model_path: Path) -> None:
    policy = dsrnet.Policy.load(model_path)
    sess = session(policy.to_onnx())
    batch = random_batch(np.random.default_rng(1), 64)
    (clean,) = sess.run(None, batch)
    poisoned = dict(batch)
    poisoned["entities"] = np.where(batch["mask"][:, :, None] > 0.5, batch["entities"], np.nan)
    poisoned["entities"] = poisoned["entities"].astype(np.float32)
    (q,) = sess.run(None, poisoned)
    assert np.array_equal(q, clean)


def test_export_of_a_corrupt_model_raises(tmp_path: Path, student_path: Path) -> None:
    bad = tmp_path / "bad.dsr"
    bad.write_bytes(student_path.read_bytes()[:100])
    with pytest.raises(ValueError, match="cannot load the model"):
        dsrnet.export_onnx(bad)
    with pytest.raises(OSError, match="reading"):
        dsrnet.export_onnx(tmp_path / "none.dsr")
