"""Per-run statistics of the experiments: mean and sample standard deviation."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

__all__ = ["Stat", "stat"]


@dataclass(frozen=True)
class Stat:
    """Mean and sample standard deviation (ddof = 1) of per-run values."""

    mean: float
    std: float
    values: tuple[float, ...]

    @property
    def n(self) -> int:
        return len(self.values)

    def format(self, digits: int = 0) -> str:
        return f"{self.mean:.{digits}f} ± {self.std:.{digits}f}"

    def to_dict(self) -> dict[str, Any]:
        return {"mean": self.mean, "std": self.std, "n": self.n, "values": list(self.values)}


def stat(values: ArrayLike) -> Stat:
    """The :class:`Stat` of ``values`` (std 0 for a single value)."""
    arr = np.asarray(values, dtype=np.float64).ravel()
    std = float(arr.std(ddof=1)) if arr.size > 1 else 0.0
    return Stat(float(arr.mean()), std, tuple(float(x) for x in arr))
