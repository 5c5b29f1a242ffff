"""Numerical edges: extreme rewards, transforms, dimensions and bounds.

Whatever the rewards and the box, every ask is finite and inside the bounds, and
the weights stay a distribution: each > 0 and finite, summing to 1. A reward whose
transformed weight cannot be represented may be refused, with a ValueError and no
change; the default transform and the shift accept every finite reward.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

import rlpf

Reward = Callable[[int, np.ndarray], float]
TINY = 5e-324  # the smallest subnormal

PATTERNS: dict[str, Reward] = {
    "plus-minus-1e300": lambda i, t: 1e300 if t[0] > 0.5 else -1e300,
    "all-equal": lambda i, t: 3.0,
    "subnormal": lambda i, t: TINY * (1 + i % 3),
    "one-huge-outlier": lambda i, t: 1e300 if i == 50 else float(t[0]),
    "one-huge-negative-outlier": lambda i, t: -1e300 if i == 50 else float(t[0]),
    "magnitudes-1e-300-to-1e300": lambda i, t: 10.0 ** ((i * 37) % 601 - 300),
    "tiny-spread-at-1e15": lambda i, t: 1e15 + float(t[0]) * 1e-3,
}

TRANSFORMS: dict[str, dict[str, Any]] = {
    "default": {},
    "shift": {"transform": "shift"},
    "power": {"transform": "power", "power": 2.0},
    "identity": {"transform": "identity"},
    "exp-beta-300": {"transform": "exp", "beta": 300.0, "relative_beta": False},
    "exp-relative-beta-300": {"transform": "exp", "beta": 300.0},
}
ACCEPT_ALL = {"default", "shift", "exp-relative-beta-300"}

VARIANTS: dict[str, dict[str, Any]] = {
    "sis": {},
    "sir": {"variant": "sir", "capacity": 16, "resampling": "residual"},
}


def _check_weights(opt: Any, underflow: bool = False) -> None:
    """A distribution; with ``underflow``, a weight under 1e-308 of the total may read 0."""
    if len(opt) == 0:
        return
    w = opt.weights
    assert w.shape == (len(opt),)
    assert np.all(np.isfinite(w)), w
    assert np.all(w >= 0) if underflow else np.all(w > 0), w
    assert math.isclose(float(w.sum()), 1.0, rel_tol=1e-9), w.sum()


def _check_asks(opt: Any, thetas: np.ndarray) -> None:
    bounds = opt.bounds
    assert np.all(np.isfinite(thetas)), thetas
    assert np.all((thetas >= bounds[:, 0]) & (thetas <= bounds[:, 1])), thetas


def _run(opt: Any, reward: Reward, trials: int, batch: int = 1, underflow: bool = False) -> int:
    """Asks and tells; returns how many tells were refused (each must change nothing)."""
    refused = 0
    low, high = opt.bounds[:, 0], opt.bounds[:, 1]
    for i in range(0, trials, batch):
        thetas = opt.ask(batch)
        _check_asks(opt, thetas)
        u = (thetas - low) / (high - low)  # patterns read θ on [0, 1]
        for j, theta in enumerate(thetas):
            r = reward(i + j, u[j])
            before = opt.to_bytes()
            try:
                opt.tell(theta, r)
            except ValueError as e:
                assert "reward" in str(e) or "transform" in str(e), e
                assert opt.to_bytes() == before, "a refused tell changed the state"
                refused += 1
        _check_weights(opt, underflow)
    _check_restore(opt)
    return refused


def _check_restore(opt: Any) -> None:
    """Whatever the edges, the state's own checkpoint restores and continues exactly."""
    blob = opt.to_bytes()
    copy = rlpf.RLPF.from_bytes(blob)
    assert copy.to_bytes() == blob
    np.testing.assert_array_equal(copy.ask(3), opt.ask(3))


@pytest.mark.parametrize("variant", list(VARIANTS))
@pytest.mark.parametrize("transform", list(TRANSFORMS))
@pytest.mark.parametrize("pattern", list(PATTERNS))
def test_extreme_rewards(pattern: str, transform: str, variant: str) -> None:
    opt = rlpf.RLPF(
        [[0.0, 1.0], [-1.0, 1.0]],
        seed=3,
        n_explore=10,
        **TRANSFORMS[transform],
        **VARIANTS[variant],
    )
    # g(R) = R or (1 + R)^2 over 600 orders of magnitude: normalised, the
    # smallest weights are below the smallest float.
    underflow = pattern.startswith("magnitudes") and transform in ("identity", "power")
    refused = _run(
        opt, PATTERNS[pattern], 120, batch=4 if variant == "sir" else 1, underflow=underflow
    )
    if transform in ACCEPT_ALL:
        assert refused == 0
    if variant == "sis":
        assert len(opt) == 120 - refused
    best = opt.best
    if best is not None:
        assert math.isfinite(best[1])
        _check_asks(opt, best[0][None, :])


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_rewards_at_the_largest_floats(sign: float) -> None:
    """±f64::MAX, ±1e308: a spread that overflows gives uniform weights, not NaN."""
    opt = rlpf.RLPF([[0.0, 1.0]], seed=4, n_explore=5)
    values = [sign * sys.float_info.max, -sign * 1e308, 0.0, sign * 1e308, TINY]
    _run(opt, lambda i, t: values[i % len(values)], 60)
    assert len(opt) == 60


def test_rewards_at_the_largest_floats_under_sir() -> None:
    """The copies of a resampling carry the reward of the mean weight: it stays finite."""
    opt = rlpf.RLPF([[0.0, 1.0]], seed=4, n_explore=5, variant="sir", capacity=4)
    values = [-1e308, -1e308, -sys.float_info.max, 1.0]
    _run(opt, lambda i, t: values[i % len(values)], 40)
    # The state holds no NaN: a restored copy continues exactly as the original.
    copy = rlpf.RLPF.from_bytes(opt.to_bytes())
    np.testing.assert_array_equal(copy.ask(8), opt.ask(8))
    assert np.all(np.isfinite(opt.rewards))
    for _ in range(4):
        opt.tell(opt.ask(), 1.0)
    _check_weights(opt)
    assert np.all(np.isfinite(rlpf.RLPF.from_bytes(opt.to_bytes()).weights))


def test_tiny_weights_are_reported_positive() -> None:
    """A weight far below the rounding of the running sum is still > 0 (e^-50 next to 1)."""
    opt = rlpf.RLPF([[-2.0, 3.0]], seed=0, transform="exp", beta=50.0, relative_beta=False)
    opt.tell([-1.5], 2.0)
    opt.tell([2.5], 1.0)
    w = opt.weights
    assert w[1] > 0
    assert math.isclose(w[1] / w[0], math.exp(-50.0), rel_tol=1e-9)


@pytest.mark.parametrize("beta", [1e-12, 1.0, 300.0])
@pytest.mark.parametrize("relative", [True, False])
def test_exponential_transform_at_extreme_beta(beta: float, relative: bool) -> None:
    # The particle search: its asks spread over the spread of rewards, so no weight
    # underflows at these β (the lineages' children crowd the best tip).
    opt = rlpf.RLPF(
        [[0.0, 1.0]],
        seed=5,
        transform="exp",
        beta=beta,
        relative_beta=relative,
        search="particles",
    )
    _run(opt, lambda i, t: 1e6 * float(t[0]) - 5e5, 150)
    assert len(opt) == 150


def test_beta_beyond_its_range_is_refused_by_name() -> None:
    for beta in [0.0, -1.0, math.inf, math.nan, 301.0]:
        with pytest.raises(ValueError, match="beta"):
            rlpf.RLPF([[0.0, 1.0]], transform="exp", beta=beta)


@pytest.mark.parametrize("d", [1, 1000])
@pytest.mark.parametrize("variant", list(VARIANTS))
def test_dimension_1_and_1000(d: int, variant: str) -> None:
    opt = rlpf.RLPF([[-1.0, 1.0]] * d, seed=6, n_explore=20, **VARIANTS[variant])
    _run(opt, lambda i, t: -float(np.sum((t - 0.3) ** 2)), 60, batch=6)
    assert opt.dim == d and opt.thetas.shape[1] == d


@pytest.mark.parametrize("width", [1e-9, 1.0, 1e9])
# At 1e6 a width of 1e-9 is only ~8 ulps.
@pytest.mark.parametrize("centre", [0.0, 1e3, -1e6])
@pytest.mark.parametrize("boundary", ["clip", "reflect", "resample"])
def test_bounds_of_width_1e_minus_9_to_1e9(width: float, centre: float, boundary: str) -> None:
    bounds = [[centre - width / 2, centre + width / 2]] * 2
    opt = rlpf.RLPF(bounds, seed=7, n_explore=10, boundary=boundary)
    # Large relative noise: most perturbations leave the box and come back.
    opt_wide = rlpf.RLPF(bounds, seed=8, n_explore=10, boundary=boundary, eps0=width * 3)
    for o in (opt, opt_wide):
        _run(o, lambda i, t: -float(np.sum((t - 0.7) ** 2)), 150, batch=5)


def test_mixed_widths_in_one_box() -> None:
    bounds = [[0.0, 1e-9], [-1e9, 1e9], [1e300, 1.0000001e300]]
    opt = rlpf.RLPF(bounds, seed=9, n_explore=10)
    _run(opt, lambda i, t: -float(np.sum((t - 0.2) ** 2)), 200, batch=4)


@pytest.mark.parametrize("decay", [0.5, 1e-259])
def test_a_checkpoint_after_the_noise_decayed_to_zero_restores(decay: float) -> None:
    """λ^(n−L−1) underflows to 0 on a long run (or a small λ): still a valid state."""
    opt = rlpf.RLPF([[0.0, 1.0]], seed=12, n_explore=2, decay=decay, p_explore=0.05)
    _run(opt, lambda i, t: -float(t[0]), 1200, batch=100)


def test_subnormal_rewards_with_the_identity_transform() -> None:
    """g(R) = R for subnormal R: tiny weights, still a valid distribution."""
    opt = rlpf.RLPF([[0.0, 1.0]], seed=10, transform="identity")
    assert _run(opt, lambda i, t: TINY * (1 + i % 5), 100) == 0
    w = opt.weights
    assert np.all(w > 0)
