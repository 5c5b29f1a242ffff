"""A small sensitivity sweep over the choices the paper leaves open: ε0, λ and g.

The paper states no values for the initial noise ε0, its decay λ or the
reward transformation g (Algorithm 1, lines 11 and 18), nor P_explore after
the initial phase. The experiments run the library's defaults; this sweep
changes one of them at a time (and the noise scale from per-particle to the
paper's single global schedule) and repeats the measurements that carry the
paper's claims:

- the 1-D late-trial reward and spread of Figure 2 (last 25 of 100 trials,
  n_explore = 20) on ``[0, 5]`` and ``[0, 10]``;
- the 2-D alternatives and above-threshold alternatives of Figure 3
  (2000 trials, n_explore = 400).

It also varies PoWER's initial exploration σ0, which the paper does not
state either and which decides how many alternatives PoWER visits.

>>> from rlpf.experiments import sensitivity
>>> sweep = sensitivity.run(runs_1d=2, seeds_2d=1, variants=sensitivity.RLPF_VARIANTS[:2],
...                         power_sigma0=(0.1,))
>>> [row.name for row in sweep.rlpf]
['defaults', 'eps0 = 1% of width']
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from . import figure2, figure3, figure4
from .stats import Stat
from .trials import N_EXPLORE_1D, N_EXPLORE_2D, TRIALS_2D, Progress

__all__ = [
    "POWER_SIGMA0",
    "RLPF_VARIANTS",
    "PowerRow",
    "SweepResult",
    "SweepRow",
    "Variant",
    "run",
    "trials",
]


@dataclass(frozen=True)
class Variant:
    """One change to the library's defaults; ``eps0_fraction`` is ε0 as a share of each width."""

    name: str
    options: dict[str, Any] = field(default_factory=dict)
    eps0_fraction: float | None = None

    def rlpf_options(self, widths: np.ndarray) -> dict[str, Any]:
        options = dict(self.options)
        if self.eps0_fraction is not None:
            options["eps0"] = [float(w) * self.eps0_fraction for w in widths]
        return options


#: The RLPF variants: the defaults, then one of ε0, λ or g changed at a time.
RLPF_VARIANTS: tuple[Variant, ...] = (
    Variant("defaults"),
    Variant("eps0 = 1% of width", eps0_fraction=0.01),
    Variant("eps0 = 2% of width", eps0_fraction=0.02),
    Variant("eps0 = 5% of width", eps0_fraction=0.05),
    Variant("eps0 = 10% of width", eps0_fraction=0.10),
    Variant("eps0 = 20% of width", eps0_fraction=0.20),
    Variant("λ = 0.99", {"decay": 0.99}),
    Variant("λ = 0.995", {"decay": 0.995}),
    Variant("λ = 0.999", {"decay": 0.999}),
    Variant("λ = 1 (no decay)", {"decay": 1.0}),
    Variant("global noise scale (the paper's ε_n = ε0·λ^(n−L−1))", {"noise_scale": "global"}),
    Variant("no sharing", {"sharing": False}),
    Variant(
        "the paper's RLPF: global noise scale, no sharing",
        {"noise_scale": "global", "sharing": False},
    ),
    Variant("g = R (identity)", {"transform": "identity"}),
    Variant("g = R − min R + 1% (shift)", {"transform": "shift"}),
    Variant("g = (1 + R)² (power)", {"transform": "power", "power": 2.0}),
    Variant("g = exp, relative β = 3", {"transform": "exp", "beta": 3.0, "relative_beta": True}),
    Variant("g = exp, relative β = 30", {"transform": "exp", "beta": 30.0, "relative_beta": True}),
    Variant("P_explore after L = 0", {"p_explore": 0.0}),
    Variant("P_explore after L = 0.1", {"p_explore": 0.1}),
    Variant("search = lineages (the library's default search)", {"search": "lineages"}),
)

#: PoWER's σ0 as shares of the width (0.1 is :class:`rlpf.baselines.PoWER`'s default).
POWER_SIGMA0: tuple[float, ...] = (0.02, 0.05, 0.1, 0.2, 0.3)

_1D_DOMAINS = ("[0, 5]", "[0, 10]")


@dataclass
class SweepRow:
    """One RLPF variant (or the GRS reference): 1-D late-trial reward and spread, 2-D counts."""

    name: str
    options: dict[str, Any]
    late_reward: dict[str, Stat]
    late_spread: dict[str, float]
    alternatives: Stat
    above_threshold: Stat

    def to_dict(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "options": self.options,
            "late_reward": {k: v.to_dict() for k, v in self.late_reward.items()},
            "late_spread": dict(self.late_spread),
            "alternatives": self.alternatives.to_dict(),
            "above_threshold": self.above_threshold.to_dict(),
        }


@dataclass
class PowerRow:
    """PoWER with one σ0: its 2-D counts."""

    sigma0_fraction: float
    alternatives: Stat
    above_threshold: Stat

    def to_dict(self) -> dict[str, Any]:
        return {
            "sigma0_fraction": self.sigma0_fraction,
            "alternatives": self.alternatives.to_dict(),
            "above_threshold": self.above_threshold.to_dict(),
        }


@dataclass
class SweepResult:
    runs_1d: int
    seeds_2d: int
    grs: SweepRow
    rlpf: list[SweepRow]
    power: list[PowerRow]

    def summary(self) -> dict[str, Any]:
        return {
            "runs_1d": self.runs_1d,
            "seeds_2d": self.seeds_2d,
            "grs": self.grs.to_dict(),
            "rlpf": [row.to_dict() for row in self.rlpf],
            "power": [row.to_dict() for row in self.power],
        }


def trials(
    runs_1d: int,
    seeds_2d: int,
    variants: tuple[Variant, ...] = RLPF_VARIANTS,
    power_sigma0: tuple[float, ...] = POWER_SIGMA0,
) -> int:
    """Trials :func:`run` performs (for a progress bar)."""
    per_variant = len(_1D_DOMAINS) * runs_1d * figure2.N_TRIALS + seeds_2d * TRIALS_2D
    return (len(variants) + 1) * per_variant + len(power_sigma0) * seeds_2d * TRIALS_2D


def run(
    *,
    runs_1d: int = 20,
    seeds_2d: int = 10,
    seed0: int = 0,
    variants: tuple[Variant, ...] = RLPF_VARIANTS,
    power_sigma0: tuple[float, ...] = POWER_SIGMA0,
    progress: Progress | None = None,
) -> SweepResult:
    """Run every variant on both 1-D domains and on eq. (2), and PoWER with every σ0."""
    from rlpf.problems import PAPER_1D_BOUNDS, PAPER_1D_WIDE_BOUNDS, PAPER_2D_BOUNDS

    domains = dict(zip(_1D_DOMAINS, (PAPER_1D_BOUNDS, PAPER_1D_WIDE_BOUNDS)))
    box_2d = np.asarray(PAPER_2D_BOUNDS, dtype=np.float64)

    def one_d(method: str, variant: Variant) -> tuple[dict[str, Stat], dict[str, float]]:
        late, spread = {}, {}
        for label, bounds in domains.items():
            box = np.asarray(bounds, dtype=np.float64)
            options = variant.rlpf_options(box[:, 1] - box[:, 0]) if method == "rlpf" else {}
            result = figure2.run(
                runs=runs_1d,
                bounds=box,
                seed0=seed0,
                n_explore=N_EXPLORE_1D,
                methods=(method,),
                progress=progress,
                **options,
            )
            late[label] = result.late_reward(method)
            spread[label] = result.late_spread(method)
        return late, spread

    late, spread = one_d("grs", Variant("GRS"))
    counts = figure3.run_grs(seeds=seeds_2d, seed0=seed0, progress=progress)
    grs = SweepRow("GRS (reference)", {}, late, spread, counts.final_all, counts.final_above)
    rows = []
    for variant in variants:
        late, spread = one_d("rlpf", variant)
        options_2d = variant.rlpf_options(box_2d[:, 1] - box_2d[:, 0])
        counts = figure3.run(
            seeds=seeds_2d, seed0=seed0, n_explore=N_EXPLORE_2D, progress=progress, **options_2d
        )
        shown = dict(variant.options)
        if variant.eps0_fraction is not None:
            shown["eps0"] = f"{variant.eps0_fraction:g} × width"
        rows.append(
            SweepRow(variant.name, shown, late, spread, counts.final_all, counts.final_above)
        )
    power_rows = []
    for fraction in power_sigma0:
        sigma0 = [float(w) * fraction for w in box_2d[:, 1] - box_2d[:, 0]]
        counts = figure4.run(seeds=seeds_2d, seed0=seed0, progress=progress, sigma0=sigma0)
        power_rows.append(PowerRow(fraction, counts.final_all, counts.final_above))
    return SweepResult(runs_1d, seeds_2d, grs, rows, power_rows)
