"""Shared pieces of the paper's experiments: methods, the trial loop, alternatives, statistics.

The 2-D experiments of Section 7 (Figures 3 and 4) divide Θ into a uniform
100-by-100 grid of tiles; a tile holding at least one particle is an
*alternative*, and an alternative is *above threshold* when one of its
particles reaches 95% of the maximum reward (950 for eq. (2)).

>>> import numpy as np
>>> from rlpf.experiments.common import alternatives
>>> thetas = np.array([[-25.0, 0.0], [-24.9, 0.1], [0.0, 0.0]])
>>> alternatives(thetas, np.array([1000.0, 999.99, 375.0]), ((-50, 50), (-50, 50)))
(2, 1)
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

if TYPE_CHECKING:
    from matplotlib.axes import Axes

__all__ = [
    "GRID",
    "N_EXPLORE_1D",
    "N_EXPLORE_2D",
    "THRESHOLD_FRACTION",
    "TRIALS_2D",
    "AlternativesResult",
    "Method",
    "Progress",
    "Stat",
    "alternatives",
    "alternatives_curve",
    "band",
    "expected_uniform_alternatives",
    "library_defaults",
    "make_method",
    "p_explore_floor",
    "plot_alternatives",
    "pyplot",
    "run_alternatives",
    "run_trials",
    "stat",
    "tile_counts",
    "tile_index",
]

#: Tiles per dimension of the 2-D experiments (Section 7: a uniform 100-by-100 grid).
GRID = 100
#: An alternative is above threshold when a particle reaches this share of the maximum reward.
THRESHOLD_FRACTION = 0.95
#: Trials of the 2-D experiments (Figure 3(b): 2000 in total).
TRIALS_2D = 2000
#: L of the 2-D experiment: "the first 400 trials are exploratory global random trials".
N_EXPLORE_2D = 400
#: L of the 1-D experiments (the paper gives none; a fifth of the 100 trials of Figure 2).
N_EXPLORE_1D = 20

#: Called with the number of trials just completed (drives a progress bar).
Progress = Callable[[int], object]
Reward = Callable[[NDArray[np.float64]], Any]
Array = NDArray[np.float64]


class Method(Protocol):
    """What the experiments need of an optimiser: the ask/tell protocol of :class:`rlpf.RLPF`."""

    def ask(self) -> Array: ...
    def tell(self, theta: ArrayLike, reward: ArrayLike) -> None: ...
    @property
    def thetas(self) -> Array: ...
    @property
    def rewards(self) -> Array: ...


# ------------------------------------------------------------------ statistics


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


# ------------------------------------------------------------------ methods and the trial loop


def make_method(name: str, bounds: ArrayLike, seed: int, **options: Any) -> Method:
    """An optimiser by name: ``"rlpf"`` (:class:`rlpf.RLPF`), ``"grs"`` or ``"power"``.

    ``options`` go to the constructor; the paper-task experiments pass only
    ``n_explore`` to RLPF, so they run the library's defaults.
    """
    if name == "rlpf":
        import rlpf

        return rlpf.RLPF(bounds, seed=seed, **options)
    from rlpf.baselines import GRS, PoWER

    if name == "grs":
        return GRS(bounds, seed=seed, **options)
    if name == "power":
        return PoWER(bounds, seed=seed, **options)
    raise ValueError(f"method must be 'rlpf', 'grs' or 'power', got {name!r}")


def run_trials(
    opt: Method,
    reward: Reward,
    n_trials: int,
    after_ask: Callable[[Method], object] | None = None,
) -> None:
    """``n_trials`` rounds of ask, evaluate, tell, one trial at a time as in Algorithm 1.

    Batch asks would draw several θ from the same particle set, which is not
    the paper's sequential algorithm; a single ask/tell costs about a
    microsecond, so the reward function dominates anyway.
    """
    for _ in range(n_trials):
        theta = opt.ask()
        if after_ask is not None:
            after_ask(opt)
        opt.tell(theta, float(reward(theta)))


# ------------------------------------------------------------------ tiles and alternatives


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


# ------------------------------------------------------------------ the 2-D experiments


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


# ------------------------------------------------------------------ the library's defaults


def library_defaults() -> dict[str, str]:
    """The option defaults as ``rlpf``'s docstring documents them: name -> its doc line.

    The report quotes these lines, so it states the defaults the installed
    library documents rather than a copy that could go stale.
    """
    import rlpf

    entries: dict[str, str] = {}
    doc = rlpf.__doc__ or ""
    for match in re.finditer(
        r"^- ((?:``\w+=[^`]*``(?:, )?)+): (.*?)(?=^- |^\S|\Z)", doc, re.M | re.S
    ):
        text = f"{match.group(1)}: {' '.join(match.group(2).split())}"
        for name in re.findall(r"``(\w+)=", match.group(1)):
            entries[name] = text
    return entries


def p_explore_floor() -> float | None:
    """The documented default P_explore after the initial phase, or None if it is not a number."""
    entry = library_defaults().get("p_explore", "")
    match = re.match(r"``p_explore=([0-9.eE+-]+)``", entry)
    if match is None:
        return None
    try:
        return float(match.group(1))
    except ValueError:
        return None


def _jsonable(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    if isinstance(value, tuple):
        return [_jsonable(v) for v in value]
    return value


# ------------------------------------------------------------------ plotting helpers


def pyplot() -> Any:
    """matplotlib.pyplot on the Agg backend (files only, no display needed)."""
    try:
        import matplotlib
    except ImportError as exc:  # pragma: no cover - matplotlib is in the reproduce extra
        raise ImportError("the figures need matplotlib: pip install 'rlpf[reproduce]'") from exc
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def band(ax: Axes, x: ArrayLike, values: ArrayLike, label: str, color: str) -> None:
    """Mean across runs (line) and ± one standard deviation (shaded) of ``values[run, trial]``."""
    values = np.asarray(values, dtype=np.float64)
    mean = values.mean(axis=0)
    std = values.std(axis=0, ddof=1) if values.shape[0] > 1 else np.zeros_like(mean)
    ax.plot(x, mean, color=color, label=label, lw=1.5)
    ax.fill_between(x, mean - std, mean + std, color=color, alpha=0.2, lw=0)


def plot_alternatives(
    result: AlternativesResult,
    title: str,
    path: Any = None,
    *,
    panel_b: Callable[[Axes], object],
    markers: Array | None = None,
) -> Any:
    """The four panels of Figures 3 and 4; returns the matplotlib Figure (saved to ``path``)."""
    from rlpf.problems import PAPER_2D_OPTIMAL_THETA1

    plt = pyplot()
    fig, axes = plt.subplots(2, 2, figsize=(11, 9))
    (ax_a, ax_b), (ax_c, ax_d) = axes
    box = result.bounds

    ax_a.scatter(result.thetas[:, 0], result.thetas[:, 1], s=3, color="tab:blue", label="particles")
    for c in PAPER_2D_OPTIMAL_THETA1:
        ax_a.axvline(c, color="red", lw=1.5)
    if markers is not None and len(markers):
        ax_a.scatter(
            markers[:, 0],
            markers[:, 1],
            s=60,
            facecolors="none",
            edgecolors="green",
            lw=1.5,
            label="initial policies",
        )
    ax_a.set_xlim(*box[0])
    ax_a.set_ylim(*box[1])
    ax_a.set_xlabel("θ1")
    ax_a.set_ylabel("θ2")
    ax_a.set_title(f"(a) explored policies, seed {result.seeds[0]}; optima θ1 = ±25")
    ax_a.legend(loc="upper right", fontsize=8)

    panel_b(ax_b)

    counts = tile_counts(result.thetas, box)
    shown = np.ma.masked_equal(counts.T, 0)
    image = ax_c.imshow(
        shown,
        origin="lower",
        extent=(box[0, 0], box[0, 1], box[1, 0], box[1, 1]),
        aspect="auto",
        cmap="viridis",
        interpolation="nearest",
    )
    from matplotlib.ticker import MaxNLocator

    fig.colorbar(image, ax=ax_c, label="particles per tile", ticks=MaxNLocator(integer=True))
    ax_c.set_xlabel("θ1")
    ax_c.set_ylabel("θ2")
    ax_c.set_title(f"(c) particles per tile ({GRID}×{GRID} grid)")

    x = np.arange(1, result.n_trials + 1)
    n = len(result.seeds)
    band(ax_d, x, result.curve_all.astype(float), "alternatives", "tab:blue")
    band(
        ax_d,
        x,
        result.curve_above.astype(float),
        f"above threshold ({result.threshold:g})",
        "tab:orange",
    )
    ax_d.set_xlabel("trials")
    ax_d.set_ylabel("alternatives")
    ax_d.set_title(f"(d) alternatives vs trials, mean ± std over {n} seeds")
    ax_d.legend(loc="upper left", fontsize=8)
    ax_d.grid(alpha=0.3)

    fig.suptitle(title)
    fig.tight_layout()
    if path is not None:
        fig.savefig(path, dpi=110)
    return fig
