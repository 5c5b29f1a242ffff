"""Sharing: a weight is divided by the particles already told in its cell."""

from __future__ import annotations

import numpy as np
import pytest

import rlpf


def test_weights_divide_by_the_count_in_the_cell() -> None:
    # eps0 = 0.1: cells [0, 0.1), [0.1, 0.2), ... of the unit interval.
    opt = rlpf.RLPF([(0.0, 1.0)], seed=0, eps0=0.1, transform="identity")
    for theta in (0.05, 0.01, 0.09, 0.55):
        opt.tell([theta], 1.0)
    w = opt.weights
    np.testing.assert_allclose(w / w[0], [1.0, 1 / 2, 1 / 3, 1.0])
    # A batch counts its own earlier rows too, and a restore keeps the counts.
    opt.tell(np.array([[0.02], [0.03], [0.56]]), np.ones(3))
    w = opt.weights
    np.testing.assert_allclose(w[4:] / w[0], [1 / 4, 1 / 5, 1 / 2])
    copy = rlpf.RLPF.from_bytes(opt.to_bytes())
    copy.tell([0.04], 1.0)
    opt.tell([0.04], 1.0)
    np.testing.assert_array_equal(copy.weights, opt.weights)
    assert copy.weights[-1] / copy.weights[0] == pytest.approx(1 / 6)


def test_off_and_with_the_shift_transform_nothing_is_divided() -> None:
    for options in ({"sharing": False, "transform": "identity"}, {"transform": "shift"}):
        opt = rlpf.RLPF([(0.0, 1.0)], seed=0, eps0=0.1, **options)
        for _ in range(3):
            opt.tell([0.05], 1.0)
        w = opt.weights
        np.testing.assert_allclose(w, w[0])


def test_a_rejected_batch_leaves_the_counts() -> None:
    opt = rlpf.RLPF([(0.0, 1.0)], seed=0, eps0=0.1)
    opt.tell([0.05], 1.0)
    twin = rlpf.RLPF.from_bytes(opt.to_bytes())
    with pytest.raises(ValueError, match="reward"):
        opt.tell(np.array([[0.05], [0.06]]), np.array([1.0, np.nan]))
    assert opt.to_bytes() == twin.to_bytes()


def peak_shares(sharing: bool, seed: int) -> float:
    """Share of the particles on the less sampled of two equal peaks."""
    # Sharing divides the particles' weights: the particle search draws parents by them.
    opt = rlpf.RLPF([(0.0, 5.0)], seed=seed, sharing=sharing, search="particles")
    for _ in range(100):
        x = opt.ask(20)
        opt.tell(x, -np.minimum((x[:, 0] - 1.0) ** 2, (x[:, 0] - 4.0) ** 2))
    t = opt.thetas[:, 0]
    near = [np.sum(np.abs(t - c) < 0.1) for c in (1.0, 4.0)]
    return min(near) / sum(near)


def test_equal_peaks_share_the_effort() -> None:
    # On seeds 0-9 the smaller share is 0.46-0.50 with sharing and 0.15-0.49 without.
    seeds = range(5)
    with_sharing = [peak_shares(True, s) for s in seeds]
    without = [peak_shares(False, s) for s in seeds]
    assert min(with_sharing) > 0.4
    assert np.mean(with_sharing) > np.mean(without) + 0.05
