"""EpisodeReturn(vector=...): episodes in lockstep, on real Gymnasium environments."""

from __future__ import annotations

import pickle
from typing import Any

import numpy as np
import pytest

import rlpf
from rlpf.rl import EpisodeReturn, Policy

MODES = [True, "gymnasium"]


def _thetas(ret: EpisodeReturn, k: int, seed: int = 0) -> Any:
    return np.random.default_rng(seed).uniform(-1.0, 1.0, (k, ret.dim))


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("env", ["CartPole-v1", "Acrobot-v1", "MountainCarContinuous-v0"])
def test_lockstep_equals_the_sequential_episodes(env: str, mode: Any) -> None:
    seq = EpisodeReturn(env, repeats=3, seeds="per_theta", max_steps=300)
    vec = EpisodeReturn(env, repeats=3, seeds="per_theta", max_steps=300, vector=mode)
    thetas = _thetas(seq, 5)
    expected = np.array([seq(t) for t in thetas])
    batch = vec(thetas)
    assert batch.shape == (5,)
    np.testing.assert_array_equal(batch, expected)  # discrete or clipped actions: exact
    assert [vec(t) for t in thetas] == list(expected)
    assert isinstance(vec(thetas[0]), float)


@pytest.mark.parametrize("mode", MODES)
def test_continuous_mlp_policy_within_rounding(mode: Any) -> None:
    policy = Policy.for_env("Pendulum-v1", hidden=(8,), squash="tanh")
    seq = EpisodeReturn("Pendulum-v1", policy, repeats=2, seeds="per_theta")
    vec = EpisodeReturn("Pendulum-v1", policy, repeats=2, seeds="per_theta", vector=mode)
    thetas = _thetas(seq, 4, seed=1)
    batch = vec(thetas)
    np.testing.assert_allclose(batch, [seq(t) for t in thetas], rtol=1e-9)
    # a row's reward does not depend on the batch it is in
    np.testing.assert_array_equal(batch[2:], vec(thetas[2:]))
    np.testing.assert_array_equal(batch[::-1], vec(thetas[::-1]))


def test_batch_actor_rows_act_as_their_own_theta() -> None:
    policy = Policy.for_env("Acrobot-v1", hidden=(4,))
    thetas = _thetas(EpisodeReturn("Acrobot-v1", policy), 6, seed=2)
    obs = np.random.default_rng(3).uniform(-1.0, 1.0, (6, 6))
    actions = policy.batch_actor(thetas)(obs)
    assert actions.tolist() == [policy.act(t, o) for t, o in zip(thetas, obs)]
    with pytest.raises(ValueError, match="thetas"):
        policy.batch_actor(thetas[:, :3])


def test_vectorized_optimize_and_pickling() -> None:
    ret = EpisodeReturn("CartPole-v1", repeats=2, seeds="per_theta", vector=True)
    res = rlpf.optimize(ret, ret.bounds(), 48, batch_size=8, vectorized=True, seed=0)
    seq = EpisodeReturn("CartPole-v1", repeats=2, seeds="per_theta")
    np.testing.assert_array_equal(res.optimizer.rewards, [seq(t) for t in res.optimizer.thetas])
    clone = pickle.loads(pickle.dumps(ret))
    assert clone.vector is True and clone(res.best_theta) == ret(res.best_theta)
    ret.close()
    assert ret(res.best_theta) == clone(res.best_theta)  # environments made again


def test_bad_vector_option(raises_named: Any) -> None:
    with raises_named("vector", "async"):
        EpisodeReturn("CartPole-v1", vector="async")
    ret = EpisodeReturn("CartPole-v1", vector=True)
    with raises_named("theta"):
        ret(np.zeros((2, ret.dim + 1)))
