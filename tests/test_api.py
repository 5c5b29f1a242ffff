"""The Python API of rlpf.RLPF: shapes, counters, properties, options and their effects."""

from __future__ import annotations

import itertools
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
from numpy.typing import NDArray

import rlpf

Drive = Callable[..., NDArray[np.float64]]

UNIT2 = [[0.0, 1.0], [0.0, 1.0]]
BOX3 = [[-1.0, 2.0], [10.0, 10.5], [-300.0, -100.0]]


def _inside(x: NDArray[np.float64], bounds: Any) -> bool:
    b = np.asarray(bounds, dtype=np.float64)
    x = np.atleast_2d(x)
    return bool(np.all(np.isfinite(x)) and np.all(x >= b[:, 0]) and np.all(x <= b[:, 1]))


# ------------------------------------------------------------------ shapes and properties


def test_ask_shapes_and_dtypes() -> None:
    opt = rlpf.RLPF(BOX3, seed=0)
    theta = opt.ask()
    assert isinstance(theta, np.ndarray)
    assert theta.shape == (3,)
    assert theta.dtype == np.float64
    assert _inside(theta, BOX3)
    thetas = opt.ask(64)
    assert isinstance(thetas, np.ndarray)
    assert thetas.shape == (64, 3)
    assert thetas.dtype == np.float64
    assert _inside(thetas, BOX3)
    assert opt.ask(1).shape == (1, 3)


def test_dim_and_bounds() -> None:
    opt = rlpf.RLPF(BOX3, seed=0)
    assert opt.dim == 3
    b = opt.bounds
    assert isinstance(b, np.ndarray)
    assert b.dtype == np.float64
    assert b.shape == (3, 2)
    np.testing.assert_array_equal(b, np.asarray(BOX3))
    # bounds given as tuples, ints or a float32 array are accepted
    assert rlpf.RLPF(((0, 1),), seed=0).dim == 1
    np.testing.assert_array_equal(
        rlpf.RLPF(np.array([[0, 2]], dtype=np.float32), seed=0).bounds, [[0.0, 2.0]]
    )


def test_counters_and_best_before_and_after_tells() -> None:
    opt = rlpf.RLPF(UNIT2, seed=1)
    assert len(opt) == 0
    assert opt.trials == 0
    assert opt.best is None
    assert opt.thetas.shape == (0, 2)
    assert opt.rewards.shape == (0,)
    theta = opt.ask()
    assert opt.trials == 1
    assert len(opt) == 0
    assert opt.best is None
    opt.tell(theta, 3.0)
    assert opt.trials == 1  # tell does not count as a trial
    assert len(opt) == 1
    thetas = opt.ask(5)
    assert opt.trials == 6
    assert len(opt) == 1
    opt.tell(thetas, np.arange(5.0))
    assert opt.trials == 6
    assert len(opt) == 6
    opt.ask()
    assert opt.trials == 7


def test_thetas_and_rewards_in_tell_order() -> None:
    opt = rlpf.RLPF(UNIT2, seed=2)
    a, b, c = opt.ask(), opt.ask(), opt.ask()
    opt.tell(c, 3.0)
    opt.tell(a, 1.0)
    batch = opt.ask(4)
    opt.tell(batch, [10.0, 11.0, 12.0, 13.0])
    opt.tell(b, 2.0)
    np.testing.assert_array_equal(opt.thetas, np.vstack([c, a, batch, b]))
    np.testing.assert_array_equal(opt.rewards, [3.0, 1.0, 10.0, 11.0, 12.0, 13.0, 2.0])
    assert opt.thetas.dtype == np.float64
    assert opt.rewards.dtype == np.float64


def test_tell_accepts_array_likes_and_unasked_thetas() -> None:
    opt = rlpf.RLPF(UNIT2, seed=3)
    opt.tell([0.25, 0.75], 1)  # list theta, int reward, never asked
    opt.tell((0.5, 0.5), np.float64(2.0))
    opt.tell(np.array([0.1, 0.2], dtype=np.float32), np.float32(1.5))
    opt.tell([[0.0, 0.0], [1.0, 1.0]], (4.0, 5.0))  # the bounds themselves are inside
    opt.tell(np.array([[0.3, 0.3]]), np.array([0.5]))
    assert len(opt) == 6
    np.testing.assert_array_equal(
        opt.thetas,
        [[0.25, 0.75], [0.5, 0.5], [np.float32(0.1), np.float32(0.2)], [0, 0], [1, 1], [0.3, 0.3]],
    )
    np.testing.assert_array_equal(opt.rewards, [1.0, 2.0, 1.5, 4.0, 5.0, 0.5])


def test_returned_arrays_are_copies() -> None:
    opt = rlpf.RLPF(UNIT2, seed=4)
    theta = opt.ask()
    given = theta.copy()
    opt.tell(theta, 1.0)
    theta[:] = 0.123  # the caller's array changes after the tell
    np.testing.assert_array_equal(opt.thetas, [given])
    ts, rs, bs = opt.thetas, opt.rewards, opt.bounds
    ts[:] = -7.0
    rs[:] = -7.0
    bs[:] = -7.0
    best = opt.best
    assert best is not None
    best[0][:] = -7.0
    np.testing.assert_array_equal(opt.thetas, [given])
    np.testing.assert_array_equal(opt.rewards, [1.0])
    np.testing.assert_array_equal(opt.bounds, UNIT2)
    best = opt.best
    assert best is not None
    np.testing.assert_array_equal(best[0], given)


def test_best_is_best_ever_told() -> None:
    opt = rlpf.RLPF(UNIT2, seed=5)
    rng = np.random.default_rng(0)
    top = -np.inf
    top_theta = None
    for _ in range(30):
        thetas = opt.ask(3)
        rewards = rng.normal(size=3)
        opt.tell(thetas, rewards)
        i = int(np.argmax(rewards))
        if rewards[i] > top:
            top, top_theta = rewards[i], thetas[i].copy()
        best = opt.best
        assert best is not None
        theta, reward = best
        assert isinstance(reward, float)
        assert isinstance(theta, np.ndarray)
        assert theta.shape == (2,)
        assert reward == top
        np.testing.assert_array_equal(theta, top_theta)


# ------------------------------------------------------------------ maximize=False


def _cost(t: NDArray[np.float64]) -> Any:
    c = np.sum((np.asarray(t) - 0.3) ** 2, axis=-1)
    return float(c) if np.ndim(c) == 0 else c


def test_minimize_reports_costs_and_min_best() -> None:
    opt = rlpf.RLPF(UNIT2, seed=6, maximize=False)
    thetas = opt.ask(20)
    costs = _cost(thetas)
    opt.tell(thetas, costs)
    np.testing.assert_array_equal(opt.rewards, costs)
    best = opt.best
    assert best is not None
    assert best[1] == costs.min()
    np.testing.assert_array_equal(best[0], thetas[int(np.argmin(costs))])


def test_minimize_equals_maximizing_negated_cost() -> None:
    a = rlpf.RLPF(UNIT2, seed=7, n_explore=10, maximize=False)
    b = rlpf.RLPF(UNIT2, seed=7, n_explore=10)
    for _ in range(60):
        ta, tb = a.ask(), b.ask()
        np.testing.assert_array_equal(ta, tb)
        a.tell(ta, _cost(ta))
        b.tell(tb, -_cost(tb))
    np.testing.assert_array_equal(a.rewards, -b.rewards)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_minimize_finds_low_cost(seed: int) -> None:
    opt = rlpf.RLPF(UNIT2, seed=seed, n_explore=30, maximize=False)
    for _ in range(300):
        t = opt.ask()
        opt.tell(t, _cost(t))
    best = opt.best
    assert best is not None
    assert best[1] < 1e-2
    # uniform sampling on the unit square: E[cost] = 2 * (1/12 + 0.2**2) ~ 0.2467
    assert opt.rewards[-100:].mean() < 0.16


# ------------------------------------------------------------------ asks stay inside the box

BOXES = [
    [[0.0, 1.0], [0.0, 1.0]],
    [[1e6, 1e6 + 1e-6]],
    [[0.0, 1e-12], [-1e-300, 1e-300]],
    [[-1e100, 1e100]],
    [[0.0, 1e-9], [-1e100, 1e100], [5.0, 6.0]],
]


def _edge_reward(t: NDArray[np.float64], bounds: NDArray[np.float64]) -> Any:
    """Largest in the upper corner: pushes the particles against the boundary."""
    u = (np.asarray(t) - bounds[:, 0]) / (bounds[:, 1] - bounds[:, 0])
    r = 1.0 + np.sum(u, axis=-1)
    return float(r) if np.ndim(r) == 0 else r


@pytest.mark.parametrize(
    ("boundary", "variant", "noise"),
    list(
        itertools.product(["clip", "reflect", "resample"], ["sis", "sir"], ["gaussian", "uniform"])
    ),
)
@pytest.mark.parametrize("box", range(len(BOXES)))
def test_asks_inside_bounds(boundary: str, variant: str, noise: str, box: int) -> None:
    bounds = np.asarray(BOXES[box])
    width = bounds[:, 1] - bounds[:, 0]
    extra: dict[str, Any] = {"capacity": 20} if variant == "sir" else {}
    for eps0 in (None, 2.0 * width):  # library default, then noise larger than the box
        kw = dict(extra) if eps0 is None else {**extra, "eps0": eps0}
        opt = rlpf.RLPF(
            bounds,
            seed=box,
            n_explore=5,
            p_explore=0.05,
            boundary=boundary,
            variant=variant,
            noise=noise,
            **kw,
        )
        for step in range(60):
            if step % 3 == 0:
                ts = opt.ask(8)
                assert ts.shape == (8, len(bounds))
                assert _inside(ts, bounds), (ts, bounds)
                opt.tell(ts, _edge_reward(ts, bounds))
            else:
                t = opt.ask()
                assert _inside(t, bounds), (t, bounds)
                opt.tell(t, _edge_reward(t, bounds))
        assert _inside(opt.thetas, bounds)


# ------------------------------------------------------------------ callables


def test_callable_p_explore_one_is_global_random_sampling() -> None:
    calls: list[Any] = []

    def always(n: int) -> float:
        calls.append(n)
        return 1.0

    opt = rlpf.RLPF([[0.0, 1.0]], seed=8, n_explore=0, p_explore=always, eps0=0.001)
    # a single, sharp peak: exploitation would put nearly every ask next to it
    opt.tell([0.5], 1000.0)
    opt.tell([0.9], 1.0)
    asks = opt.ask(2000)[:, 0]
    assert calls
    assert all(isinstance(n, int) for n in calls)
    assert calls == sorted(calls)
    assert 1 <= min(calls) and max(calls) <= opt.trials
    hist, _ = np.histogram(asks, bins=10, range=(0.0, 1.0))
    frac = hist / asks.size
    assert np.all(frac > 0.07), frac
    assert np.all(frac < 0.13), frac


@pytest.mark.parametrize("p_explore", [0.0, lambda n: 0.0])
def test_no_exploration_samples_around_particles(p_explore: Any) -> None:
    opt = rlpf.RLPF([[0.0, 1.0]], seed=9, n_explore=0, p_explore=p_explore, eps0=0.01, decay=1.0)
    opt.tell([0.5], 1.0)
    asks = opt.ask(200)[:, 0]
    assert np.all(np.abs(asks - 0.5) < 0.08), asks
    assert np.std(asks) > 0.001  # noise is added
    # a second particle far away: asks now come from around both
    opt.tell([0.1], 1.0)
    asks = opt.ask(400)[:, 0]
    near_a = np.abs(asks - 0.5) < 0.08
    near_b = np.abs(asks - 0.1) < 0.08
    assert np.all(near_a | near_b)
    assert near_a.sum() > 50
    assert near_b.sum() > 50


def test_initial_phase_explores_uniformly() -> None:
    opt = rlpf.RLPF([[0.0, 1.0]], seed=10, n_explore=1000, p_explore=0.0, eps0=1e-3)
    opt.tell([0.5], 1000.0)
    asks = opt.ask(999)[:, 0]
    hist, _ = np.histogram(asks, bins=5, range=(0.0, 1.0))
    assert np.all(hist / asks.size > 0.15), hist


def test_noise_decays() -> None:
    opt = rlpf.RLPF([[0.0, 1.0]], seed=11, n_explore=0, p_explore=0.0, eps0=0.05, decay=0.99)
    opt.tell([0.5], 1.0)
    early = opt.ask(50)[:, 0]
    opt.ask(400)
    late = opt.ask(50)[:, 0]  # eps ~ 0.05 * 0.99**450 ~ 5e-4
    assert np.std(late - 0.5) < 0.2 * np.std(early - 0.5)
    assert np.all(np.abs(late - 0.5) < 0.01)


def test_callable_transform_is_used() -> None:
    seen: list[float] = []

    def g(r: Any) -> Any:
        seen.append(r)
        return np.exp(r)

    opt = rlpf.RLPF([[0.0, 1.0]], seed=12, n_explore=3, p_explore=0.0, transform=g)
    for _ in range(20):
        t = opt.ask()
        opt.tell(t, float(-((t[0] - 0.3) ** 2)))
    assert seen
    assert len(opt) == 20


def test_constant_callable_transform_weights_particles_equally() -> None:
    # g = const: selection uniform over the particles, whatever the rewards
    opt = rlpf.RLPF(
        [[0.0, 1.0]],
        seed=13,
        n_explore=0,
        p_explore=0.0,
        eps0=1e-3,
        decay=1.0,
        transform=lambda r: 1.0,
    )
    opt.tell([0.2], 1e6)
    opt.tell([0.8], -1e6)
    asks = opt.ask(1000)[:, 0]
    near_low = np.abs(asks - 0.2) < 0.02
    near_high = np.abs(asks - 0.8) < 0.02
    assert np.all(near_low | near_high)
    assert 400 < near_low.sum() < 600


def test_default_transform_prefers_high_rewards() -> None:
    opt = rlpf.RLPF([[0.0, 1.0]], seed=14, n_explore=0, p_explore=0.0, eps0=1e-3, decay=1.0)
    opt.tell([0.2], 10.0)
    opt.tell([0.8], 0.0)
    asks = opt.ask(1000)[:, 0]
    assert (np.abs(asks - 0.2) < 0.02).sum() > 700


# ------------------------------------------------------------------ options that must all work


@pytest.mark.parametrize(
    "options",
    [
        {"transform": "identity"},
        {"transform": "shift"},
        {"transform": "power"},
        {"transform": "power", "power": 3.5},
        {"transform": "exp"},
        {"transform": "exp", "beta": 0.5},
        {"transform": "exp", "beta": 20.0, "relative_beta": False},
        {"transform": "exp", "relative_beta": True},
        {"noise": "uniform"},
        {"boundary": "clip"},
        {"boundary": "reflect"},
        {"boundary": "resample"},
        {"eps0": 0.05},
        {"eps0": [0.05, 0.2]},
        {"eps0": np.array([0.05, 0.2])},
        {"decay": 1.0},
        {"decay": 0.9},
        {"p_explore": 0.0},
        {"p_explore": 1.0},
        {"p_explore": lambda n: 1.0 / n},
        {"n_explore": 0},
        {"variant": "sis"},
        {"variant": "sir"},
        {"variant": "sir", "ess_threshold": 1.0},
        {"variant": "sir", "ess_threshold": 0.01},
        {"seed": None},
        {"seed": 2**63},
        {"maximize": True},
    ],
    ids=repr,
)
def test_options_run(options: dict[str, Any], drive: Drive) -> None:
    kw: dict[str, Any] = {"seed": 15, **options}
    opt = rlpf.RLPF(UNIT2, **kw)
    asks = np.vstack([drive(opt, 40), drive(opt, 5, batch=6)])
    assert asks.shape == (70, 2)
    assert _inside(asks, UNIT2)
    assert opt.trials == 70
    if kw.get("variant", "sis") == "sis":
        assert len(opt) == 70
    else:
        assert 1 <= len(opt) <= 70
    best = opt.best
    assert best is not None
    assert best[1] <= 10.0


def test_seed_none_uses_fresh_entropy() -> None:
    a = rlpf.RLPF(UNIT2, seed=None).ask(4)
    b = rlpf.RLPF(UNIT2, seed=None).ask(4)
    assert not np.array_equal(a, b)
    c = rlpf.RLPF(UNIT2).ask(4)  # seed omitted
    assert not np.array_equal(a, c)


def test_different_seeds_differ() -> None:
    asks = [rlpf.RLPF(UNIT2, seed=s).ask(4) for s in range(5)]
    for i, j in itertools.combinations(range(5), 2):
        assert not np.array_equal(asks[i], asks[j])


# ------------------------------------------------------------------ SIR with a capacity


@pytest.mark.parametrize("resampling", ["multinomial", "stratified", "systematic", "residual"])
def test_sir_capacity_and_resampling_schemes(resampling: str) -> None:
    capacity = 16
    opt = rlpf.RLPF(
        UNIT2, seed=16, n_explore=30, variant="sir", capacity=capacity, resampling=resampling
    )
    top = -np.inf
    rewards_seen: list[float] = []
    for step in range(300):
        if step % 10 == 9:
            ts = opt.ask(7)
            rs = -np.sum((ts - 0.3) ** 2, axis=1)
            opt.tell(ts, rs)
            rewards_seen.extend(rs.tolist())
            top = max(top, float(rs.max()))
        else:
            t = opt.ask()
            r = float(-np.sum((t - 0.3) ** 2))
            opt.tell(t, r)
            rewards_seen.append(r)
            top = max(top, r)
        assert 1 <= len(opt) <= capacity
        assert opt.thetas.shape == (len(opt), 2)
        assert opt.rewards.shape == (len(opt),)
        best = opt.best
        assert best is not None
        assert best[1] == top  # the best ever told, even if resampled away
    assert _inside(opt.thetas, UNIT2)
    # the search works: late trials are much better than uniform sampling (~ -0.2467)
    assert np.mean(rewards_seen[-100:]) > -0.1


def test_sir_without_capacity_runs(drive: Drive) -> None:
    opt = rlpf.RLPF(UNIT2, seed=17, variant="sir")
    drive(opt, 100)
    assert 1 <= len(opt) <= 100
    assert opt.trials == 100


def test_told_and_maximize() -> None:
    opt = rlpf.RLPF([(0.0, 1.0)], seed=0, maximize=False)
    assert opt.told == 0 and opt.maximize is False
    theta = opt.ask()
    opt.tell(theta, 1.0)
    opt.tell(np.array([[0.5], [0.25]]), np.array([2.0, 3.0]))
    assert (opt.told, opt.trials) == (3, 1)
    assert rlpf.RLPF([(0.0, 1.0)]).maximize is True


# ------------------------------------------------------------------ history of the asks


def _every_seventh(n: int) -> float:
    # P_explore is 1 on every 7th trial and 0 otherwise, so the explorations are known.
    return 1.0 if n % 7 == 0 else 0.0


def _history_run(search: str, variant: str, trials: int, batch: int) -> rlpf.RLPF:
    opt = rlpf.RLPF(UNIT2, seed=4, search=search, variant=variant, p_explore=_every_seventh)
    opt.tell([0.5, 0.5], 0.0)  # something to exploit from the first ask
    while opt.trials < trials:
        thetas = opt.ask(batch)
        opt.tell(thetas, -np.sum((thetas - 0.3) ** 2, axis=1))
    return opt


@pytest.mark.parametrize(
    ("search", "variant", "trials", "batch"),
    [
        ("lineages", "sis", 60, 1),
        ("lineages", "sis", 1000, 10),
        ("particles", "sir", 3000, 7),
        ("particles", "sis", 64 * 1024 + 3, 1),
    ],
)
def test_history_counts_every_ask_in_at_most_64_bins(
    search: str, variant: str, trials: int, batch: int
) -> None:
    opt = _history_run(search, variant, trials, batch)
    h = opt.history
    n, w = opt.trials, h["width"]
    assert n >= trials and w & (w - 1) == 0 and len(h["asked"]) <= 64
    assert w == 1 or -(-n // (w // 2)) > 64, "the smallest width that fits"
    # bin i covers trials i·w + 1 … min((i + 1)·w, n); the 7th, 14th, … explored
    first = np.arange(len(h["asked"])) * w + 1
    last = np.minimum(first + w - 1, n)
    np.testing.assert_array_equal(h["asked"], last - first + 1)
    np.testing.assert_array_equal(h["explored"], last // 7 - (first - 1) // 7)
    assert h["asked"].dtype == h["explored"].dtype == np.int64
    sigma = h["sigma"]
    if search == "lineages":
        # a bin has a σ (a fraction of the width) only if not all its asks explored,
        # and all such bins have one but those whose other asks were all probes of
        # founders (a hill-valley test draws from no lineage), which are few
        drew = h["explored"] < h["asked"]
        assert not np.any((sigma > 0) & ~drew)
        assert np.sum(drew & (sigma == 0)) <= 0.1 * np.sum(drew)
        assert np.all(sigma <= 1)
    else:
        assert np.all(sigma == 0)
    back = rlpf.RLPF.from_bytes(opt.to_bytes(), p_explore=_every_seventh)
    for key in ("asked", "explored", "sigma"):
        np.testing.assert_array_equal(back.history[key], h[key])


def test_history_of_a_fresh_optimiser_is_empty() -> None:
    h = rlpf.RLPF(UNIT2).history
    assert h["width"] == 1 and len(h["asked"]) == len(h["explored"]) == len(h["sigma"]) == 0
