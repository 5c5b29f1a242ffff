"""opt.modes(): the distinct optima found, by nearest-better clustering of the particles."""

from __future__ import annotations

import numpy as np
import pytest

import rlpf
from rlpf.problems import HIMMELBLAU_BOUNDS, HIMMELBLAU_OPTIMA, himmelblau


def two_peaks(x: np.ndarray) -> np.ndarray:
    """Two equal peaks, at 1 and 4, on [0, 5]."""
    x = np.atleast_2d(x)[:, 0]
    return -np.minimum((x - 1.0) ** 2, (x - 4.0) ** 2)


def run(f, bounds, seed: int, trials: int, batch: int = 50, **options) -> rlpf.RLPF:
    opt = rlpf.RLPF(bounds, seed=seed, **options)
    for _ in range(trials // batch):
        thetas = opt.ask(batch)
        opt.tell(thetas, f(thetas))
    return opt


# Margins checked on seeds 0-9.
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_finds_both_peaks_in_1d(seed: int) -> None:
    opt = run(two_peaks, [(0.0, 5.0)], seed, 2000)
    modes = opt.modes(min_reward=-1e-3, radius=0.5)
    assert len(modes) == 2
    found = sorted(m.theta[0] for m in modes)
    assert found[0] == pytest.approx(1.0, abs=0.01)
    assert found[1] == pytest.approx(4.0, abs=0.01)


# On seeds 0-9 at 1.5·10^4 trials, modes() returns the four optima every time,
# each within 0.002 of the true position and 2e-4 of the value 200 (a relative
# error of 1e-6). (At 10^4, seed 4 had one optimum at 1e-3 only: a founder is
# started only across a valley from the modes found, and a founder low on its
# basin's slope sees none below itself, so that basin waited for a better one.)
@pytest.mark.parametrize("seed", [0, 4, 9])
def test_finds_the_four_optima_of_himmelblau_precisely(seed: int) -> None:
    opt = run(himmelblau, HIMMELBLAU_BOUNDS, seed, 15_000)
    modes = opt.modes(min_reward=199.0, radius=0.5)
    assert len(modes) == 4
    nearest = [np.linalg.norm(HIMMELBLAU_OPTIMA - m.theta, axis=1) for m in modes]
    assert all(d.min() < 0.01 for d in nearest)
    assert len({int(d.argmin()) for d in nearest}) == 4
    assert all(200.0 - m.reward < 1e-3 for m in modes)


def test_invariants() -> None:
    opt = run(himmelblau, HIMMELBLAU_BOUNDS, 1, 5000)
    thetas, rewards = opt.thetas, opt.rewards
    for radius in (None, 0.1, 1.0):
        modes = opt.modes(radius=radius)
        assert modes, "at least the best particle is a mode"
        assert modes[0].reward == rewards.max()
        got = [m.reward for m in modes]
        assert got == sorted(got, reverse=True)
        assert sum(m.count for m in modes) == len(opt)
        for m in modes:
            assert np.all(m.theta >= -6.0) and np.all(m.theta <= 6.0)
            # Each mode is a particle of the set, its basin's best.
            np.testing.assert_array_equal(thetas[m.index], m.theta)
            assert rewards[m.index] == m.reward
            assert m.count >= 1 and m.spread >= 0.0
        if radius is not None:
            for i, a in enumerate(modes):
                for b in modes[i + 1 :]:
                    assert np.linalg.norm(a.theta - b.theta) >= radius


def test_min_reward_absolute_and_fraction() -> None:
    opt = run(himmelblau, HIMMELBLAU_BOUNDS, 3, 3000)
    assert opt.best is not None
    best = opt.best[1]
    assert all(m.reward >= 150.0 for m in opt.modes(min_reward=150.0))
    frac = opt.modes(min_reward="90%")
    assert frac and all(m.reward >= best - 0.1 * abs(best) for m in frac)
    assert len(opt.modes(min_reward="100%")) == 1


def test_costs_are_reported_as_costs() -> None:
    opt = rlpf.RLPF([(0.0, 5.0)], seed=0, maximize=False)
    for _ in range(40):
        thetas = opt.ask(50)
        opt.tell(thetas, -two_peaks(thetas))
    modes = opt.modes(min_reward=1e-3, radius=0.5)  # costs at most 1e-3
    assert len(modes) == 2 and all(0.0 <= m.reward <= 1e-3 for m in modes)


def test_empty_and_restored() -> None:
    opt = rlpf.RLPF([(0.0, 1.0)], seed=0)
    assert opt.modes() == []
    opt = run(two_peaks, [(0.0, 5.0)], 0, 500)
    copy = rlpf.RLPF.from_bytes(opt.to_bytes())
    a, b = opt.modes(radius=0.1), copy.modes(radius=0.1)
    assert [(m.index, m.count) for m in a] == [(m.index, m.count) for m in b]
    assert "Mode(theta=" in repr(a[0])


@pytest.mark.parametrize(
    ("kwargs", "fragment"),
    [
        ({"min_reward": "abc"}, "min_reward"),
        ({"min_reward": "0%"}, "min_reward"),
        ({"min_reward": "150%"}, "min_reward"),
        ({"min_reward": float("nan")}, "min_reward"),
        ({"min_reward": True}, "min_reward"),
        ({"radius": -1.0}, "radius"),
        ({"radius": float("inf")}, "radius"),
    ],
)
def test_bad_options_name_the_argument(kwargs: dict, fragment: str) -> None:
    opt = run(two_peaks, [(0.0, 5.0)], 0, 100)
    with pytest.raises(ValueError, match=fragment):
        opt.modes(**kwargs)


def test_local_scales_shrink_near_a_peak_and_global_has_none() -> None:
    opt = run(two_peaks, [(0.0, 5.0)], 0, 2000, search="particles")
    scales = opt.scales
    assert scales.shape == (len(opt),)
    assert np.all((scales >= 1e-12) & (scales <= 1.0))
    near = np.abs(np.abs(opt.thetas[:, 0] - 2.5) - 1.5) < 1e-3
    assert np.median(scales[near]) < 0.5
    paper = rlpf.RLPF([(0.0, 5.0)], seed=0, noise_scale="global")
    paper.tell([1.0], 0.0)
    assert paper.scales.shape == (0,)
    with pytest.raises(ValueError, match="noise_scale"):
        rlpf.RLPF([(0.0, 5.0)], noise_scale="adaptive")


def high_dim(n: int, d: int = 50) -> rlpf.RLPF:
    """n uniform particles in d dimensions: the worst case of an exact search."""
    rng = np.random.default_rng(0)
    opt = rlpf.RLPF([(-1.0, 1.0)] * d, seed=0)
    thetas = rng.uniform(-1.0, 1.0, size=(n, d))
    opt.tell(thetas, -np.sum(thetas**2, axis=1))
    return opt


def test_a_long_modes_call_is_interrupted_by_ctrl_c() -> None:
    import _thread
    import threading
    import time

    opt = high_dim(200_000)
    start = time.perf_counter()
    opt.modes()
    full = time.perf_counter() - start
    # A simulated Ctrl-C a tenth of the way in stops the clustering there.
    timer = threading.Timer(full / 10, _thread.interrupt_main)
    start = time.perf_counter()
    timer.start()
    with pytest.raises(KeyboardInterrupt):
        opt.modes()
    stopped = time.perf_counter() - start
    timer.join()
    assert stopped < full / 2, (stopped, full)


def test_modes_does_not_hold_the_lock() -> None:
    import threading
    import time

    opt = high_dim(100_000)
    told = []

    def tell_meanwhile() -> None:
        x = np.zeros(50)
        for _ in range(200):
            opt.tell(x, 0.0)
        told.append((len(opt), worker.is_alive()))

    before = len(opt)
    modes = []
    worker = threading.Thread(target=lambda: modes.append(opt.modes()))
    worker.start()
    time.sleep(0.05)  # modes() has taken its snapshot
    thread = threading.Thread(target=tell_meanwhile)
    thread.start()
    thread.join()
    # The tells went through while modes() was still clustering its snapshot.
    assert told == [(before + 200, True)]
    worker.join()
    assert modes and modes[0][0].reward == pytest.approx(float(opt.rewards[:before].max()))
