"""``PathwayEnv``: the Rust ``pathway-v1`` world as a PettingZoo ``ParallelEnv``.

Every step goes through the Rust sim (``dsrnet_sim::Env::step``): a discrete action is
turned into a velocity by ``Action::velocity_command`` exactly as on the UAV, observations
are the runtime's feature vectors, rewards the sim's per-UAV rewards. Agents ``uav_0 ..
uav_{N-1}`` leave ``agents`` when they arrive or crash (terminated) or when the episode hits
the step limit (truncated).
"""

from __future__ import annotations

import functools
from typing import Any, Optional

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from dsrnet import _dsrnet

#: The first training seed (evaluation uses seeds 0 .. E, training seeds from 1,000,000).
FIRST_TRAINING_SEED = 1_000_000


def _observation_space() -> spaces.Dict:
    # Every feature is clipped to ±10 by the featurizer; kind and mask are 0 or 1.
    clip = 10.0
    f32 = np.float32
    e, d_own, d_ent = _dsrnet.MAX_ENTITIES, _dsrnet.D_OWN, _dsrnet.D_ENT
    return spaces.Dict(
        {
            "own": spaces.Box(-clip, clip, (d_own,), f32),
            "entities": spaces.Box(-clip, clip, (e, d_ent), f32),
            "kind": spaces.Box(0.0, 1.0, (e,), f32),
            "mask": spaces.Box(0.0, 1.0, (e,), f32),
        }
    )


class PathwayEnv(ParallelEnv):
    """``n_uavs`` UAVs crossing the ``pathway`` corridor, one agent each.

    Args:
        n_uavs: swarm size (1 .. 1024; the sim says which sizes fit the start zones).
        scenario: ``"pathway-v1"`` (the frozen benchmark), ``"pathway-v1-no-obstacles"``,
            or a robustness preset (``"pathway-v1-noise"``, ``"pathway-v1-latency"``,
            ``"pathway-v1-intruders"``, ``"pathway-v1-dense"``; docs/WORLD.md). The
            observations are then the corrupted ones every controller gets; an intruder's
            action is ignored (it flies straight at its goal).
        seed: episode seed of the first ``reset()`` without a seed; each later seedless
            reset takes the next one. ``reset(seed=s)`` plays the episode of seed ``s``,
            the same world Rust's ``Env::reset(s)`` builds.
        render_mode: ``"svg"`` or ``"json"``: ``render()`` returns the episode so far as the
            sim's SVG picture or trajectory JSON (the format ``dsrnet eval --render`` writes).
        action_set: the discrete actions ``step`` takes, by version: ``1`` (default, 9
            actions: hover and eight directions at full speed, every shipped model) or ``2``
            (17: those, then the same eight directions at half speed). Pass a policy's,
            ``PathwayEnv(n, action_set=policy.action_set)``, to fly it; ``action_space`` is
            ``Discrete`` of that set's size, indexed like :data:`dsrnet.ACTION_NAMES`.

    Observations: see :mod:`dsrnet` (``own``, ``entities``, ``kind``, ``mask``). ``infos``
    holds per agent the raw ``own`` state and ``entities`` arrays the features were computed
    from, the mixer's ``global_state`` row (10,), the ``team_reward`` and what happened this
    step. ``state()`` is the global state of every UAV, ``(N, 10)``.
    """

    metadata = {
        "name": "dsrnet_pathway_v1",
        "render_modes": ["svg", "json"],
        "is_parallelizable": True,
    }

    def __init__(
        self,
        n_uavs: int,
        scenario: str = "pathway-v1",
        seed: int = FIRST_TRAINING_SEED,
        render_mode: Optional[str] = None,
        action_set: int = 1,
    ) -> None:
        if render_mode not in (None, "svg", "json"):
            raise ValueError(f"render_mode must be None, 'svg' or 'json', not {render_mode!r}")
        if seed < 0:
            raise ValueError(f"seed must be non-negative, not {seed}")
        self.render_mode = render_mode
        self._env = _dsrnet.Env(n_uavs, scenario, render_mode is not None, action_set)
        self.scenario = scenario
        self.possible_agents = [f"uav_{i}" for i in range(self._env.n_uavs)]
        self.agents: list[str] = []
        self._next_seed = seed
        self._space = _observation_space()
        # The set's actions only: the sim refuses an index past them.
        self._action_space = spaces.Discrete(self._env.n_actions)
        self._flying = np.zeros(self._env.n_uavs, dtype=bool)

    @functools.lru_cache(maxsize=None)
    def observation_space(self, agent: str) -> spaces.Space:
        return self._space

    @functools.lru_cache(maxsize=None)
    def action_space(self, agent: str) -> spaces.Space:
        return self._action_space

    @property
    def action_set(self) -> int:
        """The version of the action set ``step`` takes (1 or 2)."""
        return self._env.action_set

    @property
    def max_steps(self) -> int:
        """The step limit: episodes still flying there are truncated."""
        return self._env.max_steps

    @property
    def sim(self) -> _dsrnet.Env:
        """The underlying Rust env (arrays for every UAV at once)."""
        return self._env

    def reset(
        self, seed: Optional[int] = None, options: Optional[dict] = None
    ) -> tuple[dict[str, dict[str, np.ndarray]], dict[str, dict[str, Any]]]:
        if seed is None:
            seed = self._next_seed
        if seed < 0:
            raise ValueError(f"seed must be non-negative, not {seed}")
        self._env.reset(int(seed))
        self._next_seed = int(seed) + 1
        self._flying = self._env.alive().copy()
        self.agents = [a for a, f in zip(self.possible_agents, self._flying) if f]
        step = {"team_reward": 0.0}
        return self._observations(self._flying), self._infos(self._flying, step)

    def step(self, actions: dict[str, int]) -> tuple[
        dict[str, dict[str, np.ndarray]],
        dict[str, float],
        dict[str, bool],
        dict[str, bool],
        dict[str, dict[str, Any]],
    ]:
        if self._env.done or not self.agents:
            raise RuntimeError("the episode is over: call reset()")
        unknown = set(actions) - set(self.agents)
        if unknown:
            raise ValueError(f"actions for agents not flying: {sorted(unknown)}")
        a = np.zeros(self._env.n_uavs, dtype=np.int64)
        for i, agent in enumerate(self.possible_agents):
            if agent in actions:
                a[i] = int(actions[agent])
        # Agents that sent no action hover (action 0), as the runtime's safe fallback does.
        was_flying = self._flying
        out = self._env.step(a)
        now_flying = self._env.alive().copy()
        truncated_all = bool(out["timed_out"])
        obs = self._observations(was_flying)
        infos = self._infos(was_flying, out)
        rewards: dict[str, float] = {}
        terminated: dict[str, bool] = {}
        truncated: dict[str, bool] = {}
        for i in np.flatnonzero(was_flying).tolist():
            agent = self.possible_agents[i]
            rewards[agent] = float(out["rewards"][i])
            left = not now_flying[i]
            terminated[agent] = bool(left)
            truncated[agent] = bool(truncated_all and not left)
        self._flying = now_flying & (not truncated_all)
        self.agents = [a for a, f in zip(self.possible_agents, self._flying) if f]
        return obs, rewards, terminated, truncated, infos

    def state(self) -> np.ndarray:
        """The mixer's global state, one row per UAV: ``(N, 10)``."""
        return self._env.global_state()

    def render(self) -> Optional[str]:
        if self.render_mode is None:
            return None
        if self.render_mode == "svg":
            return self._env.render_svg()
        return self._env.render_json()

    def close(self) -> None:
        pass

    def _observations(self, which: np.ndarray) -> dict[str, dict[str, np.ndarray]]:
        f = self._env.features()
        return {
            self.possible_agents[i]: {k: f[k][i] for k in ("own", "entities", "kind", "mask")}
            for i in np.flatnonzero(which).tolist()
        }

    def _infos(self, which: np.ndarray, step: dict[str, Any]) -> dict[str, dict[str, Any]]:
        raw = self._env.raw_entities()
        own = self._env.own_states()
        state = self._env.global_state()
        ends = np.cumsum(raw["counts"])
        starts = ends - raw["counts"]
        infos: dict[str, dict[str, Any]] = {}
        for i in np.flatnonzero(which).tolist():
            s, e = starts[i], ends[i]
            info: dict[str, Any] = {
                "own": {k: v[i] for k, v in own.items()},
                "entities": {
                    k: raw[k][s:e] for k in ("kind", "rel_pos_m", "rel_vel_mps", "radius_m")
                },
                "global_state": state[i],
                "team_reward": float(step["team_reward"]),
            }
            for k in ("arrived", "uav_collision", "obstacle_collision"):
                if k in step:
                    info[k] = bool(step[k][i])
            infos[self.possible_agents[i]] = info
        return infos
