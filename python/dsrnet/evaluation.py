"""``evaluate``: the ``pathway`` benchmark metrics with Wilson 95 % intervals.

The episodes run in Rust on the evaluation seeds ``first_seed .. first_seed + episodes``,
as ``dsrnet eval`` runs them, so a :class:`~dsrnet.Policy` or a baseline gets the same
figures here as on the command line.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable, Iterable, Mapping, Optional, Union

import numpy as np

from dsrnet import _dsrnet

#: What ``evaluate`` flies: a policy, a baseline name, or a function from the flying UAVs'
#: observation batch to their actions.
Controller = Union[_dsrnet.Policy, str, Callable[[Mapping[str, np.ndarray]], Any]]


@dataclass(frozen=True)
class Proportion:
    """A share with its Wilson 95 % interval."""

    value: float
    low: float
    high: float
    successes: int
    trials: int

    def __str__(self) -> str:
        return f"{100 * self.value:5.1f} [{100 * self.low:5.1f},{100 * self.high:5.1f}]"


@dataclass(frozen=True)
class Metrics:
    """The benchmark metrics of one controller at one swarm size (``dsrnet_sim::Metrics``)."""

    controller: str
    scenario: str
    n_uavs: int
    episodes: int
    #: Share of UAVs with no UAV–UAV collision.
    uav_uav_safe: Proportion
    #: Share of UAVs with no obstacle or wall collision.
    uav_obstacle_safe: Proportion
    #: Share of UAVs that arrived with no collision.
    success: Proportion
    #: Share of episodes in which every UAV succeeded.
    episode_success: Proportion
    #: Share of UAVs that arrived.
    arrived: Proportion
    #: Share of UAVs still flying at the step limit.
    timeout: Proportion
    #: Mean time to goal over arrived UAVs, seconds (None when none arrived).
    mean_time_to_goal_s: Optional[float]
    #: Mean over episodes of the smallest UAV–UAV centre distance, metres.
    mean_min_separation_m: float
    #: Smallest UAV–UAV centre distance over all episodes, metres.
    min_separation_m: float
    #: The row ``dsrnet eval`` writes to its metrics.csv for the same run.
    csv_row: str


_PROPORTIONS = (
    "uav_uav_safe",
    "uav_obstacle_safe",
    "success",
    "episode_success",
    "arrived",
    "timeout",
)


def evaluate(
    controller: Controller,
    n_uavs: int,
    episodes: int,
    scenario: str = "pathway-v1",
    first_seed: int = 0,
    name: Optional[str] = None,
    action_set: Optional[int] = None,
    guard: bool = False,
) -> Metrics:
    """Flies ``controller`` for ``episodes`` episodes of ``n_uavs`` UAVs.

    ``controller`` is a :class:`~dsrnet.Policy` (decided in Rust through the runtime), the
    name of a baseline (``"orca"``, ``"straight"``), or a callable that gets the batch of the
    flying UAVs' observations (UAV order) each step and returns one action index per UAV,
    e.g. ``policy.decide`` or an ONNX Runtime session wrapped in a function.

    ``action_set`` is the set a callable's indices belong to (default 1; 2 for a set-2
    policy's ``decide``: ``action_set=policy.action_set``). A policy flies its own set; if
    ``action_set`` is given it must be that one.

    ``guard=True`` flies a policy's decisions through the runtime's boundary guard, which
    replaces any action from which the UAV could no longer brake before a wall, the floor or
    the ceiling (``dsrnet eval --guard``; a policy only, else ``ValueError``).
    """
    d = _dsrnet.evaluate(
        controller, n_uavs, episodes, scenario, first_seed, name, action_set, guard
    )
    fields = dict(d)
    for k in _PROPORTIONS:
        fields[k] = Proportion(**d[k])
    return Metrics(**fields)


def format_table(results: Iterable[Metrics]) -> str:
    """The metrics as ``dsrnet eval``'s text table (percentages, Wilson 95 % intervals)."""
    rows = list(results)
    width = max([len("controller")] + [len(m.controller) for m in rows])
    head = (
        f"{'controller':<{width}} {'N':>3} {'eps':>5}  "
        + "  ".join(f"{k:<19}" for k in _PROPORTIONS)
        + f"  {'ttg_s':>7}  {'minsep_m':>7}"
    )
    lines = ["% of UAVs (episode_success: % of episodes), Wilson 95% intervals", head]
    for m in rows:
        ttg = "-" if m.mean_time_to_goal_s is None else f"{m.mean_time_to_goal_s:.2f}"
        cells = "  ".join(str(getattr(m, k)) for k in _PROPORTIONS)
        lines.append(
            f"{m.controller:<{width}} {m.n_uavs:>3} {m.episodes:>5}  {cells}  "
            f"{ttg:>7}  {m.mean_min_separation_m:>7.3f}"
        )
    return "\n".join(lines)
