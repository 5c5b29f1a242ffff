"""GRS and PoWER: the ask/tell contract, GRS = RLPF with P_explore ≡ 1, PoWER's update."""

from __future__ import annotations

import math
from collections.abc import Callable
from contextlib import AbstractContextManager
from typing import Any

import numpy as np
import pytest
from numpy.typing import NDArray

import rlpf
from rlpf.baselines import GRS, PoWER

RaisesNamed = Callable[..., AbstractContextManager[pytest.ExceptionInfo[ValueError]]]

BOX2 = [[-1.0, 2.0], [10.0, 10.5]]
NAN = math.nan
INF = math.inf


def _loop(opt: Any, steps: int) -> NDArray[np.float64]:
    """``steps`` single ask/tell rounds with the reward sum(θ); returns the asks."""
    asked = []
    for _ in range(steps):
        theta = opt.ask()
        opt.tell(theta, float(np.sum(theta)))
        asked.append(theta)
    return np.array(asked)


# ------------------------------------------------------------------ the shared contract


@pytest.mark.parametrize("cls", [GRS, PoWER])
def test_ask_tell_contract(cls: Any) -> None:
    opt = cls(BOX2, seed=0)
    assert opt.dim == 2
    np.testing.assert_array_equal(opt.bounds, BOX2)
    assert len(opt) == 0 and opt.trials == 0 and opt.best is None
    assert opt.thetas.shape == (0, 2) and opt.rewards.shape == (0,)
    theta = opt.ask()
    assert theta.shape == (2,) and theta.dtype == np.float64
    opt.tell(theta, 3.0)
    assert len(opt) == 1 and opt.trials == 1
    thetas = opt.ask(5)
    assert thetas.shape == (5, 2) and opt.trials == 6
    opt.tell(thetas, np.arange(5.0))
    assert len(opt) == 6
    np.testing.assert_array_equal(opt.thetas[0], theta)
    np.testing.assert_array_equal(opt.rewards, [3.0, 0.0, 1.0, 2.0, 3.0, 4.0])
    best = opt.best
    assert best is not None
    np.testing.assert_array_equal(best[0], thetas[4])
    assert best[1] == 4.0
    # Copies, not views
    opt.thetas[:] = 0.0
    assert opt.thetas[0, 1] != 0.0


@pytest.mark.parametrize("cls", [GRS, PoWER])
def test_asks_stay_inside_the_bounds(cls: Any) -> None:
    extra = {"sigma0": 50.0} if cls is PoWER else {}  # a huge σ0 exercises the reflection
    opt = cls(BOX2, seed=1, **extra)
    asked = _loop(opt, 500)
    b = np.asarray(BOX2)
    assert np.all(asked >= b[:, 0]) and np.all(asked <= b[:, 1])


@pytest.mark.parametrize("cls", [GRS, PoWER])
def test_same_seed_same_numbers(cls: Any) -> None:
    a, b, c = cls(BOX2, seed=7), cls(BOX2, seed=7), cls(BOX2, seed=8)
    np.testing.assert_array_equal(_loop(a, 300), _loop(b, 300))
    assert not np.array_equal(a.thetas, _loop(c, 300))


@pytest.mark.parametrize("cls", [GRS, PoWER])
def test_seed_none_draws_one_and_reads_it_back(cls: Any) -> None:
    opt = cls(BOX2)
    assert isinstance(opt.seed, int) and opt.seed >= 0
    again = cls(BOX2, seed=opt.seed)
    np.testing.assert_array_equal(_loop(opt, 50), _loop(again, 50))


def test_grs_batches_do_not_change_the_sequence() -> None:
    single, batched = GRS(BOX2, seed=3), GRS(BOX2, seed=3)
    one_by_one = np.array([single.ask() for _ in range(700)])
    in_batches = np.concatenate([batched.ask(5), batched.ask(600), batched.ask(95)])
    np.testing.assert_array_equal(one_by_one, in_batches)


# ------------------------------------------------------------------ GRS is RLPF with P_explore ≡ 1


def _ks_two_sample(a: NDArray[np.float64], b: NDArray[np.float64]) -> float:
    a, b = np.sort(a), np.sort(b)
    points = np.concatenate([a, b])
    fa = np.searchsorted(a, points, side="right") / a.size
    fb = np.searchsorted(b, points, side="right") / b.size
    return float(np.abs(fa - fb).max())


def _ks_uniform(x: NDArray[np.float64], low: float, high: float) -> float:
    u = np.sort((x - low) / (high - low))
    i = np.arange(1, u.size + 1)
    return float(max((i / u.size - u).max(), (u - (i - 1) / u.size).max()))


def _chi2_grid(x: NDArray[np.float64], bounds: NDArray[np.float64], bins: int) -> float:
    """Pearson's χ² of the joint histogram on bins × bins cells against uniform."""
    counts, _, _ = np.histogram2d(x[:, 0], x[:, 1], bins=bins, range=bounds.tolist())
    expected = x.shape[0] / bins**2
    return float(((counts - expected) ** 2 / expected).sum())


N_KS = 4000
# Kolmogorov–Smirnov critical values at α = 0.001: c·sqrt(2/n) two-sample, c/sqrt(n) one-sample.
KS2_CRIT = 1.949 * math.sqrt(2.0 / N_KS)  # 0.0436
KS1_CRIT = 1.949 / math.sqrt(N_KS)  # 0.0308
CHI2_CRIT_63 = 103.4  # χ²(63 dof) at α = 0.001


def test_grs_draws_from_the_same_distribution_as_rlpf_with_p_explore_one() -> None:
    """Algorithm 1 with P_explore(n) ≡ 1 reduces to GRS (Section 5): same distribution, U(Θ).

    Seeds 0-9 all pass with room: the largest two-sample statistic was 0.028
    (limit 0.044), one-sample 0.021 (limit 0.031).
    """
    b = np.asarray(BOX2)
    grs = _loop(GRS(b, seed=0), N_KS)
    explore = _loop(rlpf.RLPF(b, seed=0, n_explore=0, p_explore=1.0), N_KS)
    for k in range(2):
        assert _ks_two_sample(grs[:, k], explore[:, k]) < KS2_CRIT
        for sample in (grs, explore):
            assert _ks_uniform(sample[:, k], *b[k]) < KS1_CRIT
    for sample in (grs, explore):
        assert _chi2_grid(sample, b, 8) < CHI2_CRIT_63  # uniform jointly, not only per dimension


def test_the_distribution_test_detects_exploitation() -> None:
    """The check above has power: RLPF with its default P_explore does not draw like GRS."""
    b = np.asarray(BOX2)
    grs = _loop(GRS(b, seed=0), N_KS)
    exploit = _loop(rlpf.RLPF(b, seed=0, n_explore=20), N_KS)
    assert max(_ks_two_sample(grs[:, k], exploit[:, k]) for k in range(2)) > 5 * KS2_CRIT


# ------------------------------------------------------------------ PoWER's update, by hand


def _power_1d(**kw: Any) -> PoWER:
    options: dict[str, Any] = {
        "seed": 0,
        "initial_policy": [5.0],
        "sigma0": 1.0,
        "n_best": 2,
        "n_best_variance": 3,
        "trials_per_restart": None,
    }
    options.update(kw)
    return PoWER([[0.0, 10.0]], **options)


def test_power_update_matches_a_hand_computed_example() -> None:
    """θ ← θ + Σ_best q_j (θ_j − θ) / Σ_best q_j, σ² ← Σ q_j (θ_j − θ)² / Σ q_j, clipped.

    With the mean starting at 5, σ0 = 1, the best 2 rollouts for the mean and
    the best 3 for the variance:

    1. tell (5, R=2): θ = 5 + 2·0/2 = 5; no variance update after one rollout.
    2. tell (7, R=6): best two {7: 6, 5: 2}: θ = 5 + (6·2 + 2·0)/8 = 6.5;
       σ² = (6·2² + 2·0²)/8 = 3 (inside [0.1, 10]).
    3. tell (4, R=4): best two {7: 6, 4: 4}: θ = 6.5 + (6·0.5 + 4·(−2.5))/10 = 5.8;
       σ² = (6·0.5² + 4·2.5² + 2·1.5²)/12 = 31/12.
    """
    opt = _power_1d()
    expected = [(5.0, 1.0), (6.5, 3.0), (5.8, 31.0 / 12.0)]
    for (theta, reward), (mean, var) in zip([(5.0, 2.0), (7.0, 6.0), (4.0, 4.0)], expected):
        opt.tell([theta], reward)
        assert opt.mean[0] == pytest.approx(mean, rel=1e-12)
        assert opt.variance[0] == pytest.approx(var, rel=1e-12)


def test_power_shifts_negative_rewards_and_clips_the_variance() -> None:
    """q_j = R_j − min(0, min R): rewards −1 and 3 weigh 0 and 4.

    1. tell (5, R=−1): the only weight is 0, so nothing changes; shift = 1.
    2. tell (9, R=3): θ = 5 + (4·4 + 0)/4 = 9; σ² = (4·16)/4 = 16, clipped to 10·σ0² = 10.
    """
    opt = _power_1d()
    opt.tell([5.0], -1.0)
    assert opt.mean[0] == 5.0 and opt.variance[0] == 1.0
    assert opt.shift == 1.0
    opt.tell([9.0], 3.0)
    assert opt.mean[0] == pytest.approx(9.0)
    assert opt.variance[0] == pytest.approx(10.0)
    # ... and the lower clip: rollouts at the mean give σ² = 0, clipped to 0.1·σ0².
    low = _power_1d()
    low.tell([5.0], 1.0)
    low.tell([5.0], 1.0)
    assert low.variance[0] == pytest.approx(0.1)


def test_power_batch_tell_equals_sequential_tells() -> None:
    a, b = _power_1d(n_best=3), _power_1d(n_best=3)
    thetas = np.array([[5.0], [7.0], [4.0], [8.5], [6.0]])
    rewards = np.array([2.0, 6.0, 4.0, 1.0, 6.0])
    for t, r in zip(thetas, rewards):
        a.tell(t, float(r))
    b.tell(thetas, rewards)
    np.testing.assert_array_equal(a.mean, b.mean)
    np.testing.assert_array_equal(a.variance, b.variance)


def test_power_restarts_from_random_initial_policies() -> None:
    """25 restarts × 80 trials (Figure 4): each restart's first rollout is its initial policy."""
    b = np.asarray([[-50.0, 50.0], [-50.0, 50.0]])
    opt = PoWER(b, seed=4)
    firsts = []
    for n in range(2000):
        theta = opt.ask()
        if n % 80 == 0:
            firsts.append(theta)
            np.testing.assert_array_equal(theta, opt.initial_policies[-1])
            np.testing.assert_array_equal(opt.variance, opt.sigma0**2)  # reset on restart
        opt.tell(theta, float(1000.0 - min(abs(theta[0] + 25), abs(theta[0] - 25)) ** 2))
    initial = opt.initial_policies
    assert initial.shape == (25, 2)  # the 26th is not drawn before a trial needs it
    assert opt.restart == 24
    np.testing.assert_array_equal(initial, np.array(firsts))
    assert np.all(initial >= b[:, 0]) and np.all(initial <= b[:, 1])
    assert len(np.unique(initial[:, 0])) == 25


def test_power_converges_on_a_smooth_problem() -> None:
    """Without restarts PoWER climbs a concave reward to near its maximum (seeds 0-9 all do)."""
    opt = PoWER([[-10.0, 10.0], [-10.0, 10.0]], seed=0, trials_per_restart=None)
    for _ in range(300):
        theta = opt.ask()
        opt.tell(theta, float(np.exp(-np.sum((theta - np.array([3.0, -2.0])) ** 2) / 50.0)))
    assert np.linalg.norm(opt.mean - [3.0, -2.0]) < 0.5  # at most 0.12 over seeds 0-9


# ------------------------------------------------------------------ bad input


@pytest.mark.parametrize("cls", [GRS, PoWER])
@pytest.mark.parametrize(
    ("bounds", "value"),
    [([[1.0, 1.0]], 1.0), ([[2.0, 1.0]], 2.0), ([[0.0, NAN]], NAN), ([[-INF, 0.0]], -INF)],
)
def test_bad_bounds_values(cls: Any, bounds: Any, value: float, raises_named: RaisesNamed) -> None:
    with raises_named("bounds", value):
        cls(bounds, seed=0)


@pytest.mark.parametrize("cls", [GRS, PoWER])
@pytest.mark.parametrize("bounds", [[], [0.0, 1.0], [[0.0, 1.0, 2.0]], 5.0, "ab"], ids=repr)
def test_bad_bounds_shapes(cls: Any, bounds: Any, raises_named: RaisesNamed) -> None:
    with raises_named("bounds"):
        cls(bounds, seed=0)


@pytest.mark.parametrize("cls", [GRS, PoWER])
@pytest.mark.parametrize("seed", [-1, 1.5, True, "0"])
def test_bad_seed(cls: Any, seed: Any, raises_named: RaisesNamed) -> None:
    with raises_named("seed", seed):
        cls(BOX2, seed=seed)


@pytest.mark.parametrize(
    ("name", "value"),
    [
        ("sigma0", 0.0),
        ("sigma0", -1.0),
        ("sigma0", NAN),
        ("sigma0", INF),
        ("n_best", 0),
        ("n_best", 2.5),
        ("n_best_variance", 0),
        ("trials_per_restart", 0),
        ("trials_per_restart", -80),
    ],
)
def test_bad_power_options(name: str, value: Any, raises_named: RaisesNamed) -> None:
    with raises_named(name, value):
        PoWER(BOX2, seed=0, **{name: value})


@pytest.mark.parametrize("value", [[0.1, 0.2, 0.3], [[0.1, 0.1]], "x"], ids=repr)
def test_bad_sigma0_vectors(value: Any, raises_named: RaisesNamed) -> None:
    with raises_named("sigma0"):
        PoWER(BOX2, seed=0, sigma0=value)


@pytest.mark.parametrize("value", [(0.0, 1.0), (2.0, 1.0), (0.1, NAN), 0.5, "ab"], ids=repr)
def test_bad_variance_clip(value: Any, raises_named: RaisesNamed) -> None:
    with raises_named("variance_clip"):
        PoWER(BOX2, seed=0, variance_clip=value)


def test_bad_initial_policy(raises_named: RaisesNamed) -> None:
    with raises_named("theta", 3.0):
        PoWER(BOX2, seed=0, initial_policy=[3.0, 10.2])
    with raises_named("theta"):
        PoWER(BOX2, seed=0, initial_policy=[0.0])


@pytest.mark.parametrize("cls", [GRS, PoWER])
@pytest.mark.parametrize("n", [0, -1, 1.5])
def test_bad_ask_count(cls: Any, n: Any, raises_named: RaisesNamed) -> None:
    with raises_named("n", n):
        cls(BOX2, seed=0).ask(n)


def _snapshot(opt: Any) -> tuple[Any, ...]:
    extra = (opt.mean.tolist(), opt.variance.tolist()) if isinstance(opt, PoWER) else ()
    return (len(opt), opt.thetas.tolist(), opt.rewards.tolist(), *extra)


@pytest.mark.parametrize("cls", [GRS, PoWER])
@pytest.mark.parametrize(
    ("theta", "reward", "name", "value"),
    [
        ([0.5, 10.2], NAN, "reward", NAN),
        ([0.5, 10.2], INF, "reward", INF),
        ([2.5, 10.2], 1.0, "theta", 2.5),
        ([0.5, NAN], 1.0, "theta", NAN),
        ([0.5, 10.2, 1.0], 1.0, "theta", None),
        ([[0.5, 10.2], [0.1, 10.1]], 1.0, "theta|reward", None),
        # a batch with one bad row changes nothing
        ([[0.5, 10.2], [0.1, 11.0]], [1.0, 2.0], "theta", 11.0),
        ([[0.5, 10.2], [0.1, 10.1]], [1.0, NAN], "reward", NAN),
    ],
    ids=repr,
)
def test_bad_tells_change_nothing(
    cls: Any, theta: Any, reward: Any, name: str, value: Any, raises_named: RaisesNamed
) -> None:
    opt = cls(BOX2, seed=0)
    _loop(opt, 5)
    before = _snapshot(opt)
    with raises_named(name, *([] if value is None else [value])):
        opt.tell(theta, reward)
    assert _snapshot(opt) == before
