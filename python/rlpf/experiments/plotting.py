"""Plotting helpers of the experiments' figures (matplotlib, Agg backend)."""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from .alternatives import GRID, AlternativesResult, tile_counts
from .trials import Array

if TYPE_CHECKING:
    from matplotlib.axes import Axes

__all__ = ["band", "plot_alternatives", "pyplot"]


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
