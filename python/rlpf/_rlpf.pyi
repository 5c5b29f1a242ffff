"""Type stubs of the compiled core (see ``rlpf`` for the option docs)."""

from collections.abc import Callable
from os import PathLike
from typing import Any, Literal, final, overload

import numpy as np
import numpy.typing as npt

__all__ = ["RLPF", "Mode", "CheckpointError", "DEFAULTS", "__version__", "FORMAT_VERSION"]

__version__: str
FORMAT_VERSION: int
DEFAULTS: dict[str, object]

class CheckpointError(ValueError): ...

_Schedule = (
    float
    | Callable[[int], float]
    | tuple[Literal["constant"], float]
    | tuple[Literal["initial"], float]
    | tuple[Literal["linear"], float, int]
    | tuple[Literal["exponential"], float, float]
)
# Strings are validated at run time: "identity", "shift", "power", "exp".
_Transform = str | Callable[[float], float]
_Path = str | PathLike[str]
# typeshed's "Any trick": the value may also be None (here: before the first tell),
# but a caller who knows it is not need not prove it to the type checker.
_MaybeNone = Any

@final
class Mode:
    @property
    def theta(self) -> npt.NDArray[np.float64]: ...
    @property
    def reward(self) -> float: ...
    @property
    def count(self) -> int: ...
    @property
    def spread(self) -> float: ...
    @property
    def index(self) -> int: ...

@final
class RLPF:
    # The compiled class is built by __new__ (it has no __init__ of its own).
    def __new__(
        cls,
        bounds: npt.ArrayLike,
        *,
        seed: int | None = None,
        n_explore: int | None = None,
        x0: npt.ArrayLike | None = None,
        p_explore: _Schedule = 0.02,
        eps0: npt.ArrayLike | None = None,
        decay: float | None = None,
        transform: _Transform = "exp",
        beta: float = 20.0,
        relative_beta: bool = True,
        power: float = 2.0,
        variant: str = "sis",
        resampling: str = "systematic",
        capacity: int | None = None,
        ess_threshold: float = 0.5,
        boundary: str = "reflect",
        noise: str = "gaussian",
        noise_scale: str = "local",
        search: str = "lineages",
        covariance: str = "full",
        sigma0: float = 0.2,
        sharing: bool = True,
        maximize: bool = True,
    ) -> RLPF: ...
    @classmethod
    def paper(
        cls,
        bounds: npt.ArrayLike,
        *,
        seed: int | None = None,
        n_explore: int | None = None,
        maximize: bool | None = None,
    ) -> RLPF: ...
    @property
    def lineages(self) -> dict[str, Any] | None: ...
    @property
    def history(self) -> dict[str, Any]: ...
    @overload
    def ask(self, n: None = None) -> npt.NDArray[np.float64]: ...
    @overload
    def ask(self, n: int) -> npt.NDArray[np.float64]: ...
    def tell(self, theta: npt.ArrayLike, reward: npt.ArrayLike) -> None: ...
    def __len__(self) -> int: ...
    @property
    def dim(self) -> int: ...
    @property
    def trials(self) -> int: ...
    @property
    def told(self) -> int: ...
    @property
    def maximize(self) -> bool: ...
    @property
    def seed(self) -> int: ...
    @property
    def bounds(self) -> npt.NDArray[np.float64]: ...
    @property
    def thetas(self) -> npt.NDArray[np.float64]: ...
    @property
    def rewards(self) -> npt.NDArray[np.float64]: ...
    @property
    def weights(self) -> npt.NDArray[np.float64]: ...
    @property
    def best(self) -> tuple[npt.NDArray[np.float64], float] | _MaybeNone: ...
    @property
    def resamplings(self) -> int: ...
    @property
    def p_explore(self) -> _Schedule: ...
    @property
    def transform(self) -> _Transform: ...
    @property
    def scales(self) -> npt.NDArray[np.float64]: ...
    def modes(
        self, *, min_reward: float | str | None = None, radius: float | None = None
    ) -> list[Mode]: ...
    def copy(self) -> RLPF: ...
    def __copy__(self) -> RLPF: ...
    def __deepcopy__(self, memo: object) -> RLPF: ...
    def to_bytes(self) -> bytes: ...
    @classmethod
    def from_bytes(
        cls,
        data: bytes,
        p_explore: Callable[[int], float] | None = None,
        transform: Callable[[float], float] | None = None,
    ) -> RLPF: ...
    def save(self, path: _Path) -> None: ...
    @classmethod
    def load(
        cls,
        path: _Path,
        p_explore: Callable[[int], float] | None = None,
        transform: Callable[[float], float] | None = None,
    ) -> RLPF: ...
