"""PathwayEnv: PettingZoo's own API test, determinism, truncation, infos, renders, errors."""

from __future__ import annotations

import json

import numpy as np
import pytest
from pettingzoo.test import parallel_api_test

import dsrnet


def hover_all(env: dsrnet.PathwayEnv) -> dict[str, int]:
    return {a: 0 for a in env.agents}


def test_pettingzoo_parallel_api_test() -> None:
    env = dsrnet.PathwayEnv(4, seed=3)
    # Random actions: every episode ends in crashes, arrivals or the step limit well within
    # 1,000 cycles.
    parallel_api_test(env, num_cycles=1000)


def test_observations_are_in_their_space_and_mask_the_absent_rows() -> None:
    env = dsrnet.PathwayEnv(8, seed=0)
    obs, infos = env.reset()
    assert env.agents == [f"uav_{i}" for i in range(8)]
    for agent, o in obs.items():
        assert env.observation_space(agent).contains(o)
        n = int(o["mask"].sum())
        # The mask marks exactly the sensed entities, which the infos list raw.
        assert n == len(infos[agent]["entities"]["radius_m"])
        assert np.all(o["mask"][:n] == 1) and np.all(o["mask"][n:] == 0)
        assert np.all(o["entities"][n:] == 0)
        kinds = infos[agent]["entities"]["kind"]
        # UAVs first, then obstacles, in the features as in the raw list.
        assert np.array_equal(o["kind"][:n], np.sort(kinds).astype(np.float32))
        assert infos[agent]["global_state"].shape == (dsrnet.GLOBAL_STATE_DIM,)
    assert env.state().shape == (8, dsrnet.GLOBAL_STATE_DIM)


def test_same_seed_same_episode_and_seedless_resets_advance() -> None:
    def run(seed: int) -> list[np.ndarray]:
        env = dsrnet.PathwayEnv(4)
        obs, _ = env.reset(seed=seed)
        frames = [np.stack([obs[a]["own"] for a in sorted(obs)])]
        rng = np.random.default_rng(5)
        while env.agents:
            obs, *_ = env.step({a: int(rng.integers(9)) for a in env.agents})
            frames.append(np.stack([o["own"] for o in obs.values()]))
        return frames

    a, b = run(11), run(11)
    assert len(a) == len(b) and all(np.array_equal(x, y) for x, y in zip(a, b))
    c = run(12)
    assert not np.array_equal(a[0], c[0])

    env = dsrnet.PathwayEnv(2, seed=40)
    env.reset()
    assert env.sim.seed == 40
    env.reset()
    assert env.sim.seed == 41


def test_hovering_swarm_is_truncated_at_the_step_limit() -> None:
    env = dsrnet.PathwayEnv(2, seed=0)
    env.reset()
    steps = 0
    total = {a: 0.0 for a in env.agents}
    while env.agents:
        _, rewards, terminated, truncated, infos = env.step(hover_all(env))
        steps += 1
        for a, r in rewards.items():
            total[a] += r
    assert steps == env.max_steps == 400
    assert all(truncated.values()) and not any(terminated.values())
    # Hovering earns the time penalty each step, nothing else (no progress, no crash).
    assert all(t < 0 for t in total.values())
    with pytest.raises(RuntimeError, match="reset"):
        env.step({})


def test_rewards_are_the_sims_and_terminations_follow_arrivals_and_crashes() -> None:
    env = dsrnet.PathwayEnv(4, seed=2)
    env.reset()
    forward = 1
    while env.agents:
        flying = list(env.agents)
        _, rewards, terminated, truncated, infos = env.step({a: forward for a in flying})
        assert set(rewards) == set(flying)
        team = sum(rewards.values()) / 4
        assert infos[flying[0]]["team_reward"] == pytest.approx(team, rel=1e-5, abs=1e-6)
        for a in flying:
            left = infos[a]["arrived"] or infos[a]["uav_collision"] or infos[a]["obstacle_collision"]
            assert terminated[a] == left
    summary = env.sim.summary()
    assert summary["done"] and "flying" not in summary["status"]


def test_render_gives_the_sims_svg_and_json() -> None:
    env = dsrnet.PathwayEnv(2, seed=0, render_mode="json")
    env.reset()
    for _ in range(3):
        env.step({a: 1 for a in env.agents})
    rendered = env.render()
    assert rendered is not None
    trajectory = json.loads(rendered)
    assert trajectory["seed"] == 0 and trajectory["n_uavs"] == 2
    assert len(trajectory["frames"]) == 4
    svg_env = dsrnet.PathwayEnv(2, seed=0, render_mode="svg")
    svg_env.reset()
    svg_env.step({a: 1 for a in svg_env.agents})
    svg = svg_env.render()
    assert svg is not None and svg.lstrip().startswith("<svg") and "pathway-v1" in svg
    assert dsrnet.PathwayEnv(2).render() is None


def test_bad_input_raises_with_the_sims_message() -> None:
    with pytest.raises(ValueError, match="unsupported swarm size 0"):
        dsrnet.PathwayEnv(0)
    with pytest.raises(ValueError, match="unsupported swarm size 5000"):
        dsrnet.PathwayEnv(5000)
    with pytest.raises(ValueError, match="unknown scenario"):
        dsrnet.PathwayEnv(2, scenario="pathway-v2")
    with pytest.raises(ValueError, match="render_mode"):
        dsrnet.PathwayEnv(2, render_mode="rgb_array")
    env = dsrnet.PathwayEnv(2, seed=0)
    env.reset()
    with pytest.raises(ValueError, match="outside 0..9"):
        env.step({"uav_0": 9})
    with pytest.raises(ValueError, match="not flying"):
        env.step({"uav_7": 1})
    with pytest.raises(ValueError, match="got 3 actions for 2 UAVs"):
        env.sim.step([1, 1, 1])
    with pytest.raises(RuntimeError, match="record=True"):
        env.sim.render_json()


def test_robustness_presets_by_name_corrupt_the_observations_and_mark_intruders() -> None:
    # Noise: same seed, same world and the same noisy observations; another world's noise
    # never reaches pathway-v1.
    # 16 UAVs: their start zone is crowded enough that every UAV senses neighbours at reset.
    def entities(scenario: str) -> np.ndarray:
        env = dsrnet.PathwayEnv(16, scenario=scenario, seed=3)
        _, infos = env.reset()
        return np.concatenate([infos[a]["entities"]["rel_pos_m"] for a in env.agents])

    assert len(entities("pathway-v1")) > 0, "the comparison below needs sensed entities"
    assert np.array_equal(entities("pathway-v1-noise"), entities("pathway-v1-noise"))
    assert not np.array_equal(entities("pathway-v1-noise"), entities("pathway-v1"))
    for scenario in ("pathway-v1-latency", "pathway-v1-dense"):
        dsrnet.PathwayEnv(4, scenario=scenario).reset()
    intruders = dsrnet.PathwayEnv(16, scenario="pathway-v1-intruders", seed=0)
    intruders.reset()
    assert int(intruders.sim.summary()["intruder"].sum()) == 4
    with pytest.raises(ValueError, match="pathway-v1-intruders"):
        dsrnet.PathwayEnv(2, scenario="pathway-v2")
