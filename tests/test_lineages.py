"""search="lineages" (the default): a CMA-ES per lineage, the best tip's sampled, BIPOP restarts.

Margins hold on every seed tried (0-9); the tests use five."""

from __future__ import annotations

import re
from typing import Any

import numpy as np
import pytest
from numpy.typing import NDArray

import rlpf

SEEDS = range(5)


def sphere(x: NDArray[np.float64]) -> NDArray[np.float64]:
    return np.sum((x - 1.3) ** 2, axis=-1)


def ellipsoid(x: NDArray[np.float64]) -> NDArray[np.float64]:
    d = x.shape[-1]
    return np.sum(10.0 ** (6.0 * np.arange(d) / (d - 1)) * (x - 1.3) ** 2, axis=-1)


def minimise(f: Any, d: int, trials: int, seed: int, **options: Any) -> rlpf.RLPF:
    opt = rlpf.RLPF([[-5.0, 5.0]] * d, seed=seed, search="lineages", maximize=False, **options)
    for _ in range(trials // 10):
        x = opt.ask(10)
        opt.tell(x, f(x))
    return opt


def trials_to_1e_8(f: Any, d: int, budget: int, seed: int, **options: Any) -> int:
    """Trials in batches of 10 until the best of f on [-5, 5]^d is below 1e-8; budget if never."""
    opt = rlpf.RLPF([[-5.0, 5.0]] * d, seed=seed, maximize=False, **options)
    for n in range(1, budget // 10 + 1):
        x = opt.ask(10)
        opt.tell(x, f(x))
        if opt.best[1] < 1e-8:
            return 10 * n
    return budget


@pytest.mark.parametrize("seed", SEEDS)
def test_the_sphere_to_1e_8(seed: int) -> None:
    opt = minimise(sphere, 5, 2000, seed)
    assert opt.best[1] < 1e-10


@pytest.mark.parametrize("seed", SEEDS)
def test_an_ill_conditioned_ellipsoid(seed: int) -> None:
    # cond 1e6: an isotropic step cannot make progress; a learned shape does.
    opt = minimise(ellipsoid, 5, 6000, seed)
    assert opt.best[1] < 1e-8
    paper = rlpf.RLPF.paper([[-5.0, 5.0]] * 5, seed=seed, maximize=False)
    for _ in range(600):
        x = paper.ask(10)
        paper.tell(x, ellipsoid(x))
    assert opt.best[1] < 1e-6 * paper.best[1]


def two_peaks(x: NDArray[np.float64]) -> NDArray[np.float64]:
    a = np.sum((x - np.array([-2.5, 1.0])) ** 2, axis=-1)
    b = np.sum((x - np.array([2.5, -1.0])) ** 2, axis=-1)
    return -np.minimum(a, b)


@pytest.mark.parametrize("seed", SEEDS)
def test_two_separated_optima_are_both_kept(seed: int) -> None:
    opt = rlpf.RLPF([[-5.0, 5.0]] * 2, seed=seed, search="lineages")
    for _ in range(300):
        x = opt.ask(10)
        opt.tell(x, two_peaks(x))
    found = opt.modes(min_reward=-1e-6, radius=1.0)
    centres = sorted(tuple(np.round(m.theta, 2)) for m in found)
    assert centres == [(-2.5, 1.0), (2.5, -1.0)]
    info = opt.lineages
    assert info is not None and info["retired"] >= 2


def assert_restores_exactly(a: rlpf.RLPF) -> None:
    """A copy restored from ``a``'s checkpoint asks what ``a`` asks, and ends in its state."""
    c = rlpf.RLPF.from_bytes(a.to_bytes())
    for _ in range(50):
        x, y = a.ask(4), c.ask(4)
        np.testing.assert_array_equal(x, y)
        a.tell(x, ellipsoid(x))
        c.tell(y, ellipsoid(y))
    assert a.to_bytes() == c.to_bytes()


def test_runs_are_reproducible_and_restore_exactly() -> None:
    a = minimise(ellipsoid, 3, 600, 7)
    b = minimise(ellipsoid, 3, 600, 7)
    assert a.to_bytes() == b.to_bytes()
    assert_restores_exactly(a)


@pytest.mark.parametrize("seed", SEEDS)
def test_a_diagonal_covariance_on_a_separable_ellipsoid(seed: int) -> None:
    # Its axes are the coordinates': the diagonal C's variances, learned (d + 2)/3 times as fast,
    # reach 1e-8 in about half the trials of the full C (at d = 10: 1890-2320 against 4080-4470,
    # a ratio of 0.45-0.56, on seeds 0-9; the margin asks for less than 0.7).
    def trials(**options: Any) -> int:
        return trials_to_1e_8(ellipsoid, 10, 10_000, seed, **options)

    diagonal, full = trials(covariance="diagonal"), trials()
    assert diagonal < 0.7 * full, (diagonal, full)


def test_a_diagonal_run_is_reproducible_and_restores_exactly() -> None:
    a = minimise(ellipsoid, 4, 600, 5, covariance="diagonal")
    b = minimise(ellipsoid, 4, 600, 5, covariance="diagonal")
    assert a.to_bytes() == b.to_bytes()
    # The same calls with the full C ask other points once its first run updates C.
    full = minimise(ellipsoid, 4, 600, 5)
    assert a.thetas.shape == full.thetas.shape
    assert not np.array_equal(a.thetas, full.thetas)
    assert_restores_exactly(a)


@pytest.mark.parametrize(
    ("options", "chosen"),
    [({"search": "particles"}, ""), ({"eps0": 0.1}, " (chosen by eps0)")],
)
def test_the_covariance_and_sigma0_belong_to_the_lineages(
    options: dict[str, Any], chosen: str
) -> None:
    for covariance in ("full", "diagonal"):
        refused = f"covariance='{covariance}' does nothing with search 'particles'{chosen}"
        with pytest.raises(ValueError, match=re.escape(refused)):
            rlpf.RLPF([[0.0, 1.0]], seed=0, covariance=covariance, **options)
    refused = f"sigma0=0.05 does nothing with search 'particles'{chosen}"
    with pytest.raises(ValueError, match=re.escape(refused)):
        rlpf.RLPF([[0.0, 1.0]], seed=0, sigma0=0.05, **options)
    with pytest.raises(ValueError, match="covariance must be one of 'full', 'diagonal', got 'sep'"):
        rlpf.RLPF([[0.0, 1.0]], seed=0, covariance="sep")


def test_told_points_never_asked_found_lineages() -> None:
    opt = rlpf.RLPF([[0.0, 1.0]] * 2, seed=0, search="lineages")
    opt.tell(np.array([[0.2, 0.2], [0.8, 0.8]]), np.array([1.0, 2.0]))
    info = opt.lineages
    assert info is not None
    # The best founder is the one exploitation samples: σ0 = 20% of the width, λ0 = 6 at d = 2.
    mean = info.pop("mean")
    assert info == {"founded": 2, "retired": 0, "sigma": 0.2, "population": 6, "reward": 2.0}
    np.testing.assert_array_equal(mean, [0.8, 0.8])  # the founder's tip, before it starts
    assert rlpf.RLPF([[0.0, 1.0]], seed=0, search="particles").lineages is None


@pytest.mark.parametrize("option", [{"noise_scale": "global"}, {"eps0": 0.1}, {"decay": 0.9}])
def test_noise_options_do_nothing_with_lineages(option: dict[str, Any]) -> None:
    name = next(iter(option))
    with pytest.raises(ValueError, match=f"{name} does nothing with search 'lineages'"):
        rlpf.RLPF([[0.0, 1.0]], seed=0, search="lineages", **option)


def test_the_paper_preset_is_the_paper_configuration() -> None:
    a = rlpf.RLPF.paper([[-50.0, 50.0]] * 2, seed=3, n_explore=40)
    b = rlpf.RLPF([[-50.0, 50.0]] * 2, seed=3, n_explore=40, noise_scale="global", sharing=False)
    for _ in range(200):
        x, y = a.ask(), b.ask()
        np.testing.assert_array_equal(x, y)
        r = float(-np.sum(x**2))
        a.tell(x, r)
        b.tell(y, r)
    assert a.to_bytes() == b.to_bytes()


def test_noisy_rewards_do_not_trap_the_search_on_a_lucky_draw() -> None:
    # Every reward carries noise of standard deviation 1, far above the cost of every θ
    # within 1 of the optimum. A search that kept a lucky draw as its parent would stop
    # there; the lineages rank whole generations, so the best draw's true cost stays
    # small (0.06-0.77 on seeds 0-9 after 3000 trials; the noise alone is 1).
    for seed in range(10):
        rng = np.random.default_rng(100 + seed)
        opt = rlpf.RLPF([[-5.0, 5.0]] * 5, seed=seed, maximize=False)
        for _ in range(300):
            x = opt.ask(10)
            opt.tell(x, sphere(x) + rng.standard_normal(10))
        assert opt.best is not None
        assert float(sphere(opt.best[0])) < 1.0, seed


@pytest.mark.parametrize("seed", SEEDS)
def test_an_optimum_in_a_corner(seed: int) -> None:
    # bbob's linear slope: optimal at a corner, where a converging run's draws
    # are in the box one time in 32, so that most children are reflected after
    # ten draws. Their steps are measured to the samples drawn, so the mean
    # settles on the corner: 1e-8 within 3400 trials on every seed tried (0-9),
    # where steps to the reflected θ left Δf at 2-5 after 5000.
    slope = np.array([1.0, -2.0, 3.0, -1.5, 0.5])

    def linear(x: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.sum(5.0 * np.abs(slope) - slope * x, axis=-1)

    opt = minimise(linear, 5, 4000, seed)
    assert opt.best[1] < 1e-8
    np.testing.assert_allclose(opt.best[0], 5.0 * np.sign(slope), atol=1e-8)


def vincent(x: NDArray[np.float64]) -> NDArray[np.float64]:
    return np.mean(np.sin(10.0 * np.log(x)), axis=-1)


@pytest.mark.parametrize("seed", SEEDS)
def test_small_basins_are_found_beside_large_ones(seed: int) -> None:
    # Vincent 2D (CEC 2013 F7): 36 equal optima whose basins differ 30-fold in
    # width, so uniform founders land mostly in the large ones. A founder is
    # started only if a valley separates it from the nearest mode found (the
    # hill-valley test), and a small run from it starts with a step a quarter
    # of its distance to the valley, inside its own basin: 32-36 optima on
    # every seed tried (0-9), where the test without that bound found 28-35
    # and restarting every founder 21-24.
    opt = rlpf.RLPF([[0.25, 10.0]] * 2, seed=seed)
    for _ in range(10_000):
        x = opt.ask(20)
        opt.tell(x, vincent(x))
    found = opt.modes(min_reward=1.0 - 1e-4)
    # 35-36 on every seed tried since a large run that ends at a mode found
    # shifts the restarts to the small regime's local searches; 30-36 before.
    assert len(found) >= 35
    peaks = np.exp((np.pi / 2 + 2 * np.pi * np.arange(-2, 4)) / 10)
    for m in found:  # each one of the 36
        assert np.min(np.abs(peaks - m.theta[:, None]), axis=1).max() < 1e-3


def shubert(x: NDArray[np.float64]) -> NDArray[np.float64]:
    j = np.arange(1.0, 6.0)
    return -np.prod(np.sum(j * np.cos((j + 1.0) * x[..., None] + j), axis=-1), axis=-1)


@pytest.mark.parametrize("seed", SEEDS)
def test_global_optima_among_many_local_ones(seed: int) -> None:
    # Shubert 2D (CEC 2013 F6): 18 global optima among 760 local ones, at the
    # CEC budget. Large runs keep converging to optima already found; each
    # that does shifts the restarts' trials towards the small regime, whose
    # short local searches find the rest: 16-18 on every seed tried, where
    # the even BIPOP split found 15-18.
    opt = rlpf.RLPF([[-10.0, 10.0]] * 2, seed=seed)
    for _ in range(10_000):
        x = opt.ask(20)
        opt.tell(x, shubert(x))
    best = 186.7309088310239
    found = opt.modes(min_reward=best - 1e-4)
    assert len(found) >= 16
    for m in found:
        assert shubert(m.theta) > best - 1e-4


def five_uneven_peak_trap(x: NDArray[np.float64]) -> NDArray[np.float64]:
    # CEC 2013 F1 on [0, 30]: two global optima of 200, at the bounds 0 and 30,
    # and local peaks of 160 at 5 and 22.5, and 140 at 12.5.
    x = x[..., 0]
    pieces = [
        (2.5, 80.0 * (2.5 - x)),
        (5.0, 64.0 * (x - 2.5)),
        (7.5, 64.0 * (7.5 - x)),
        (12.5, 28.0 * (x - 7.5)),
        (17.5, 28.0 * (17.5 - x)),
        (22.5, 32.0 * (x - 17.5)),
        (27.5, 32.0 * (27.5 - x)),
    ]
    return np.select([x < edge for edge, _ in pieces], [v for _, v in pieces], 80.0 * (x - 27.5))


@pytest.mark.parametrize("seed", range(40))
def test_both_optima_at_the_bounds_are_found(seed: int) -> None:
    # A run from a founder beside the optimum at 30 may converge to the local
    # peak at 22.5 while its tip stays beside 30. The mode it found is where
    # it converged: recorded at its tip, it marked the basin of 30 as found,
    # and the founders there were retired by their probes (one optimum of the
    # two missed on 5 of these 40 seeds; on none since).
    opt = rlpf.RLPF([[0.0, 30.0]], seed=seed)
    for _ in range(2500):
        x = opt.ask(20)
        opt.tell(x, five_uneven_peak_trap(x))
    found = opt.modes(min_reward=200.0 - 1e-4)
    assert sorted(round(float(m.theta[0])) for m in found) == [0, 30]


@pytest.mark.parametrize("batch", [1, 10])
def test_x0_is_the_first_trial_and_the_first_run_starts_there(batch: int) -> None:
    # Asked alone, x0 is the only founder; asked in a batch, the other draws are
    # founders too, and the first run still starts from x0.
    bounds = [[-1.0, 3.0], [0.0, 10.0]]
    x0 = [2.5, 1.0]
    for seed in SEEDS:
        opt = rlpf.RLPF(bounds, seed=seed, x0=x0, sigma0=0.01)
        first = opt.ask(batch)
        np.testing.assert_array_equal(first[0], x0)
        opt.tell(first, -np.sum(first**2, axis=1))
        children = opt.ask(5)
        lineages = opt.lineages
        assert lineages is not None
        np.testing.assert_array_equal(lineages["mean"], x0)
        assert lineages["sigma"] == 0.01
        # σ0 is a fraction of each width (4 and 10): the children lie within 5σ0.
        assert np.all(np.abs(children - x0) < 5 * 0.01 * np.array([4.0, 10.0]))
    # A restored copy of a fresh optimiser asks x0 first too, and so do the
    # caller's initial phase and the particle search.
    fresh = rlpf.RLPF(bounds, seed=3, x0=x0)
    others = [rlpf.RLPF.from_bytes(fresh.to_bytes()), rlpf.RLPF(bounds, seed=3, x0=x0, n_explore=5)]
    others.append(rlpf.RLPF(bounds, seed=3, x0=x0, search="particles"))
    for other in others:
        np.testing.assert_array_equal(other.ask(), x0)


@pytest.mark.parametrize("seed", SEEDS)
def test_a_start_near_the_optimum_with_a_small_sigma0_is_faster(seed: int) -> None:
    # A start the caller trusts (0.1 from the optimum in each coordinate) with
    # σ0 = 1% of the width: measured 540–610 trials to 1e-8 over seeds 0–5,
    # against 710–860 from the centre with the default σ0.
    warm = trials_to_1e_8(sphere, 5, 3000, seed, x0=[1.4] * 5, sigma0=0.01)
    assert warm < 0.85 * trials_to_1e_8(sphere, 5, 3000, seed)


def test_the_first_trial_is_the_centre_of_the_box() -> None:
    # The first run starts there, as CMA-ES practice starts its mean (optuna's
    # CmaEsSampler, nevergrad). An initial phase the caller sets is uniform draws, as
    # the paper's search draws every trial of its own.
    bounds = [[-1.0, 3.0], [0.0, 10.0]]
    opt = rlpf.RLPF(bounds, seed=3)
    np.testing.assert_array_equal(opt.ask(), [1.0, 5.0])
    assert opt.lineages is not None
    # Asked in a batch, the other draws are founders too, and the first run still
    # starts at the centre, whichever of the batch is best.
    for seed in SEEDS:
        opt = rlpf.RLPF(bounds, seed=seed)
        first = opt.ask(10)
        opt.tell(first, -np.sum((first - [3.0, 0.0]) ** 2, axis=1))
        opt.ask()
        lineages = opt.lineages
        assert lineages is not None
        np.testing.assert_array_equal(lineages["mean"], [1.0, 5.0])
    for other in (rlpf.RLPF(bounds, seed=3, n_explore=5), rlpf.RLPF.paper(bounds, seed=3)):
        assert not np.array_equal(other.ask(), [1.0, 5.0])
