"""Tiles and alternatives of the 2-D experiments (Section 7, Figures 3 and 4).

Θ is divided into a uniform 100-by-100 grid of tiles; a tile holding at
least one particle is an *alternative*, and an alternative is *above
threshold* when one of its particles reaches 95% of the maximum reward (950
for eq. (2)).

>>> import numpy as np
>>> from rlpf.experiments.alternatives import alternatives
>>> thetas = np.array([[-25.0, 0.0], [-24.9, 0.1], [0.0, 0.0]])
>>> alternatives(thetas, np.array([1000.0, 999.99, 375.0]), ((-50, 50), (-50, 50)))
(2, 1)
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .stats import Stat, stat
from .trials import TRIALS_2D, Array, Method, Progress, make_method, run_trials

__all__ = [
    "GRID",
    "THRESHOLD_FRACTION",
    "AlternativesResult",
    "alternatives",
    "alternatives_curve",
    "expected_uniform_alternatives",
    "run_alternatives",
    "tile_counts",
    "tile_index",
]

#: Tiles per dimension of the 2-D experiments (Section 7: a uniform 100-by-100 grid).
GRID = 100
#: An alternative is above threshold when a particle reaches this share of the maximum reward.
THRESHOLD_FRACTION = 0.95


def tile_index(thetas: ArrayLike, bounds: ArrayLike, grid: int = GRID) -> NDArray[np.int64]:
    """Flat index of each θ's tile on a uniform ``grid``-per-dimension tiling of Θ.

    θ on a tile's lower edge belongs to that tile; θ on Θ's upper bound to the last tile.
    """
    b = np.asarray(bounds, dtype=np.float64)
    t = np.atleast_2d(np.asarray(thetas, dtype=np.float64))
    cell = np.floor((t - b[:, 0]) / (b[:, 1] - b[:, 0]) * grid).astype(np.int64)
    cell = np.clip(cell, 0, grid - 1)
    flat = np.zeros(cell.shape[0], dtype=np.int64)
    for k in range(cell.shape[1]):
        flat = flat * grid + cell[:, k]
    return flat


def alternatives(
    thetas: ArrayLike,
    rewards: ArrayLike,
    bounds: ArrayLike,
    threshold: float = THRESHOLD_FRACTION * 1000.0,
    grid: int = GRID,
) -> tuple[int, int]:
    """``(alternatives, above threshold)``: tiles with a particle, and with one >= threshold."""
    tiles = tile_index(thetas, bounds, grid)
    above = tiles[np.asarray(rewards, dtype=np.float64) >= threshold]
    return int(np.unique(tiles).size), int(np.unique(above).size)


def alternatives_curve(
    thetas: ArrayLike,
    rewards: ArrayLike,
    bounds: ArrayLike,
    threshold: float = THRESHOLD_FRACTION * 1000.0,
    grid: int = GRID,
) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """Alternatives and those above threshold after each trial (Figure 3(d)), shape ``(n,)``."""
    tiles = tile_index(thetas, bounds, grid)
    n = tiles.size
    r = np.asarray(rewards, dtype=np.float64)

    def discoveries(mask: NDArray[np.bool_]) -> NDArray[np.int64]:
        # A tile is discovered at the first trial that puts a (qualifying) particle in it.
        trials = np.flatnonzero(mask)
        _, first = np.unique(tiles[trials], return_index=True)
        new = np.zeros(n, dtype=np.int64)
        new[trials[first]] = 1
        return np.cumsum(new)

    return discoveries(np.ones(n, dtype=bool)), discoveries(r >= threshold)


def tile_counts(thetas: ArrayLike, bounds: ArrayLike, grid: int = GRID) -> NDArray[np.int64]:
    """Particles per tile as a ``(grid, grid)`` array indexed ``[i1, i2]`` (Figure 3(c))."""
    tiles = tile_index(thetas, bounds, grid)
    return np.bincount(tiles, minlength=grid * grid).reshape(grid, grid)


@dataclass
class AlternativesResult:
    """Alternatives found on eq. (2) by one method over several seeds (Figures 3 and 4).

    ``curve_all`` and ``curve_above`` have shape ``(seeds, n_trials)``;
    ``thetas``/``rewards`` are the first seed's run, drawn in the panels;
    ``extra`` holds method-specific data of that run (e.g. PoWER's initial policies).
    """

    method: str
    seeds: tuple[int, ...]
    bounds: Array
    threshold: float
    n_trials: int
    final_all: Stat
    final_above: Stat
    curve_all: NDArray[np.int64]
    curve_above: NDArray[np.int64]
    thetas: Array
    rewards: Array
    options: dict[str, Any]
    extra: dict[str, Any]

    def summary(self) -> dict[str, Any]:
        """The numbers of the report: counts per seed and their mean ± std."""
        return {
            "method": self.method,
            "options": {k: _jsonable(v) for k, v in self.options.items()},
            "seeds": list(self.seeds),
            "n_trials": self.n_trials,
            "threshold": self.threshold,
            "alternatives": self.final_all.to_dict(),
            "above_threshold": self.final_above.to_dict(),
        }


def run_alternatives(
    method: str,
    seeds: Sequence[int],
    *,
    bounds: ArrayLike | None = None,
    n_trials: int = TRIALS_2D,
    progress: Progress | None = None,
    record: Callable[[Method], object] | None = None,
    **options: Any,
) -> AlternativesResult:
    """Run ``method`` on eq. (2) once per seed and count the alternatives it discovers.

    ``record``, if given, is called after every ask of the first seed's run
    (Figure 4(b) records PoWER's exploration this way).
    """
    from rlpf.problems import PAPER_2D_BOUNDS, PAPER_2D_MAX_VALUE, paper_2d

    box = np.asarray(PAPER_2D_BOUNDS if bounds is None else bounds, dtype=np.float64)
    threshold = THRESHOLD_FRACTION * PAPER_2D_MAX_VALUE
    if len(seeds) == 0:
        raise ValueError(f"seeds must hold at least one seed, got {list(seeds)!r}")
    curves_all, curves_above = [], []
    first: Method | None = None
    for i, seed in enumerate(seeds):
        opt = make_method(method, box, int(seed), **options)
        run_trials(opt, paper_2d, n_trials, after_ask=record if i == 0 else None)
        c_all, c_above = alternatives_curve(opt.thetas, opt.rewards, box, threshold)
        curves_all.append(c_all)
        curves_above.append(c_above)
        if first is None:
            first = opt
        if progress is not None:
            progress(n_trials)
    assert first is not None
    all_ = np.array(curves_all)
    above = np.array(curves_above)
    extra: dict[str, Any] = {}
    initial = getattr(first, "initial_policies", None)
    if initial is not None:
        extra["initial_policies"] = np.asarray(initial)
    return AlternativesResult(
        method=method,
        seeds=tuple(int(s) for s in seeds),
        bounds=box,
        threshold=threshold,
        n_trials=n_trials,
        final_all=stat(all_[:, -1]),
        final_above=stat(above[:, -1]),
        curve_all=all_,
        curve_above=above,
        thetas=first.thetas,
        rewards=first.rewards,
        options=dict(options),
        extra=extra,
    )


def expected_uniform_alternatives(
    n_trials: int = TRIALS_2D, bounds: ArrayLike | None = None, grid: int = GRID
) -> tuple[float, float]:
    """Expected ``(alternatives, above threshold)`` of ``n_trials`` uniform draws on eq. (2).

    A tile whose share of Θ is p (and whose share above the threshold is
    p_a) holds a particle with probability 1 − (1 − p)^N (and one above the
    threshold with 1 − (1 − p_a)^N); the sums over the tiles are the GRS
    reference row. θ2 does not matter, so p_a is the tile's θ2 share times
    the length of its θ1 interval where |θ1 ∓ 25| <= √(1000 − threshold).
    """
    from rlpf.problems import PAPER_2D_BOUNDS, PAPER_2D_MAX_VALUE, PAPER_2D_OPTIMAL_THETA1

    box = np.asarray(PAPER_2D_BOUNDS if bounds is None else bounds, dtype=np.float64)
    n = n_trials
    p_tile = 1.0 / grid**2
    expected_all = grid**2 * (1.0 - (1.0 - p_tile) ** n)
    reach = math.sqrt(PAPER_2D_MAX_VALUE * (1.0 - THRESHOLD_FRACTION))
    low, high = box[0]
    width = (high - low) / grid
    expected_above = 0.0
    for i in range(grid):
        a, b = low + i * width, low + (i + 1) * width
        covered = sum(
            max(0.0, min(b, c + reach) - max(a, c - reach)) for c in PAPER_2D_OPTIMAL_THETA1
        )
        p_above = covered / (high - low) / grid  # θ1 share of the tile's column, θ2 share 1/grid
        expected_above += grid * (1.0 - (1.0 - p_above) ** n)
    return float(expected_all), float(expected_above)


def _jsonable(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    if isinstance(value, tuple):
        return [_jsonable(v) for v in value]
    return value
