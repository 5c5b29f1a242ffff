"""``rlpf reproduce``: run the paper's four experiments, draw the figures, write the report.

>>> from rlpf.experiments.reproduce import QUICK, reproduce
>>> summary = reproduce("rlpf-reproduce", QUICK)            # doctest: +SKIP
>>> sorted(p.name for p in summary.files)                    # doctest: +SKIP
['figure1.png', 'figure2.png', 'figure3.png', 'figure4.png', 'report.json', 'report.md']

The output directory gets ``figure1.png`` to ``figure4.png``, ``report.md``
(the table of claims, the open choices and the sensitivity sweep) and
``report.json`` (the same table and every number behind it).
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

from . import figure1, figure2, figure3, figure4, report, sensitivity
from .alternatives import expected_uniform_alternatives
from .plotting import pyplot
from .trials import N_EXPLORE_1D, N_EXPLORE_2D, TRIALS_2D

__all__ = ["DEFAULT_OUT", "FULL", "QUICK", "Config", "Summary", "reproduce"]

#: Where ``rlpf reproduce`` writes unless told otherwise (relative to the working directory).
DEFAULT_OUT = "rlpf-reproduce"


@dataclass(frozen=True)
class Config:
    """How much work to do.

    ``runs`` is the number of runs of Figure 2 (the paper: 50) and of seeds
    behind each count of Figures 1, 3, 4 and the GRS row; the sweep uses
    ``sweep_runs`` 1-D runs and ``sweep_seeds`` 2-D seeds per variant.
    """

    runs: int = figure2.N_RUNS
    sweep_runs: int = 20
    sweep_seeds: int = 20
    seed0: int = 0
    quick: bool = False

    def with_runs(self, runs: int) -> Config:
        """This config with ``runs`` runs, the sweep capped at as many."""
        if runs < 2:
            raise ValueError(f"runs must be an integer >= 2, got {runs!r}")
        return replace(
            self,
            runs=runs,
            sweep_runs=min(self.sweep_runs, runs),
            sweep_seeds=min(self.sweep_seeds, runs),
        )

    def total_trials(self) -> int:
        """Trials the whole reproduction performs (the progress bar's total)."""
        one_d = self.runs * figure1.N_TRIALS + 2 * 2 * self.runs * figure2.N_TRIALS
        two_d = 3 * self.runs * TRIALS_2D
        return one_d + two_d + sensitivity.trials(self.sweep_runs, self.sweep_seeds)


#: The full reproduction (the default of ``rlpf reproduce``).
FULL = Config()
#: ``rlpf reproduce --quick``: 20 seeds for the counts and Figure 2, a thin sweep; seconds.
QUICK = Config(runs=20, sweep_runs=10, sweep_seeds=3, quick=True)


@dataclass
class Summary:
    """What :func:`reproduce` wrote and found."""

    out: Path
    files: list[Path]
    rows: list[report.Row]
    elapsed: float


def reproduce(
    out: str | Path = DEFAULT_OUT, config: Config | None = None, *, progress: bool = True
) -> Summary:
    """Run everything with ``config`` and write figures and reports into ``out``."""
    from tqdm.auto import tqdm

    import rlpf
    from rlpf.problems import PAPER_1D_BOUNDS, PAPER_1D_WIDE_BOUNDS

    cfg = FULL if config is None else config
    directory = Path(out)
    directory.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    runs, seed0 = cfg.runs, cfg.seed0

    with tqdm(
        total=cfg.total_trials(), unit="trial", desc="rlpf reproduce", disable=not progress
    ) as bar:

        def step(stage: str) -> Any:
            bar.set_postfix_str(stage, refresh=False)
            return bar.update

        fig1 = figure1.run(runs=runs, seed0=seed0, progress=step("figure 1"))
        fig2 = [
            figure2.run(runs=runs, bounds=bounds, seed0=seed0, progress=step("figure 2"))
            for bounds in (PAPER_1D_BOUNDS, PAPER_1D_WIDE_BOUNDS)
        ]
        fig3 = figure3.run(seeds=runs, seed0=seed0, progress=step("figure 3"))
        fig4 = figure4.run(seeds=runs, seed0=seed0, progress=step("figure 4"))
        grs = figure3.run_grs(seeds=runs, seed0=seed0, progress=step("GRS"))
        sweep = sensitivity.run(
            runs_1d=cfg.sweep_runs, seeds_2d=cfg.sweep_seeds, seed0=seed0, progress=step("sweep")
        )
        bar.set_postfix_str("figures")
        names = ["figure1.png", "figure2.png", "figure3.png", "figure4.png"]
        plt = pyplot()
        for name, draw in zip(
            names,
            (
                lambda p: figure1.plot(fig1, p),
                lambda p: figure2.plot(fig2, p),
                lambda p: figure3.plot(fig3, p),
                lambda p: figure4.plot(fig4, p),
            ),
        ):
            plt.close(draw(directory / name))

    elapsed = time.perf_counter() - start
    rows = report.claims(fig1, fig2, fig3, fig4, grs)
    settings = {
        **asdict(cfg),
        "n_explore_1d": N_EXPLORE_1D,
        "n_explore_2d": N_EXPLORE_2D,
        "late": figure2.LATE,
    }
    expected_all, expected_above = expected_uniform_alternatives()
    data = {
        "figure1": fig1.summary(),
        "figure2": {f"[{r.bounds[0, 0]:g}, {r.bounds[0, 1]:g}]": r.summary() for r in fig2},
        "figure3": _with_curves(fig3),
        "figure4": {
            **_with_curves(fig4),
            "initial_policies": fig4.extra["initial_policies"].tolist(),
        },
        "grs": {
            **_with_curves(grs),
            "expected": {"alternatives": expected_all, "above_threshold": expected_above},
        },
        "sensitivity": sweep.summary(),
    }
    version = rlpf.__version__
    md = directory / "report.md"
    js = directory / "report.json"
    md.write_text(
        report.to_markdown(rows, sweep, settings, names, elapsed, version), encoding="utf-8"
    )
    js.write_text(report.to_json(rows, data, settings, elapsed, version), encoding="utf-8")
    files = [directory / n for n in names] + [md, js]
    return Summary(directory, files, rows, elapsed)


def _with_curves(result: Any) -> dict[str, Any]:
    """A 2-D result's summary plus its mean curves (every 10th trial, to keep the file small)."""
    return {
        **result.summary(),
        "curve_trials": list(range(10, result.n_trials + 1, 10)),
        "curve_alternatives_mean": result.curve_all.mean(axis=0)[9::10].tolist(),
        "curve_above_threshold_mean": result.curve_above.mean(axis=0)[9::10].tolist(),
    }
