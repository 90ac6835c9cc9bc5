"""dsrnet from Python: fly, evaluate and export DSRNet UAV collision-avoidance policies.

- :class:`PathwayEnv`: the Rust ``pathway-v1`` world as a PettingZoo ``ParallelEnv``.
- :class:`Policy`: a ``.dsr`` model deciding batches of observations through the Rust
  runtime (the decisions the UAV would make).
- :func:`evaluate`: the benchmark metrics of a policy, a baseline or any callable, with
  Wilson 95 % intervals; :func:`format_table` prints them.
- :func:`export_onnx`: the model as a standard ONNX graph (features + mask in, Q-values out).
- :func:`featurize`: raw observations (own state, sensed entities) to features, through the
  runtime's featurizer, for perception stacks other than the sim.

An observation is a dict of float32 arrays, the ONNX graph's inputs: ``own`` (13,),
``entities`` (16, 10), ``kind`` (16,) (0 UAV, 1 obstacle) and ``mask`` (16,) (1 present);
:func:`stack` batches them.

Actions are indices into :data:`ACTION_NAMES`: action set 1 (:data:`N_ACTIONS` = 9, every
shipped model and the default) is hover and eight directions at full speed; action set 2
(:data:`MAX_ACTIONS` = 17) adds the same eight at half speed. ``Policy.n_actions`` and
``Policy.action_set`` say which a model uses.
"""

from dsrnet._dsrnet import (
    ACTION_NAMES,
    D_ENT,
    D_OWN,
    GLOBAL_STATE_DIM,
    MAX_ACTIONS,
    MAX_ENTITIES,
    MAX_UAVS,
    N_ACTIONS,
    Policy,
    __version__,
    export_onnx,
    featurize,
)
from dsrnet.env import PathwayEnv
from dsrnet.evaluation import Metrics, Proportion, evaluate, format_table
from dsrnet.obs import stack

__all__ = [
    "ACTION_NAMES",
    "D_ENT",
    "D_OWN",
    "GLOBAL_STATE_DIM",
    "MAX_ACTIONS",
    "MAX_ENTITIES",
    "MAX_UAVS",
    "N_ACTIONS",
    "Metrics",
    "PathwayEnv",
    "Policy",
    "Proportion",
    "__version__",
    "evaluate",
    "export_onnx",
    "featurize",
    "format_table",
    "stack",
]
