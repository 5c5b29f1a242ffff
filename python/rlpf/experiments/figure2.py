"""Figure 2: RLPF against global random sampling (GRS) on the 1-D function, 50 runs × 100 trials.

The paper: "RLPF easily outperforms GRS both in terms of achieved reward
and low level of variance." :func:`run` returns the reward of every trial
of every run for both methods, the best reward so far, and the summary the
report uses:

- *late-trial reward*: the mean reward of a run's last ``late`` (25)
  trials; its mean across runs measures the achieved reward and its
  standard deviation across runs the spread;
- *per-trial spread*: the standard deviation across runs of the reward at
  each trial (the band of the figure), averaged over the late trials.

RLPF runs with the library's defaults and only ``n_explore`` (20) set. Run
``i`` of either method uses seed ``seed0 + i``.

>>> from rlpf.experiments import figure2
>>> result = figure2.run(runs=5)
>>> result.rewards["rlpf"].shape
(5, 100)
>>> s = result.summary()
>>> sorted(s["late_reward"])
['grs', 'rlpf']
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .plotting import band, pyplot
from .stats import Stat, stat
from .trials import N_EXPLORE_1D, Progress, make_method, run_trials

__all__ = ["LATE", "METHODS", "N_RUNS", "N_TRIALS", "Figure2Result", "plot", "run"]

#: Runs of each method and trials of each run (Figure 2's caption).
N_RUNS = 50
N_TRIALS = 100
#: The last LATE trials of a run make its late-trial reward.
LATE = 25
METHODS = ("rlpf", "grs")

Array = NDArray[np.float64]


@dataclass
class Figure2Result:
    """Per-trial rewards ``rewards[method]`` of shape ``(runs, n_trials)`` on one domain."""

    bounds: Array
    seeds: tuple[int, ...]
    n_trials: int
    n_explore: int
    late: int
    rewards: dict[str, Array]

    def best_so_far(self, method: str) -> Array:
        """The best reward up to each trial, shape ``(runs, n_trials)``."""
        return np.maximum.accumulate(self.rewards[method], axis=1)

    def late_reward(self, method: str) -> Stat:
        """Mean reward of each run's last ``late`` trials, as mean ± std across runs."""
        return stat(self.rewards[method][:, -self.late :].mean(axis=1))

    def late_spread(self, method: str) -> float:
        """Std across runs of the reward at each trial, averaged over the last ``late`` trials."""
        r = self.rewards[method][:, -self.late :]
        return float(r.std(axis=0, ddof=1).mean()) if r.shape[0] > 1 else 0.0

    def final_best(self, method: str) -> Stat:
        """The best reward of each run, as mean ± std across runs."""
        return stat(self.rewards[method].max(axis=1))

    def summary(self) -> dict[str, Any]:
        """Everything the report states about this domain (and the per-trial curves)."""
        return {
            "bounds": self.bounds.tolist(),
            "runs": len(self.seeds),
            "seeds": list(self.seeds),
            "n_trials": self.n_trials,
            "n_explore": self.n_explore,
            "late": self.late,
            "late_reward": {m: self.late_reward(m).to_dict() for m in self.rewards},
            "late_spread": {m: self.late_spread(m) for m in self.rewards},
            "final_best": {m: self.final_best(m).to_dict() for m in self.rewards},
            "curves": {
                m: {
                    "reward_mean": r.mean(axis=0).tolist(),
                    "reward_std": r.std(axis=0, ddof=1).tolist() if r.shape[0] > 1 else [],
                    "best_mean": self.best_so_far(m).mean(axis=0).tolist(),
                }
                for m, r in self.rewards.items()
            },
        }


def run(
    *,
    runs: int = N_RUNS,
    bounds: ArrayLike | None = None,
    seed0: int = 0,
    n_trials: int = N_TRIALS,
    n_explore: int = N_EXPLORE_1D,
    late: int = LATE,
    methods: tuple[str, ...] = METHODS,
    progress: Progress | None = None,
    **rlpf_options: Any,
) -> Figure2Result:
    """RLPF and GRS on :func:`rlpf.problems.paper_1d`, ``runs`` runs × ``n_trials`` trials each.

    ``bounds`` defaults to ``PAPER_1D_BOUNDS`` (``[0, 5]``); pass
    ``PAPER_1D_WIDE_BOUNDS`` (``[0, 10]``) for the wider domain.
    ``methods`` picks ``"rlpf"``, ``"grs"`` or both. ``rlpf_options`` go to
    :class:`rlpf.RLPF` besides ``n_explore`` (the sensitivity sweep uses
    them; the paper experiment passes none).
    """
    from rlpf.problems import PAPER_1D_BOUNDS, paper_1d

    if runs < 1 or not 1 <= late <= n_trials:
        raise ValueError(
            f"runs must be >= 1 and late in [1, n_trials]; got runs={runs!r}, late={late!r}"
        )
    box = np.asarray(PAPER_1D_BOUNDS if bounds is None else bounds, dtype=np.float64)
    rewards = {m: np.empty((runs, n_trials)) for m in methods}
    for i in range(runs):
        for method in methods:
            options = {"n_explore": n_explore, **rlpf_options} if method == "rlpf" else {}
            opt = make_method(method, box, seed0 + i, **options)
            run_trials(opt, paper_1d, n_trials)
            rewards[method][i] = opt.rewards
            if progress is not None:
                progress(n_trials)
    return Figure2Result(
        bounds=box,
        seeds=tuple(range(seed0, seed0 + runs)),
        n_trials=n_trials,
        n_explore=n_explore,
        late=late,
        rewards=rewards,
    )


_COLORS = {"rlpf": "tab:blue", "grs": "tab:red"}
_LABELS = {"rlpf": "RLPF", "grs": "GRS"}


def plot(results: list[Figure2Result], path: Any = None) -> Any:
    """Draw Figure 2, one column per domain (returns the Figure; saves it to ``path``)."""
    plt = pyplot()
    fig, axes = plt.subplots(2, len(results), figsize=(6 * len(results), 8), squeeze=False)
    for col, result in enumerate(results):
        x = np.arange(1, result.n_trials + 1)
        low, high = result.bounds[0]
        runs = len(result.seeds)
        top, bottom = axes[0, col], axes[1, col]
        for method, r in result.rewards.items():
            band(top, x, r, _LABELS[method], _COLORS[method])
            band(bottom, x, result.best_so_far(method), _LABELS[method], _COLORS[method])
        top.axvspan(
            result.n_trials - result.late + 0.5, result.n_trials + 0.5, color="0.9", zorder=0
        )
        top.set_title(f"θ in [{low:g}, {high:g}]: reward per trial, mean ± std over {runs} runs")
        bottom.set_title(f"θ in [{low:g}, {high:g}]: best reward so far")
        for ax in (top, bottom):
            ax.set_xlabel("trial")
            ax.set_ylabel("reward")
            ax.grid(alpha=0.3)
            ax.legend(loc="lower right", fontsize=8)
    fig.suptitle(
        "Figure 2: RLPF vs global random sampling on the 1-D function "
        f"(first {results[0].n_explore} RLPF trials exploratory; late trials shaded)"
    )
    fig.tight_layout()
    if path is not None:
        fig.savefig(path, dpi=110)
    return fig
