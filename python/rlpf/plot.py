"""Plots of a run of your own (matplotlib): ``pip install 'rlpf[plot]'``.

Each function draws one figure from an :class:`rlpf.RLPF` (live, or loaded
from a checkpoint) into ``ax`` (default: a new figure) and returns the
axes::

    import rlpf, rlpf.plot
    opt = rlpf.RLPF.load("run.rlpf")
    rlpf.plot.rewards(opt).figure.savefig("rewards.png")
    rlpf.plot.save_all(opt, "plots")  # rewards, particles, scales, explorations .png

or from a shell: ``rlpf plot run.rlpf --out plots``.

- :func:`rewards`: the reward of every particle in tell order, with the
  best so far;
- :func:`particles`: the particles over two dimensions, coloured by
  reward, with the modes of :meth:`rlpf.RLPF.modes` marked;
- :func:`scales`: the step sizes over the trials: with ``search="lineages"``
  the σ of the lineage drawn from (``history["sigma"]``); with
  ``search="particles"`` each particle's local noise scale (relative to ε_n,
  which is ε0 with the default λ = 1) in tell order, with a running median;
- :func:`explorations`: the share of the asks that explored, over the trials
  (``history``).

They read only what the optimiser exposes: ``thetas``, ``rewards``,
``scales``, ``history``, ``lineages``, ``modes()``, ``bounds``,
``maximize``. Under SIR the particle set is what resampling kept, so "tell
order" is the order of the kept particles; ``history`` covers every ask,
in at most 64 bins.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from . import _checks

_checks.require("matplotlib", "rlpf.plot", "plot")

from matplotlib.figure import Figure  # noqa: E402

if TYPE_CHECKING:
    from matplotlib.axes import Axes

    from ._rlpf import RLPF

__all__ = ["explorations", "particles", "rewards", "save_all", "scales"]

_SIZE = (6.4, 4.8)


def _axes(ax: Axes | None) -> Axes:
    if ax is not None:
        return ax
    fig = Figure(figsize=_SIZE, layout="constrained")
    return fig.add_subplot()


def _word(opt: RLPF) -> str:
    return "reward" if opt.maximize else "cost"


def rewards(opt: RLPF, ax: Axes | None = None) -> Axes:
    """Reward (cost with ``maximize=False``) of every particle, and the best so far."""
    ax = _axes(ax)
    values = np.asarray(opt.rewards)
    trials = np.arange(1, len(values) + 1)
    word = _word(opt)
    ax.scatter(trials, values, s=6, alpha=0.35, color="tab:blue", label=f"{word} of each trial")
    if len(values):
        best = np.maximum.accumulate(values) if opt.maximize else np.minimum.accumulate(values)
        ax.plot(trials, best, color="tab:red", lw=2, label="best so far")
        ax.set_title(f"{len(values)} particles, best {word} {best[-1]:.6g}")
        # a few bad explorations would flatten the rest: show the best 95% and count the others
        if len(values) >= 20:
            edge = np.percentile(values, 5 if opt.maximize else 95)
            top = best[-1]
            pad = 0.05 * abs(top - edge) or 1.0
            hidden = int(
                np.sum(values < edge - pad) if opt.maximize else np.sum(values > edge + pad)
            )
            if hidden:
                if opt.maximize:
                    ax.set_ylim(edge - pad, top + pad)
                else:
                    ax.set_ylim(top - pad, edge + pad)
                ax.text(
                    0.01,
                    0.01 if opt.maximize else 0.99,
                    f"{hidden} trials off the scale ({'below' if opt.maximize else 'above'})",
                    transform=ax.transAxes,
                    va="bottom" if opt.maximize else "top",
                    fontsize="small",
                    color="0.3",
                )
    ax.set_xlabel("particle (tell order)")
    ax.set_ylabel(word)
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right" if opt.maximize else "upper right")
    return ax


def particles(
    opt: RLPF,
    dims: Sequence[int] = (0, 1),
    ax: Axes | None = None,
    *,
    names: Sequence[str] | None = None,
    modes: int = 8,
    min_reward: float | str | None = None,
) -> Axes:
    """The particles over two dimensions, coloured by reward, the best modes marked.

    ``dims`` picks the two coordinates (a 1-D problem is drawn against the
    reward); ``names`` labels every dimension; the best ``modes`` modes of
    :meth:`rlpf.RLPF.modes` (given ``min_reward``) are marked and ranked
    (0: none).
    """
    ax = _axes(ax)
    d = opt.dim
    picked = [int(i) for i in dims]
    if d > 1 and (len(picked) != 2 or len(set(picked)) != 2 or not all(0 <= i < d for i in picked)):
        raise ValueError(f"dims must be two different dimensions in 0..{d - 1}, got {dims!r}")
    labels = list(names) if names is not None else [f"θ[{i}]" for i in range(d)]
    if len(labels) != d:
        raise ValueError(f"names must name all {d} dimensions, got {names!r}")
    thetas = np.asarray(opt.thetas)
    values = np.asarray(opt.rewards)
    bounds = np.asarray(opt.bounds)
    word = _word(opt)
    # the best particles on top, where they are seen
    order = np.argsort(values if opt.maximize else -values)
    if d == 1:
        i = 0
        xs, ys = thetas[order, 0], values[order]
        ax.set_ylabel(word)
    else:
        i, j = picked
        xs, ys = thetas[order, i], thetas[order, j]
        ax.set_ylabel(labels[j])
        ax.set_ylim(bounds[j])
    ax.set_xlim(bounds[i])
    ax.set_xlabel(labels[i])
    cmap = "viridis" if opt.maximize else "viridis_r"
    # the colours span the best 95% of the particles; the worst share the end colour
    lo, hi = (
        (np.percentile(values, [5, 100]) if opt.maximize else np.percentile(values, [0, 95]))
        if len(values)
        else (0.0, 1.0)
    )
    points = ax.scatter(xs, ys, c=values[order], s=8, cmap=cmap, alpha=0.8, vmin=lo, vmax=hi)
    ax.figure.colorbar(points, ax=ax, label=word, extend="min" if opt.maximize else "max")
    if modes > 0 and len(values):
        found = opt.modes(min_reward=min_reward)
        shown = found[: int(modes)]
        if shown:
            mx = [m.theta[i] for m in shown]
            my = [m.reward for m in shown] if d == 1 else [m.theta[picked[1]] for m in shown]
            label = f"modes(): best {len(shown)} of {len(found)}"
            if len(shown) == len(found):
                label = f"modes() ({len(found)})"
            ax.scatter(
                mx,
                my,
                marker="X",
                s=120,
                color="tab:red",
                edgecolor="white",
                linewidth=1.0,
                label=label,
                zorder=3,
            )
            for rank, (x, y) in enumerate(zip(mx, my), start=1):
                ax.annotate(
                    str(rank),
                    (x, y),
                    xytext=(6, 6),
                    textcoords="offset points",
                    fontsize="small",
                    fontweight="bold",
                    color="tab:red",
                )
            ax.legend(loc="upper right", framealpha=0.85)
    ax.set_title(f"{len(values)} particles")
    return ax


def _bins(history: dict[str, Any]) -> tuple[np.ndarray, np.ndarray]:
    """The first and last trial of each bin of ``history``."""
    asked = np.asarray(history["asked"])
    last = np.cumsum(asked)
    return last - asked + 1, last


def scales(opt: RLPF, ax: Axes | None = None, *, window: int = 50) -> Axes:
    """The step sizes over the trials, log axis: the lineages' σ (``search="lineages"``),
    or each particle's local noise scale relative to ε_n in tell order."""
    ax = _axes(ax)
    if opt.lineages is not None:
        history = opt.history
        sigma = np.asarray(history["sigma"])
        _, last = _bins(history)
        drawn = sigma > 0
        ax.set_xlabel("trial")
        ax.set_ylabel("σ (fraction of the box's width)")
        if not drawn.any():
            ax.text(
                0.5,
                0.5,
                "no draw from a lineage yet",
                ha="center",
                va="center",
                transform=ax.transAxes,
            )
            return ax
        ax.plot(last[drawn], sigma[drawn], marker=".", color="tab:green")
        ax.set_xlabel(f"trial (σ at the end of each bin of {history['width']} trials)")
        ax.set_yscale("log")
        ax.grid(alpha=0.3)
        lineages = opt.lineages
        ax.set_title(
            f"step sizes: {lineages['founded']} lineages (CMA-ES) founded, "
            f"{lineages['retired']} retired"
        )
        return ax
    values = np.asarray(opt.scales)
    ax.set_xlabel("particle (tell order)")
    ax.set_ylabel("local noise scale (× ε_n)")
    if len(values) == 0:
        ax.text(
            0.5,
            0.5,
            'noise_scale="global": no per-particle scale\n(the noise is ε0·λ^(n−L−1) for all)',
            ha="center",
            va="center",
            transform=ax.transAxes,
        )
        return ax
    trials = np.arange(1, len(values) + 1)
    ax.scatter(trials, values, s=6, alpha=0.35, color="tab:green", label="scale of each particle")
    k = max(1, min(int(window), len(values)))
    if len(values) >= k:
        median = np.array(
            [np.median(values[max(0, n - k + 1) : n + 1]) for n in range(len(values))]
        )
        ax.plot(trials, median, color="black", lw=1.5, label=f"running median ({k})")
    ax.set_yscale("log")
    ax.grid(alpha=0.3)
    ax.legend(loc="lower left", framealpha=0.85)
    ax.set_title("step sizes: the 1/5th success rule per lineage")
    return ax


def explorations(opt: RLPF, ax: Axes | None = None) -> Axes:
    """The share of the asks that explored (drew θ uniformly), per bin of trials."""
    ax = _axes(ax)
    history = opt.history
    asked = np.asarray(history["asked"])
    explored = np.asarray(history["explored"])
    ax.set_xlabel("trial")
    ax.set_ylabel("share of the asks that explored")
    ax.set_ylim(-0.02, 1.02)
    ax.grid(alpha=0.3)
    if len(asked) == 0:
        ax.text(0.5, 0.5, "no ask yet", ha="center", va="center", transform=ax.transAxes)
        return ax
    first, last = _bins(history)
    share = explored / asked
    # One step per bin, from its first trial to its last.
    ax.stairs(
        share,
        np.append(first - 0.5, last[-1] + 0.5),
        color="tab:purple",
        lw=2,
        label=f"per bin of {history['width']} trials",
    )
    ax.set_xlim(0.5, last[-1] + 0.5)
    total = int(explored.sum())
    ax.set_title(f"{total} of {int(asked.sum())} asks explored ({total / asked.sum():.1%})")
    ax.legend(loc="upper right", framealpha=0.85)
    return ax


def save_all(
    opt: RLPF, out: str | os.PathLike[str], *, dims: Sequence[int] = (0, 1), dpi: int = 120
) -> list[Path]:
    """Write rewards.png, particles.png, scales.png and explorations.png into ``out``;
    return their paths."""
    folder = Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    written = []
    for name, draw in (
        ("rewards", lambda: rewards(opt)),
        ("particles", lambda: particles(opt, dims)),
        ("scales", lambda: scales(opt)),
        ("explorations", lambda: explorations(opt)),
    ):
        ax: Any = draw()
        path = folder / f"{name}.png"
        ax.figure.savefig(path, dpi=dpi)
        written.append(path)
    return written
