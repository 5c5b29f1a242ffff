"""Figure 4: PoWER on the 2-D problem of eq. (2), 25 restarts × 80 trials = 2000 trials.

"PoWER is run in batch mode 25 times, each time for 80 trials, adding up to
a total of 2000 trials (same as RLPF). Each run is started from a random
initial policy", marked with green circles in panel (a). The paper:
"PoWER manages to find only less than 1000 alternatives in total, with
around 700 of them above the threshold."

The panels are those of Figure 3, with (b) showing PoWER's exploration
standard deviation per trial in place of P_explore (PoWER has none). PoWER
is :class:`rlpf.baselines.PoWER` with its documented defaults.

>>> from rlpf.experiments import figure4
>>> result = figure4.run(seeds=2)
>>> result.extra["initial_policies"].shape
(25, 2)
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from rlpf.baselines import PoWER

from .alternatives import AlternativesResult, run_alternatives
from .figure3 import N_SEEDS, seed_list
from .plotting import plot_alternatives
from .trials import TRIALS_2D, Method, Progress

__all__ = ["RESTARTS", "TRIALS_PER_RESTART", "plot", "run"]

#: Figure 4: 25 restarts of 80 trials each.
RESTARTS = 25
TRIALS_PER_RESTART = 80


def run(
    *,
    seeds: int | Sequence[int] = N_SEEDS,
    seed0: int = 0,
    bounds: ArrayLike | None = None,
    n_trials: int = TRIALS_2D,
    trials_per_restart: int = TRIALS_PER_RESTART,
    progress: Progress | None = None,
    **power_options: Any,
) -> AlternativesResult:
    """PoWER with random restarts on eq. (2) once per seed.

    ``extra["initial_policies"]`` and ``extra["sigma"]`` (the exploration
    standard deviation at each trial, shape ``(n_trials, 2)``) are the
    first seed's run. ``power_options`` go to :class:`rlpf.baselines.PoWER`
    (the sensitivity sweep varies ``sigma0``).
    """
    sigma: list[np.ndarray] = []

    def record(opt: Method) -> None:
        assert isinstance(opt, PoWER)
        sigma.append(np.sqrt(opt.variance))

    result = run_alternatives(
        "power",
        seed_list(seeds, seed0),
        bounds=bounds,
        n_trials=n_trials,
        progress=progress,
        record=record,
        trials_per_restart=trials_per_restart,
        **power_options,
    )
    result.extra["sigma"] = np.array(sigma)
    return result


def plot(result: AlternativesResult, path: Any = None) -> Any:
    """Draw Figure 4 (returns the matplotlib Figure; saves it to ``path`` if given)."""
    per_restart = int(result.options.get("trials_per_restart", TRIALS_PER_RESTART))
    initial = result.extra.get("initial_policies")

    def panel_b(ax: Any) -> None:
        sigma = result.extra.get("sigma")
        if sigma is not None and len(sigma):
            n = np.arange(1, len(sigma) + 1)
            ax.plot(n, sigma[:, 0], color="tab:blue", lw=1, label="σ of θ1")
            ax.plot(n, sigma[:, 1], color="tab:orange", lw=1, label="σ of θ2")
        for start in range(per_restart, result.n_trials, per_restart):
            ax.axvline(start + 0.5, color="0.85", lw=0.6, zorder=0)
        ax.set_xlabel("trial n")
        ax.set_ylabel("exploration std")
        ax.set_title(f"(b) PoWER's exploration (restart every {per_restart} trials)")
        ax.legend(loc="upper right", fontsize=8)
        ax.grid(alpha=0.3)

    a, b = result.final_all, result.final_above
    restarts = -(-result.n_trials // per_restart)
    title = (
        f"Figure 4: PoWER on eq. (2), {restarts} restarts × {per_restart} trials: "
        f"{a.format()} alternatives, {b.format()} above threshold ({a.n} seeds)"
    )
    return plot_alternatives(result, title, path, panel_b=panel_b, markers=initial)
