"""Stateful property tests: the ask/tell object against a small pure-Python model.

The model is the contract of the SIS optimiser as a caller sees it: every accepted
particle is kept in tell order, ``len``, ``thetas``, ``rewards`` and ``best`` follow
from the tells alone, asks lie in the bounds, bad input raises ValueError and changes
nothing (the state's bytes are the same), and a restored copy continues exactly.
"""

from __future__ import annotations

import math
import pickle
from typing import Any

import numpy as np
import pytest
from hypothesis import settings
from hypothesis import strategies as st
from hypothesis.stateful import (
    RuleBasedStateMachine,
    initialize,
    invariant,
    rule,
)

import rlpf

BOUNDS = [[-2.0, 3.0], [0.0, 1e-6], [-1e6, 1e6]]
D = len(BOUNDS)
LOW = np.array([b[0] for b in BOUNDS])
HIGH = np.array([b[1] for b in BOUNDS])

# SIS configurations: every told particle stays, in tell order.
CONFIGS: list[dict[str, Any]] = [
    {},
    {"transform": "shift", "p_explore": 0.3, "n_explore": 2},
    {"transform": "power", "power": 3.0, "boundary": "clip"},
    {"transform": "identity", "noise": "uniform", "boundary": "resample"},
    {"transform": "exp", "beta": 50.0, "relative_beta": False, "decay": 0.9},
    {"maximize": False, "eps0": [0.5, 1e-7, 1e4]},
]

fractions = st.lists(st.floats(0.0, 1.0), min_size=D, max_size=D)
# Rewards every configuration accepts (positive, so the identity transform takes them).
rewards = st.floats(1e-3, 1e3, allow_nan=False)
bad_rewards = st.sampled_from([math.nan, math.inf, -math.inf])


class OptimiserContract(RuleBasedStateMachine):
    """One optimiser, and the model's record of what was told."""

    def __init__(self) -> None:
        super().__init__()
        self.opt: Any = None
        self.maximize = True
        self.thetas: list[np.ndarray] = []
        self.rewards: list[float] = []
        self.asks = 0
        self.asked: list[np.ndarray] = []

    @initialize(config=st.sampled_from(CONFIGS), seed=st.integers(0, 2**32))
    def create(self, config: dict[str, Any], seed: int) -> None:
        self.opt = rlpf.RLPF(BOUNDS, seed=seed, **config)
        self.maximize = config.get("maximize", True)

    # ------------------------------------------------------------ asks

    def _check_asks(self, thetas: np.ndarray) -> None:
        assert thetas.dtype == np.float64
        assert np.all(np.isfinite(thetas))
        assert np.all((thetas >= LOW) & (thetas <= HIGH)), thetas

    @rule()
    def ask(self) -> None:
        theta = self.opt.ask()
        assert theta.shape == (D,)
        self._check_asks(theta)
        self.asks += 1
        self.asked.append(theta)

    @rule(n=st.integers(0, 6))
    def ask_batch(self, n: int) -> None:
        thetas = self.opt.ask(n)
        assert thetas.shape == (n, D)
        self._check_asks(thetas)
        self.asks += n
        self.asked.extend(thetas)

    # ------------------------------------------------------------ tells

    def _theta(self, data: st.DataObject) -> np.ndarray:
        """An asked θ if there is one, else a point inside the bounds."""
        use_asked: bool = len(self.asked) > 0 and data.draw(st.booleans())
        if use_asked:
            return np.asarray(self.asked.pop(data.draw(st.integers(0, len(self.asked) - 1))))
        u = np.array(data.draw(fractions))
        return np.asarray(np.clip(LOW + u * (HIGH - LOW), LOW, HIGH))

    def _accept(self, thetas: list[np.ndarray], values: list[float]) -> None:
        self.thetas.extend(np.array(t, dtype=np.float64) for t in thetas)
        self.rewards.extend(values)

    @rule(data=st.data(), reward=rewards)
    def tell(self, data: st.DataObject, reward: float) -> None:
        theta = self._theta(data)
        self.opt.tell(theta, reward)
        self._accept([theta], [reward])

    @rule(data=st.data(), values=st.lists(rewards, min_size=0, max_size=5))
    def tell_batch(self, data: st.DataObject, values: list[float]) -> None:
        thetas = [self._theta(data) for _ in values]
        self.opt.tell(np.array(thetas).reshape(len(values), D), np.array(values))
        self._accept(thetas, values)

    # ------------------------------------------------------------ bad input

    def _refused(self, theta: Any, reward: Any) -> None:
        before = self.opt.to_bytes()
        with pytest.raises(ValueError):
            self.opt.tell(theta, reward)
        assert self.opt.to_bytes() == before, "a refused tell changed the state"

    @rule(data=st.data(), reward=bad_rewards)
    def tell_non_finite_reward(self, data: st.DataObject, reward: float) -> None:
        self._refused(self._theta(data), reward)

    @rule(
        data=st.data(),
        dim=st.integers(0, D - 1),
        value=st.sampled_from([math.nan, math.inf, -math.inf, 4.0, -1e7, 1e-5]),
    )
    def tell_theta_outside(self, data: st.DataObject, dim: int, value: float) -> None:
        theta = self._theta(data).copy()
        theta[dim] = value
        if LOW[dim] <= value <= HIGH[dim]:
            return
        self._refused(theta, 1.0)

    @rule(data=st.data(), values=st.lists(rewards, min_size=2, max_size=5), bad=bad_rewards)
    def tell_batch_with_one_bad(self, data: st.DataObject, values: list[float], bad: float) -> None:
        thetas = np.array([self._theta(data) for _ in values])
        rs = np.array(values)
        rs[data.draw(st.integers(0, len(values) - 1))] = bad
        self._refused(thetas, rs)

    @rule(shape=st.sampled_from([(D + 1,), (D - 1,), (2, D + 1), (1, 1, D)]))
    def tell_wrong_shape(self, shape: tuple[int, ...]) -> None:
        theta = np.full(shape, 0.0)
        reward: Any = 1.0 if len(shape) == 1 else np.ones(shape[0])
        self._refused(theta, reward)

    @rule()
    def tell_mismatched_batch(self) -> None:
        self._refused(np.zeros((3, D)), np.ones(2))

    # ------------------------------------------------------------ restore

    @rule(how=st.sampled_from(["bytes", "pickle"]))
    def restore(self, how: str) -> None:
        blob = self.opt.to_bytes()
        if how == "bytes":
            restored = rlpf.RLPF.from_bytes(blob)
        else:
            restored = pickle.loads(pickle.dumps(self.opt))
        assert restored.to_bytes() == blob
        # Both continue with the very same asks.
        np.testing.assert_array_equal(restored.ask(), self.opt.ask())
        self.asks += 1
        self.opt = restored

    # ------------------------------------------------------------ invariants

    @invariant()
    def matches_the_model(self) -> None:
        if self.opt is None:
            return
        n = len(self.rewards)
        assert len(self.opt) == n
        assert self.opt.dim == D
        assert self.opt.trials == self.asks
        np.testing.assert_array_equal(self.opt.bounds, np.array(BOUNDS))
        thetas, rs = self.opt.thetas, self.opt.rewards
        assert thetas.shape == (n, D) and rs.shape == (n,)
        if n:
            np.testing.assert_array_equal(thetas, np.array(self.thetas))
            np.testing.assert_array_equal(rs, np.array(self.rewards))

    @invariant()
    def best_is_the_first_extreme(self) -> None:
        if self.opt is None:
            return
        best = self.opt.best
        if not self.rewards:
            assert best is None
            return
        key = max if self.maximize else min
        r = key(self.rewards)
        i = self.rewards.index(r)
        assert best is not None
        np.testing.assert_array_equal(best[0], self.thetas[i])
        assert best[1] == r

    @invariant()
    def weights_are_a_distribution(self) -> None:
        if self.opt is None or not self.rewards:
            return
        w = self.opt.weights
        assert w.shape == (len(self.rewards),)
        assert np.all(np.isfinite(w)) and np.all(w > 0), w
        assert math.isclose(float(w.sum()), 1.0, rel_tol=1e-9)


OptimiserContract.TestCase.settings = settings(
    max_examples=40, stateful_step_count=30, deadline=None, derandomize=True
)
test_optimiser_contract = OptimiserContract.TestCase
