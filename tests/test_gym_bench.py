"""The Gymnasium harness (benches/gym_bench.py): its medians' bootstrap intervals and its table."""

from __future__ import annotations

import json
import statistics

import numpy as np
import pytest


@pytest.fixture(scope="module")
def gym_bench(load_bench):
    return load_bench("gym_bench.py", "gym_bench")


def test_the_interval_holds_the_median_and_narrows_with_more_seeds(gym_bench):
    rng = np.random.default_rng(1)
    few, many = (list(rng.exponential(100.0, n)) for n in (10, 400))
    for values in (few, many):
        lo, hi = gym_bench.median_ci(values)
        assert lo <= statistics.median(values) <= hi
    (lo10, hi10), (lo400, hi400) = gym_bench.median_ci(few), gym_bench.median_ci(many)
    assert hi400 - lo400 < (hi10 - lo10) / 2
    # The median of an exponential(100) is 100 ln 2 = 69.3: inside the 400-run interval.
    assert lo400 < 100.0 * np.log(2.0) < hi400


def test_the_interval_is_reproducible_and_exact_for_equal_values(gym_bench):
    values = [3.0, 1.0, 4.0, 1.0, 5.0, 9.0, 2.0, 6.0]
    assert gym_bench.median_ci(values) == gym_bench.median_ci(values)
    assert gym_bench.median_ci([500.0] * 7) == (500.0, 500.0)


def test_unreached_runs_count_as_infinite(gym_bench):
    # Seven of ten never reach: most resampled medians are unreached, the upper end inf.
    lo, hi = gym_bench.median_ci([30, 40, 50] + [None] * 7)
    assert np.isfinite(lo) and hi == np.inf
    assert gym_bench.median_ci([None] * 5) == (np.inf, np.inf)


def test_the_table_shows_each_median_with_its_interval(gym_bench):
    runs = [
        {
            "env": "CartPole-v1",
            "method": "random",
            "seed": s,
            "episodes": 600,
            "final_return": 500.0 - s,
            "episodes_to_target": None if s == 9 else 30 * (s + 1),
            "wall_s": 1.0,
            "optimizer_s": 0.0,
        }
        for s in range(10)
    ]
    (summary,) = gym_bench.summarise(runs)
    assert summary["median_episodes_to_target"] == 165.0
    lo, hi = summary["ci_episodes_to_target"]
    assert lo is not None and lo <= 165.0 and (hi is None or 165.0 <= hi)
    row = gym_bench.markdown([summary]).splitlines()[-1]
    assert f"| 165 ({lo:.0f}, {_episodes(hi)}) |" in row
    assert "| 9/10 |" in row
    json.dumps(summary, allow_nan=False)  # strict JSON: no inf
    assert "495.5 [" in row


def _episodes(value: float | None) -> str:
    return "not reached" if value is None else f"{value:.0f}"
