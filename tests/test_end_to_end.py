"""End to end on the paper's problems (Section 7): RLPF with its default options
beats global random sampling, the paper's baseline (Figure 2), and finds both
lines of optimal policies of the 2-D problem (Figure 3).

Only bounds, seed and n_explore are set; everything else is the library's
default, so these tests also guard the defaults.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
from numpy.typing import ArrayLike, NDArray

import rlpf
from rlpf import problems

SEEDS = [0, 1, 2, 3, 4]
LATE = 0.25  # the last quarter of the trials

Problem = Callable[[ArrayLike], Any]

CASES = {
    # Figure 2: 100 trials; an initial phase of 20 trials
    "paper_1d": (problems.paper_1d, problems.PAPER_1D_BOUNDS, 100, 20, 0.1),
    # Figure 3: 2000 trials, the first 400 exploratory
    "paper_2d": (problems.paper_2d, problems.PAPER_2D_BOUNDS, 2000, 400, 75.0),
}


def _rlpf_run(
    fn: Problem, bounds: Any, n_trials: int, n_explore: int, seed: int
) -> tuple[Any, NDArray[np.float64]]:
    opt = rlpf.RLPF(bounds, seed=seed, n_explore=n_explore)
    rewards = np.empty(n_trials)
    for i in range(n_trials):  # sequential, as in Algorithm 1
        theta = opt.ask()
        rewards[i] = fn(theta)
        opt.tell(theta, rewards[i])
    return opt, rewards


def _random_run(fn: Problem, bounds: Any, n_trials: int, seed: int) -> NDArray[np.float64]:
    b = np.asarray(bounds, dtype=np.float64)
    rng = np.random.default_rng(seed)
    thetas = rng.uniform(b[:, 0], b[:, 1], size=(n_trials, len(b)))
    return np.asarray(fn(thetas), dtype=np.float64)


def _late_mean(rewards: NDArray[np.float64]) -> float:
    return float(rewards[-int(len(rewards) * LATE) :].mean())


@functools.cache
def _results(name: str) -> dict[str, Any]:
    """RLPF and random sampling on problem ``name`` for every seed (computed once)."""
    fn, bounds, n_trials, n_explore, margin = CASES[name]
    out: dict[str, Any] = {"name": name, "margin": margin, "n_explore": n_explore, "seeds": {}}
    for seed in SEEDS:
        opt, rewards = _rlpf_run(fn, bounds, n_trials, n_explore, seed)
        out["seeds"][seed] = (opt, rewards, _random_run(fn, bounds, n_trials, seed))
    return out


@pytest.fixture(params=list(CASES))
def runs(request: pytest.FixtureRequest) -> dict[str, Any]:
    return _results(request.param)


def test_rlpf_beats_random_sampling_on_each_seed(runs: dict[str, Any]) -> None:
    for seed, (opt, rewards, random_rewards) in runs["seeds"].items():
        assert opt.trials == len(rewards)
        ours, theirs = _late_mean(rewards), _late_mean(random_rewards)
        assert ours > theirs, (
            f"{runs['name']} seed {seed}: RLPF late mean {ours} <= random {theirs}"
        )


def test_rlpf_beats_random_sampling_on_average(runs: dict[str, Any]) -> None:
    ours = np.mean([_late_mean(r) for _, r, _ in runs["seeds"].values()])
    theirs = np.mean([_late_mean(rr) for _, _, rr in runs["seeds"].values()])
    assert ours > theirs + runs["margin"], f"{runs['name']}: RLPF {ours} vs random {theirs}"


def test_rewards_and_best_are_consistent(runs: dict[str, Any]) -> None:
    for opt, rewards, _ in runs["seeds"].values():
        np.testing.assert_array_equal(opt.rewards, rewards)
        best = opt.best
        assert best is not None
        assert best[1] == rewards.max()


def test_paper_2d_finds_both_optimal_lines() -> None:
    """Figure 3: the particles cluster around theta1 = -25 and theta1 = +25, not just one."""
    runs = _results("paper_2d")
    for seed, (opt, _, _) in runs["seeds"].items():
        exploit = opt.thetas[runs["n_explore"] :, 0]
        for line in problems.PAPER_2D_OPTIMAL_THETA1:
            share = float(np.mean(np.abs(exploit - line) < 5.0))
            # uniform sampling puts 10% of the trials in such a band
            assert share > 0.1, f"seed {seed}: only {share:.2%} of the trials near theta1 = {line}"
