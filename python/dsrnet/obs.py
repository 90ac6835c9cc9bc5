"""Observation batches: the four float32 arrays every API here (and the ONNX graph) takes."""

from __future__ import annotations

from typing import Iterable, Mapping

import numpy as np

#: Keys of an observation, in the ONNX graph's input order.
KEYS = ("own", "entities", "kind", "mask")


def stack(observations: Iterable[Mapping[str, np.ndarray]]) -> dict[str, np.ndarray]:
    """Stacks single observations (e.g. ``PathwayEnv`` values) into one batch.

    >>> import dsrnet
    >>> env = dsrnet.PathwayEnv(2, seed=0)
    >>> obs, _ = env.reset()
    >>> batch = dsrnet.stack(obs[a] for a in env.agents)
    >>> batch["entities"].shape
    (2, 16, 10)
    """
    items = list(observations)
    if not items:
        raise ValueError("stack needs at least one observation")
    return {k: np.stack([np.asarray(o[k], dtype=np.float32) for o in items]) for k in KEYS}
