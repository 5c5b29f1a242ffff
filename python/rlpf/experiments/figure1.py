"""Figure 1: a typical RLPF run on the paper's 1-D reward with many local optima.

The paper draws the reward curve (green), the generated policy particles as
vertical grey stripes and their rewards as black circles on the curve; "the
generated policy particles by RLPF tend to cluster around the highest
'peaks' in the reward function". To put a number on that claim, :func:`run`
also measures, over several seeds, the share of particles whose reward lies
in the top 10% of the reward range on Θ, against the share of Θ itself
(what uniform sampling would give).

RLPF runs with the library's defaults and only ``n_explore`` set (20 of the
100 trials, as in Figure 2).

>>> from rlpf.experiments import figure1
>>> result = figure1.run(runs=3)
>>> result.top_share.mean > 2 * result.uniform_share
True
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .plotting import pyplot
from .stats import Stat, stat
from .trials import N_EXPLORE_1D, Progress, make_method, run_trials

__all__ = ["N_TRIALS", "TOP_FRACTION", "Figure1Result", "plot", "run"]

#: Trials of the run (as many as each run of Figure 2; the paper does not say for Figure 1).
N_TRIALS = 100
#: "Highest peaks": rewards at or above min + TOP_FRACTION · (max − min) of R on Θ.
TOP_FRACTION = 0.9

Array = NDArray[np.float64]


@dataclass
class Figure1Result:
    """One run (``thetas``, ``rewards``) and the top-peak share over ``runs`` seeds."""

    bounds: Array
    seeds: tuple[int, ...]
    n_trials: int
    n_explore: int
    thetas: Array
    rewards: Array
    curve_theta: Array
    curve_reward: Array
    level: float
    top_share: Stat
    uniform_share: float

    def summary(self) -> dict[str, Any]:
        return {
            "bounds": self.bounds.tolist(),
            "seeds": list(self.seeds),
            "n_trials": self.n_trials,
            "n_explore": self.n_explore,
            "top_level": self.level,
            "top_share": self.top_share.to_dict(),
            "uniform_share": self.uniform_share,
            "run": {"thetas": self.thetas[:, 0].tolist(), "rewards": self.rewards.tolist()},
        }


def run(
    *,
    runs: int = 20,
    seed0: int = 0,
    bounds: ArrayLike | None = None,
    n_trials: int = N_TRIALS,
    n_explore: int = N_EXPLORE_1D,
    progress: Progress | None = None,
) -> Figure1Result:
    """RLPF on :func:`rlpf.problems.paper_1d` with seeds ``seed0 .. seed0 + runs − 1``.

    The first seed's run is the one drawn in the figure.
    """
    from rlpf.problems import PAPER_1D_BOUNDS, paper_1d

    box = np.asarray(PAPER_1D_BOUNDS if bounds is None else bounds, dtype=np.float64)
    grid = np.linspace(box[0, 0], box[0, 1], 100_001)
    values = np.asarray(paper_1d(grid[:, None]), dtype=np.float64)
    level = float(values.min() + TOP_FRACTION * (values.max() - values.min()))
    shares = []
    first = None
    for seed in range(seed0, seed0 + runs):
        opt = make_method("rlpf", box, seed, n_explore=n_explore)
        run_trials(opt, paper_1d, n_trials)
        shares.append(float(np.mean(opt.rewards >= level)))
        if first is None:
            first = opt
        if progress is not None:
            progress(n_trials)
    assert first is not None
    return Figure1Result(
        bounds=box,
        seeds=tuple(range(seed0, seed0 + runs)),
        n_trials=n_trials,
        n_explore=n_explore,
        thetas=first.thetas,
        rewards=first.rewards,
        curve_theta=grid[::20],
        curve_reward=values[::20],
        level=level,
        top_share=stat(shares),
        uniform_share=float(np.mean(values >= level)),
    )


def plot(result: Figure1Result, path: Any = None) -> Any:
    """Draw Figure 1 (returns the matplotlib Figure; saves it to ``path`` if given)."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(10, 4.5))
    for x in result.thetas[:, 0]:
        ax.axvline(x, color="0.6", lw=0.8, alpha=0.5, zorder=1)
    ax.plot(result.curve_theta, result.curve_reward, color="green", lw=1.5, zorder=2, label="R(θ)")
    ax.scatter(
        result.thetas[:, 0],
        result.rewards,
        s=22,
        facecolors="none",
        edgecolors="black",
        zorder=3,
        label="particles",
    )
    ax.axhline(result.level, color="tab:red", lw=0.8, ls="--", label="top 10% of the range")
    ax.set_xlim(*result.bounds[0])
    ax.set_xlabel("θ")
    ax.set_ylabel("reward")
    share = result.top_share
    ax.set_title(
        f"Figure 1: RLPF, {result.n_trials} trials (first {result.n_explore} exploratory), "
        f"seed {result.seeds[0]}; particles in the top 10%: {100 * share.mean:.0f}% ± "
        f"{100 * share.std:.0f}% over {share.n} seeds (uniform: {100 * result.uniform_share:.1f}%)",
        fontsize=9,
    )
    ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    if path is not None:
        fig.savefig(path, dpi=110)
    return fig
