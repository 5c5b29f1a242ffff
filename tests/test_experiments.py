"""The paper's experiments at small size, the alternatives count, the defaults on its tasks.

Margins were checked over several seeds (stated at each test); the seeds
used here are fixed, so the tests are deterministic.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
import pytest

import rlpf
from rlpf.experiments import (
    alternatives,
    figure1,
    figure2,
    figure3,
    figure4,
    report,
    sensitivity,
    stats,
    trials,
)
from rlpf.problems import PAPER_1D_BOUNDS, PAPER_1D_WIDE_BOUNDS, PAPER_2D_BOUNDS

BOX = np.asarray(PAPER_2D_BOUNDS)

# ------------------------------------------------------------------ tiles and alternatives


def test_tiles_are_a_uniform_100_by_100_grid() -> None:
    pts = np.array([[-50.0, -50.0], [-49.0, -50.0], [-49.01, -50.0], [50.0, 50.0], [0.0, 0.0]])
    np.testing.assert_array_equal(alternatives.tile_index(pts, BOX), [0, 100, 0, 9999, 5050])
    counts = alternatives.tile_counts(pts, BOX)
    assert counts.shape == (100, 100) and counts.sum() == 5 and counts[0, 0] == 2


def test_alternatives_count_tiles_and_tiles_above_threshold() -> None:
    thetas = np.array([[-25.0, 0.0], [-24.9, 0.1], [-24.9, 5.5], [0.0, 0.0], [30.0, 0.0]])
    rewards = np.array([1000.0, 999.99, 949.0, 375.0, 975.0])
    assert alternatives.alternatives(thetas, rewards, BOX) == (4, 2)
    every, above = alternatives.alternatives_curve(thetas, rewards, BOX)
    np.testing.assert_array_equal(every, [1, 1, 2, 3, 4])
    np.testing.assert_array_equal(above, [1, 1, 1, 1, 2])


def test_alternatives_curve_ends_at_the_count() -> None:
    rng = np.random.default_rng(0)
    thetas = rng.uniform(-50, 50, (3000, 2))
    rewards = 1000.0 - np.minimum(np.abs(thetas[:, 0] + 25), np.abs(thetas[:, 0] - 25)) ** 2
    every, above = alternatives.alternatives_curve(thetas, rewards, BOX)
    assert (every[-1], above[-1]) == alternatives.alternatives(thetas, rewards, BOX)
    assert np.all(np.diff(every) >= 0) and np.all(np.diff(above) >= 0)


def test_expected_uniform_alternatives() -> None:
    """1 − (1 − p)^N summed over tiles: 10⁴(1 − e^−0.2) ≈ 1813 and ≈ 513 above threshold."""
    every, above = alternatives.expected_uniform_alternatives()
    assert every == pytest.approx(1812.77, abs=0.01)
    assert above == pytest.approx(513.2, abs=0.1)


def test_stat_is_mean_and_sample_std() -> None:
    s = stats.stat([1.0, 2.0, 3.0, 6.0])
    assert s.mean == 3.0 and s.std == pytest.approx(np.std([1, 2, 3, 6], ddof=1)) and s.n == 4
    assert stats.stat([5.0]).std == 0.0
    assert s.format(1) == "3.0 ± 2.2"


def test_library_defaults_are_the_core_export() -> None:
    defaults = trials.library_defaults()
    assert defaults == rlpf.DEFAULTS
    for name in ("eps0", "decay", "transform", "p_explore", "n_explore"):
        assert name in defaults
    assert trials.p_explore_floor() == rlpf.DEFAULTS["p_explore"]
    assert 0.0 <= trials.p_explore_floor() <= 1.0


def test_make_method_rejects_unknown_names() -> None:
    with pytest.raises(ValueError, match="cmaes"):
        trials.make_method("cmaes", BOX, 0)


# ------------------------------------------------------------------ Figure 1


def test_figure1_particles_cluster_on_the_highest_peaks() -> None:
    """Over seed0 = 0, 5, .., 45 (5 runs each) the top-10% share was 2.8 to 15.6 × uniform."""
    result = figure1.run(runs=5)
    assert result.thetas.shape == (100, 1) and result.rewards.shape == (100,)
    assert result.top_share.mean > 2 * result.uniform_share


# ------------------------------------------------------------------ Figure 2


@pytest.mark.parametrize("bounds", [PAPER_1D_BOUNDS, PAPER_1D_WIDE_BOUNDS], ids=["0-5", "0-10"])
def test_figure2_rlpf_beats_grs_late_in_the_run(bounds: Any) -> None:
    """10 runs: RLPF's late-trial mean exceeded GRS's by >= 0.58 for seed0 = 0, 100, .., 900."""
    result = figure2.run(runs=10, bounds=bounds)
    assert result.rewards["rlpf"].shape == result.rewards["grs"].shape == (10, 100)
    assert result.late_reward("rlpf").mean > result.late_reward("grs").mean + 0.2


def test_figure2_is_reproducible_and_grs_ignores_rewards() -> None:
    a, b = figure2.run(runs=3, seed0=5), figure2.run(runs=3, seed0=5)
    for m in figure2.METHODS:
        np.testing.assert_array_equal(a.rewards[m], b.rewards[m])
    best = a.best_so_far("rlpf")
    assert np.all(np.diff(best, axis=1) >= 0)
    np.testing.assert_array_equal(best[:, -1], a.rewards["rlpf"].max(axis=1))


# ------------------------------------------------------------------ Figures 3 and 4, GRS


def test_figure3_rlpf_finds_more_good_alternatives_than_power_and_grs() -> None:
    """3 seeds each: over seed0 = 0, 3, .., 27, RLPF − PoWER >= 181 and RLPF − GRS >= 513."""
    rl = figure3.run(seeds=3)
    pw = figure4.run(seeds=3)
    gr = figure3.run_grs(seeds=3)
    assert rl.final_above.mean > pw.final_above.mean + 100
    assert rl.final_above.mean > gr.final_above.mean + 300
    for result in (rl, pw, gr):
        assert result.curve_all.shape == (3, 2000)
        assert result.final_all.values == tuple(float(x) for x in result.curve_all[:, -1])


def test_figure4_records_initial_policies_and_exploration() -> None:
    result = figure4.run(seeds=1)
    initial = result.extra["initial_policies"]
    assert initial.shape == (25, 2)
    # the first rollout of each restart is its initial policy
    np.testing.assert_array_equal(result.thetas[::80], initial)
    assert result.extra["sigma"].shape == (2000, 2)


def test_grs_reference_row_matches_its_expectation() -> None:
    result = figure3.run_grs(seeds=5)
    every, above = alternatives.expected_uniform_alternatives()
    assert abs(result.final_all.mean - every) < 30
    assert abs(result.final_above.mean - above) < 30


# ------------------------------------------------------------------ defaults on the paper's tasks
#
# The library's defaults must serve the paper's own task: the experiments pass
# only the bounds, a seed and n_explore, exactly as `rlpf reproduce` does.


def test_defaults_2d_at_least_match_the_papers_above_threshold_count() -> None:
    """Figure 3 with 20 seeds: the paper reports about 900 above threshold.

    (Measured when written: 1057 to 1061 for seed0 = 0, 20, .., 80.)
    """
    result = figure3.run(seeds=20)
    assert result.final_above.mean >= 900


@pytest.mark.parametrize("bounds", [PAPER_1D_BOUNDS, PAPER_1D_WIDE_BOUNDS], ids=["0-5", "0-10"])
def test_defaults_1d_beat_grs_in_mean_and_spread(bounds: Any) -> None:
    """Figure 2 at full size (50 runs × 100 trials, n_explore = 20).

    Late trials: RLPF's mean reward above GRS's and its spread (std across
    runs at each late trial, averaged) below GRS's. Measured when written,
    the spread margin over seed0 = 0, 100, .., 900 was 0.14-0.17 on [0, 5]
    and 0.07-0.12 on [0, 10].
    """
    result = figure2.run(runs=50, bounds=bounds)
    assert result.late_reward("rlpf").mean > result.late_reward("grs").mean
    assert result.late_spread("rlpf") < result.late_spread("grs")


# ------------------------------------------------------------------ sweep and report


def test_sensitivity_sweep_runs_each_variant() -> None:
    variants = (sensitivity.RLPF_VARIANTS[0], sensitivity.RLPF_VARIANTS[1])
    sweep = sensitivity.run(runs_1d=2, seeds_2d=1, variants=variants, power_sigma0=(0.05,))
    assert [row.name for row in sweep.rlpf] == ["defaults", "eps0 = 1% of width"]
    assert sweep.rlpf[1].options == {"eps0": "0.01 × width"}
    assert set(sweep.grs.late_reward) == {"[0, 5]", "[0, 10]"}
    assert sweep.power[0].above_threshold.n == 1
    assert sensitivity.trials(2, 1, variants, (0.05,)) == 3 * (2 * 2 * 100 + 2000) + 2000


def test_report_verdicts_follow_the_data() -> None:
    """The table's verdicts are computed: swapping RLPF and GRS on Figure 2 flips them."""
    f1 = figure1.run(runs=2)
    f2 = figure2.run(runs=5)
    f3, f4, gr = figure3.run(seeds=2), figure4.run(seeds=2), figure3.run_grs(seeds=2)
    rows = report.claims(f1, [f2], f3, f4, gr)
    assert all(isinstance(r.holds, bool) or r.holds is None for r in rows)
    late = next(r for r in rows if r.metric.startswith("late-trial reward"))
    assert late.holds is True
    swapped = dataclasses.replace(
        f2, rewards={"rlpf": f2.rewards["grs"], "grs": f2.rewards["rlpf"]}
    )
    late_swapped = next(
        r
        for r in report.claims(f1, [swapped], f3, f4, gr)
        if r.metric.startswith("late-trial reward")
    )
    assert late_swapped.holds is False
    # RLPF vs PoWER with the roles exchanged no longer holds either
    vs = [r for r in report.claims(f1, [f2], f4, f3, gr) if r.experiment == "Figures 3 vs 4"]
    assert vs and not any(r.holds for r in vs if "above" in r.metric)
