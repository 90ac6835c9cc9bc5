"""Type stub of the Rust extension ``dsrnet._dsrnet`` (python/src/*.rs)."""

from os import PathLike
from typing import Any, Mapping, Optional, Union, final

import numpy as np
import numpy.typing as npt

__all__ = [
    "ACTION_NAMES",
    "D_ENT",
    "D_OWN",
    "Env",
    "GLOBAL_STATE_DIM",
    "MAX_ACTIONS",
    "MAX_ENTITIES",
    "MAX_UAVS",
    "N_ACTIONS",
    "Policy",
    "__version__",
    "evaluate",
    "export_onnx",
    "featurize",
]
__version__: str
N_ACTIONS: int
MAX_ACTIONS: int
MAX_ENTITIES: int
D_OWN: int
D_ENT: int
GLOBAL_STATE_DIM: int
MAX_UAVS: int
ACTION_NAMES: list[str]

_ObsBatch = Mapping[str, npt.ArrayLike]
_Path = Union[str, PathLike[str]]

@final
class Env:
    """The Rust sim's ``Env`` with arrays for every UAV at once."""

    def __new__(
        cls, n_uavs: int, scenario: str = "pathway-v1", record: bool = False, action_set: int = 1
    ) -> Env: ...
    def reset(self, seed: int) -> None: ...
    def step(self, actions: npt.ArrayLike) -> dict[str, Any]:
        """``rewards``, ``arrived``, ``uav_collision``, ``obstacle_collision`` (N,) arrays and
        ``team_reward``, ``done``, ``timed_out``."""
    def features(self) -> dict[str, npt.NDArray[np.float32]]: ...
    def raw_entities(self) -> dict[str, np.ndarray]: ...
    def own_states(self) -> dict[str, npt.NDArray[np.float32]]: ...
    def global_state(self) -> npt.NDArray[np.float32]: ...
    def alive(self) -> npt.NDArray[np.bool_]: ...
    def summary(self) -> dict[str, Any]: ...
    def render_json(self) -> str: ...
    def render_svg(self) -> str: ...
    @property
    def n_uavs(self) -> int: ...
    @property
    def step_count(self) -> int: ...
    @property
    def seed(self) -> int: ...
    @property
    def max_steps(self) -> int: ...
    @property
    def action_set(self) -> int: ...
    @property
    def n_actions(self) -> int: ...
    @property
    def done(self) -> bool: ...
    @property
    def scenario(self) -> str: ...

@final
class Policy:
    """A validated ``.dsr`` policy deciding through the Rust runtime."""

    @staticmethod
    def load(path: _Path) -> Policy: ...
    @staticmethod
    def from_bytes(data: bytes) -> Policy: ...
    def q_values(self, obs: _ObsBatch) -> npt.NDArray[np.float32]:
        """``(B, n_actions)`` Q-values of a batch (``own``, ``entities``, ``kind``, ``mask``)."""
    def decide(self, obs: _ObsBatch) -> npt.NDArray[np.int64]:
        """``(B,)`` action indices, as the runtime decides them."""
    def to_onnx(self, path: Optional[_Path] = None) -> bytes: ...
    def to_bytes(self) -> bytes: ...
    @property
    def param_count(self) -> int: ...
    @property
    def d_model(self) -> int: ...
    @property
    def n_heads(self) -> int: ...
    @property
    def mlp_hidden(self) -> list[int]: ...
    @property
    def n_actions(self) -> int: ...
    @property
    def action_set(self) -> int: ...
    @property
    def fallbacks(self) -> int: ...

def evaluate(
    controller: Any,
    n_uavs: int,
    episodes: int,
    scenario: str = "pathway-v1",
    first_seed: int = 0,
    name: Optional[str] = None,
    action_set: Optional[int] = None,
    guard: bool = False,
) -> dict[str, Any]: ...
def export_onnx(model_path: _Path, out_path: Optional[_Path] = None) -> bytes: ...
def featurize(own: _ObsBatch, entities: _ObsBatch) -> dict[str, npt.NDArray[np.float32]]:
    """Raw observations (``Env.own_states()`` / ``Env.raw_entities()`` format) to features."""
