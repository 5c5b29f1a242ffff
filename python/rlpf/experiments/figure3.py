"""Figure 3: RLPF on the 2-D problem of eq. (2), 2000 trials with the first 400 exploratory.

The paper tiles Θ on a uniform 100-by-100 grid and counts *alternatives*
(tiles holding at least one particle) and those above the threshold of 95%
of the maximum reward (950): "Out of 2000 total trials, RLPF manages to
find almost 1500 alternatives, with around 900 of them above the
threshold". The four panels: (a) the particles and the optimal lines
θ1 = ±25, (b) P_explore(n), (c) the particles per tile, (d) alternatives
against trials.

RLPF runs with the library's defaults and only ``n_explore = 400`` set.
:func:`run_grs` gives the global-random-sampling reference row on the same
problem (expected about 1813 alternatives and 513 above threshold, see
:func:`rlpf.experiments.alternatives.expected_uniform_alternatives`).

>>> from rlpf.experiments import figure3
>>> result = figure3.run(seeds=2)
>>> result.final_above.n, result.curve_all.shape
(2, (2, 2000))
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .alternatives import AlternativesResult, run_alternatives
from .plotting import plot_alternatives
from .trials import N_EXPLORE_2D, TRIALS_2D, Progress, p_explore_floor

__all__ = ["N_SEEDS", "plot", "run", "run_grs", "seed_list"]

#: Seeds behind each count's mean ± std.
N_SEEDS = 20


def seed_list(seeds: int | Sequence[int], seed0: int = 0) -> list[int]:
    """``seeds`` as a list: a count n means ``seed0 .. seed0 + n − 1``."""
    if isinstance(seeds, int):
        return list(range(seed0, seed0 + seeds))
    return [int(s) for s in seeds]


def run(
    *,
    seeds: int | Sequence[int] = N_SEEDS,
    seed0: int = 0,
    bounds: ArrayLike | None = None,
    n_trials: int = TRIALS_2D,
    n_explore: int = N_EXPLORE_2D,
    progress: Progress | None = None,
    **rlpf_options: Any,
) -> AlternativesResult:
    """RLPF on eq. (2) once per seed; alternatives per seed in ``final_all``/``final_above``.

    ``rlpf_options`` go to :class:`rlpf.RLPF` besides ``n_explore`` (the
    sensitivity sweep uses them; the paper experiment passes none).
    """
    return run_alternatives(
        "rlpf",
        seed_list(seeds, seed0),
        bounds=bounds,
        n_trials=n_trials,
        progress=progress,
        n_explore=n_explore,
        **rlpf_options,
    )


def run_grs(
    *,
    seeds: int | Sequence[int] = N_SEEDS,
    seed0: int = 0,
    bounds: ArrayLike | None = None,
    n_trials: int = TRIALS_2D,
    progress: Progress | None = None,
) -> AlternativesResult:
    """Global random sampling on eq. (2): the reference row of the 2-D experiments."""
    return run_alternatives(
        "grs", seed_list(seeds, seed0), bounds=bounds, n_trials=n_trials, progress=progress
    )


def plot(result: AlternativesResult, path: Any = None) -> Any:
    """Draw Figure 3 (returns the matplotlib Figure; saves it to ``path`` if given)."""
    n_explore = int(result.options.get("n_explore", N_EXPLORE_2D))
    floor = p_explore_floor()

    def panel_b(ax: Any) -> None:
        n = np.arange(1, result.n_trials + 1)
        p = np.where(n <= n_explore, 1.0, floor)
        label = f"1 for n <= L = {n_explore}, then {floor:g} (library default)"
        ax.plot(n, p, color="tab:blue", lw=1.5, label=label)
        ax.set_ylim(-0.05, 1.05)
        ax.set_xlabel("trial n")
        ax.set_ylabel("P_explore(n)")
        ax.set_title("(b) probability of exploration")
        ax.legend(loc="upper right", fontsize=8)
        ax.grid(alpha=0.3)

    a, b = result.final_all, result.final_above
    title = (
        f"Figure 3: RLPF on eq. (2), {result.n_trials} trials, first {n_explore} exploratory: "
        f"{a.format()} alternatives, {b.format()} above threshold ({a.n} seeds)"
    )
    return plot_alternatives(result, title, path, panel_b=panel_b)
