"""The report of ``rlpf reproduce``: one table of the paper's claims, checked against the data.

Every row names an experiment and a metric, the paper's value, rlpf's
measured value (mean ± std over seeds), the criterion applied and whether
it holds. Criteria are computed from the data here, nothing is set by
hand: a claim the measurements do not support reads "no".
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from .alternatives import AlternativesResult, expected_uniform_alternatives
from .figure1 import Figure1Result
from .figure2 import Figure2Result
from .sensitivity import SweepResult
from .stats import Stat
from .trials import library_defaults

__all__ = ["Row", "claims", "open_choices", "to_json", "to_markdown"]


@dataclass(frozen=True)
class Row:
    """One line of the table; ``holds`` is None for rows that only inform."""

    experiment: str
    metric: str
    paper: str
    measured: str
    criterion: str
    holds: bool | None
    value: float | None = None


def _difference(a: Stat, b: Stat) -> tuple[float, float]:
    """Difference of the means and its standard error (Welch)."""
    se = math.sqrt(a.std**2 / max(a.n, 1) + b.std**2 / max(b.n, 1))
    return a.mean - b.mean, se


def _domain(result: Figure2Result) -> str:
    low, high = result.bounds[0]
    return f"[{low:g}, {high:g}]"


def claims(
    figure1: Figure1Result,
    figure2: list[Figure2Result],
    figure3: AlternativesResult,
    figure4: AlternativesResult,
    grs: AlternativesResult,
) -> list[Row]:
    """The table's rows, every verdict computed from the measurements."""
    rows = []
    share, uniform = figure1.top_share, figure1.uniform_share
    rows.append(
        Row(
            "Figure 1",
            f"share of particles in the top 10% of the reward range ({share.n} seeds)",
            "particles cluster around the highest peaks",
            f"{100 * share.mean:.1f}% ± {100 * share.std:.1f}% (uniform sampling: "
            f"{100 * uniform:.1f}%)",
            "more than twice the uniform share",
            share.mean > 2 * uniform,
            share.mean,
        )
    )
    for result in figure2:
        where = f"Figure 2, θ ∈ {_domain(result)}"
        runs, late = len(result.seeds), result.late
        r, g = result.late_reward("rlpf"), result.late_reward("grs")
        rows.append(
            Row(
                where,
                f"late-trial reward: mean over runs and the last {late} of {result.n_trials} "
                f"trials ({runs} runs; ± is the std across runs of each run's mean)",
                "RLPF outperforms GRS in achieved reward",
                f"RLPF {r.format(3)}, GRS {g.format(3)}",
                "RLPF mean > GRS mean",
                r.mean > g.mean,
                r.mean,
            )
        )
        sr, sg = result.late_spread("rlpf"), result.late_spread("grs")
        rows.append(
            Row(
                where,
                f"late-trial spread: std across runs of the reward at each of the last {late} "
                "trials, averaged (the band of Figure 2)",
                "RLPF has a lower level of variance",
                f"RLPF {sr:.3f}, GRS {sg:.3f}",
                "RLPF < GRS",
                sr < sg,
                sr,
            )
        )
        rows.append(
            Row(
                where,
                "second reading of the spread: std across runs of each run's late-trial mean",
                "(not stated)",
                f"RLPF {r.std:.3f}, GRS {g.std:.3f}",
                "(informative; GRS's is small because 25 independent draws are averaged)",
                None,
                r.std,
            )
        )
        br, bg = result.final_best("rlpf"), result.final_best("grs")
        rows.append(
            Row(
                where,
                f"best reward after {result.n_trials} trials",
                "(not stated)",
                f"RLPF {br.format(3)}, GRS {bg.format(3)}",
                "(informative)",
                None,
                br.mean,
            )
        )

    a3, b3 = figure3.final_all, figure3.final_above
    rows.append(
        Row(
            "Figure 3, RLPF",
            f"alternatives after {figure3.n_trials} trials ({a3.n} seeds)",
            "almost 1500",
            a3.format(),
            "≥ 1350 (90% of 1500)",
            a3.mean >= 1350,
            a3.mean,
        )
    )
    rows.append(
        Row(
            "Figure 3, RLPF",
            f"alternatives above threshold ({figure3.threshold:g})",
            "around 900",
            b3.format(),
            "≥ 900",
            b3.mean >= 900,
            b3.mean,
        )
    )

    a4, b4 = figure4.final_all, figure4.final_above
    rows.append(
        Row(
            "Figure 4, PoWER",
            f"alternatives after {figure4.n_trials} trials ({a4.n} seeds)",
            "fewer than 1000",
            a4.format(),
            "< 1000",
            a4.mean < 1000,
            a4.mean,
        )
    )
    rows.append(
        Row(
            "Figure 4, PoWER",
            f"alternatives above threshold ({figure4.threshold:g})",
            "around 700",
            b4.format(),
            "595 to 805 (700 ± 15%)",
            595 <= b4.mean <= 805,
            b4.mean,
        )
    )
    for metric, mine, theirs, paper in (
        ("alternatives", a3, a4, "≈1500 vs < 1000"),
        ("alternatives above threshold", b3, b4, "≈900 vs ≈700"),
    ):
        diff, se = _difference(mine, theirs)
        rows.append(
            Row(
                "Figures 3 vs 4",
                f"RLPF − PoWER, {metric}",
                f"RLPF finds more ({paper})",
                f"{diff:+.0f} (standard error {se:.0f})",
                "difference > 2 standard errors",
                diff > 2 * se,
                diff,
            )
        )

    expected_all, expected_above = expected_uniform_alternatives(grs.n_trials, grs.bounds)
    for metric, measured, expected in (
        ("alternatives", grs.final_all, expected_all),
        ("alternatives above threshold", grs.final_above, expected_above),
    ):
        tolerance = max(3 * measured.std / math.sqrt(measured.n), 0.01 * expected)
        rows.append(
            Row(
                "GRS on eq. (2)",
                f"{metric} after {grs.n_trials} trials ({measured.n} seeds)",
                f"(reference) {expected:.0f} expected for uniform sampling",
                measured.format(),
                f"within {tolerance:.0f} of {expected:.1f} (3 standard errors, at least 1%)",
                abs(measured.mean - expected) <= tolerance,
                measured.mean,
            )
        )
    diff, se = _difference(b3, grs.final_above)
    rows.append(
        Row(
            "Figure 3 vs GRS",
            "RLPF − GRS, alternatives above threshold",
            "(implied: the particle filter beats random sampling)",
            f"{diff:+.0f} (standard error {se:.0f})",
            "difference > 2 standard errors",
            diff > 2 * se,
            diff,
        )
    )
    return rows


def open_choices(config: dict[str, Any]) -> list[str]:
    """The choices the paper leaves open, as made here (Markdown list items)."""
    defaults = library_defaults()
    names = ("eps0", "noise_scale", "sharing", "decay", "transform", "beta", "p_explore")
    quoted = "".join(f"\n  - `{name}={defaults[name]!r}`" for name in names if name in defaults)
    return [
        "**The 1-D domain.** The paper gives none for its Figure 1 function. rlpf uses "
        "Θ = [0, 5] (`rlpf.problems.PAPER_1D_BOUNDS`, 30 local maxima, the landscape of "
        "Figure 1) and repeats Figure 2 on [0, 10] (`PAPER_1D_WIDE_BOUNDS`, 63 local maxima).",
        "**The 2-D bounds.** Θ = [−50, 50]² (`PAPER_2D_BOUNDS`): both optimal lines θ1 = ±25 "
        "lie in the middle of their half. Tiles are 1 × 1 on the 100 × 100 grid.",
        "**Trials and L on 1-D.** 100 trials a run as in Figure 2, the first "
        f"{config['n_explore_1d']} exploratory (L = n_explore); Figure 1 shows one such run. "
        f"The late-trial reward is the mean over runs of the last {config['late']} trials; "
        "the late-trial spread is the std across runs of the reward at each of those trials, "
        "averaged over them (the band of Figure 2).",
        "**Alternatives above threshold.** A tile counts when at least one of its particles "
        "reaches 950 (95% of the maximum 1000).",
        "**The search, ε0, λ, g and P_explore after the initial phase.** RLPF runs the "
        'paper\'s particle search (`search="particles"`: a parent drawn in proportion to '
        "g(R), perturbed by noise), with the library's defaults for the rest; the library's "
        "default search, the lineages (a CMA-ES per lineage), converges on a point of each "
        "optimal line and so covers fewer tiles: it is a row of the sweep below. The "
        "experiments set only the bounds, the seed and n_explore "
        f"({config['n_explore_1d']} on 1-D, {config['n_explore_2d']} on 2-D). As the "
        "installed rlpf documents them:" + quoted + "\n\n  The sensitivity sweep below "
        "changes them one at a time.",
        "**PoWER** (`rlpf.baselines.PoWER`): the return-weighted episodic update over the 10 "
        "best rollouts of the restart, variance re-estimated from the best 100 and clipped to "
        "[0.1, 10] × σ0² (Kober's reference code); σ0 = 10% of each width (the paper does not "
        "state it; swept below); the first rollout of a restart is its random initial policy; "
        "explored θ outside Θ are mirrored back; 25 restarts × 80 trials.",
        "**Statistics.** Every count is mean ± sample standard deviation (ddof = 1) over "
        f"{config['runs']} seeds (seed {config['seed0']} onwards); run i of each method uses "
        "seed seed0 + i.",
    ]


def _cell(text: str) -> str:
    return text.replace("|", "\\|")


def _verdict(holds: bool | None) -> str:
    return "—" if holds is None else ("yes" if holds else "**no**")


def to_markdown(
    rows: list[Row],
    sweep: SweepResult,
    config: dict[str, Any],
    figures: list[str],
    elapsed: float,
    version: str,
) -> str:
    """The Markdown report: the table, the figures, the open choices and the sweep."""
    held = sum(1 for r in rows if r.holds)
    checked = sum(1 for r in rows if r.holds is not None)
    lines = [
        "# rlpf reproduce: the paper's four experiments",
        "",
        f"rlpf {version}; {config['runs']} runs/seeds per experiment"
        f"{' (quick mode)' if config['quick'] else ''}; {elapsed:.1f} s. "
        f"{held} of {checked} checked claims hold.",
        "",
        "| experiment | metric | paper | rlpf (mean ± std) | criterion | claim holds |",
        "|---|---|---|---|---|---|",
    ]
    for r in rows:
        cells = [r.experiment, r.metric, r.paper, r.measured, r.criterion, _verdict(r.holds)]
        lines.append("| " + " | ".join(_cell(c) for c in cells) + " |")
    lines += ["", "## Figures", ""]
    lines += [f"![{name}]({name})" for name in figures]
    lines += ["", "## Choices the paper leaves open", ""]
    lines += [f"- {item}" for item in open_choices(config)]
    lines += [
        "",
        "## Sensitivity to ε0, λ, g and P_explore",
        "",
        "One option changed at a time from the particle search with the library's "
        "defaults. 1-D: RLPF's late-trial "
        f"reward, mean ± std across {sweep.runs_1d} runs, and its late-trial spread (std "
        f"across runs per trial, averaged); 2-D: alternatives after 2000 trials, mean ± std "
        f"over {sweep.seeds_2d} seeds. GRS on the same seeds is the first row.",
        "",
        "| variant | 1-D [0, 5] late reward | spread | 1-D [0, 10] late reward | spread "
        "| 2-D alternatives | 2-D above threshold |",
        "|---|---|---|---|---|---|---|",
    ]
    for row in [sweep.grs, *sweep.rlpf]:
        cells = [_cell(row.name)]
        for domain in ("[0, 5]", "[0, 10]"):
            cells += [row.late_reward[domain].format(3), f"{row.late_spread[domain]:.3f}"]
        cells += [row.alternatives.format(), row.above_threshold.format()]
        lines.append("| " + " | ".join(cells) + " |")
    lines += [
        "",
        "PoWER's initial exploration σ0 (as a share of the width; 10% is the default):",
        "",
        "| PoWER σ0 | 2-D alternatives | 2-D above threshold |",
        "|---|---|---|",
    ]
    for prow in sweep.power:
        lines.append(
            f"| {100 * prow.sigma0_fraction:g}% | {prow.alternatives.format()} | "
            f"{prow.above_threshold.format()} |"
        )
    lines.append("")
    return "\n".join(lines)


def to_json(
    rows: list[Row],
    data: dict[str, Any],
    config: dict[str, Any],
    elapsed: float,
    version: str,
) -> str:
    """The JSON report: the table's rows and every number behind them."""
    payload = {
        "rlpf_version": version,
        "config": config,
        "elapsed_seconds": elapsed,
        "claims": [asdict(r) for r in rows],
        "open_choices": open_choices(config),
        "library_defaults": library_defaults(),
        **data,
    }
    return json.dumps(payload, indent=1, ensure_ascii=False, default=_default)


def _default(value: Any) -> Any:
    import numpy as np

    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    if isinstance(value, Path):
        return str(value)
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")
