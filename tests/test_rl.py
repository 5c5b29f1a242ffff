"""rlpf.rl: policies θ → action, the episode return R(θ), and policy search on Gymnasium."""

from __future__ import annotations

import pickle
import threading
from typing import Any

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")

import rlpf  # noqa: E402
from rlpf.rl import EpisodeReturn, LinearPolicy, MLPPolicy, Policy, policy_search  # noqa: E402

CLASSIC = ["CartPole-v1", "Pendulum-v1", "MountainCarContinuous-v0", "Acrobot-v1"]


@pytest.mark.parametrize(
    ("env", "linear_dim", "mlp_dim"),
    [
        # (obs + 1) · outputs; Discrete(n) has n − 1 outputs, Box(m) has m
        ("CartPole-v1", 5 * 1, 5 * 8 + 9 * 1),
        ("Acrobot-v1", 7 * 2, 7 * 8 + 9 * 2),
        ("Pendulum-v1", 4 * 1, 4 * 8 + 9 * 1),
        ("MountainCarContinuous-v0", 3 * 1, 3 * 8 + 9 * 1),
    ],
)
def test_dim_from_the_spaces(env: str, linear_dim: int, mlp_dim: int) -> None:
    assert LinearPolicy.for_env(env).dim == linear_dim
    assert MLPPolicy.for_env(env).dim == mlp_dim
    assert Policy.for_env(env, hidden=(3, 2)).dim == Policy.for_env(env, hidden=(3, 2)).dim
    bounds = LinearPolicy.for_env(env).bounds(2.5)
    assert bounds.shape == (linear_dim, 2)
    np.testing.assert_array_equal(bounds, [[-2.5, 2.5]] * linear_dim)


def test_layers_are_weights_row_major_then_bias() -> None:
    policy = Policy.for_env("Acrobot-v1", hidden=(3,))
    theta = np.arange(policy.dim, dtype=np.float64)
    (w1, b1), (w2, b2) = policy.layers(theta)
    np.testing.assert_array_equal(w1, theta[:18].reshape(3, 6))
    np.testing.assert_array_equal(b1, theta[18:21])
    np.testing.assert_array_equal(w2, theta[21:27].reshape(2, 3))
    np.testing.assert_array_equal(b2, theta[27:29])
    with pytest.raises(ValueError, match="theta must have shape"):
        policy.layers(theta[:-1])


def test_discrete_linear_policy_is_argmax_with_action_zero_at_logit_zero() -> None:
    cartpole = LinearPolicy.for_env("CartPole-v1")
    # push right (action 1) when the pole leans right: z = angle / 0.4189 (normalised)
    theta = np.array([0.0, 0.0, 1.0, 0.0, 0.0])
    assert cartpole.act(theta, np.array([0.0, 0.0, 0.1, 0.0])) == 1
    assert cartpole.act(theta, np.array([0.0, 0.0, -0.1, 0.0])) == 0
    assert cartpole.act(theta, np.zeros(4)) == 0  # a tie goes to the lower action
    acrobot = LinearPolicy.for_env("Acrobot-v1")
    theta = np.zeros(acrobot.dim)
    theta[12], theta[13] = 2.0, 1.0  # biases (after the 2 × 6 weights): logits [0, 2, 1]
    assert acrobot.act(theta, np.zeros(6)) == 1
    theta[12] = -2.0  # logits [0, -2, 1]
    assert acrobot.act(theta, np.zeros(6)) == 2
    theta[13] = -1.0  # logits [0, -2, -1]
    assert acrobot.act(theta, np.zeros(6)) == 0


def test_box_policies_clip_or_squash_into_the_action_bounds() -> None:
    clip = LinearPolicy.for_env("Pendulum-v1")  # obs (cos, sin, ω/8), torque in [−2, 2]
    obs = np.array([1.0, 0.0, 4.0])  # normalised: (1, 0, 0.5)
    np.testing.assert_allclose(clip.act(np.array([0.0, 0.0, 2.0, 0.5]), obs), [1.5])
    np.testing.assert_allclose(clip.act(np.array([0.0, 0.0, 9.0, 0.0]), obs), [2.0])
    tanh = LinearPolicy.for_env("Pendulum-v1", squash="tanh")
    np.testing.assert_allclose(tanh.act(np.array([0.0, 0.0, 2.0, 0.5]), obs), [2 * np.tanh(1.5)])
    car = LinearPolicy.for_env("MountainCarContinuous-v0")  # (x, v) in [−1.2, 0.6] × ±0.07
    a = car.act(np.array([0.0, 1.0, 0.0]), np.array([-0.3, 0.035]))
    np.testing.assert_allclose(a, [0.5])  # v normalised to 0.5; x = −0.3 is the centre


def test_mlp_policy_matches_the_formula() -> None:
    policy = MLPPolicy.for_env("CartPole-v1", hidden=(4,))
    rng = np.random.default_rng(0)
    theta = rng.normal(size=policy.dim)
    obs = rng.normal(size=4)
    x = obs / np.array([4.8, 1.0, 0.41887903, 1.0])  # bounded components normalised
    (w1, b1), (w2, b2) = policy.layers(theta)
    z = w2 @ np.tanh(w1 @ x + b1) + b2
    assert policy.act(theta, obs) == int(z[0] > 0)
    raw = MLPPolicy.for_env("CartPole-v1", hidden=(4,), normalize=False)
    z_raw = w2 @ np.tanh(w1 @ obs + b1) + b2
    assert raw.act(theta, obs) == int(z_raw[0] > 0)


@pytest.mark.parametrize(
    ("make", "match"),
    [
        (lambda: LinearPolicy.for_env("CartPole-v1", squash="sigmoid"), "squash"),
        (lambda: MLPPolicy.for_env("CartPole-v1", hidden=()), "hidden"),
        (lambda: MLPPolicy.for_env("CartPole-v1", hidden=(0,)), "hidden"),
        (lambda: LinearPolicy.for_env("CartPole-v1").bounds(0.0), "scale"),
        (lambda: LinearPolicy.for_env("FrozenLake-v1"), "observation_space"),
        (lambda: EpisodeReturn("CartPole-v1", repeats=0), "repeats"),
        (lambda: EpisodeReturn("CartPole-v1", seeds="random"), "seeds"),
        (lambda: EpisodeReturn("CartPole-v1", seed=-1), "seed"),
        (lambda: EpisodeReturn(3), "env"),
    ],
)
def test_bad_input(make: Any, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        make()


@pytest.mark.parametrize("env", CLASSIC)
def test_episode_return_on_the_classic_control_tasks(env: str) -> None:
    ret = EpisodeReturn(env, repeats=2, seed=5)
    theta = np.random.default_rng(1).uniform(-1, 1, size=ret.dim)
    r = ret(theta)
    assert np.isfinite(r)
    assert r == ret(theta)  # fixed seeds: a function of θ
    assert r == np.mean([ret.episode(theta, s) for s in ret.episode_seeds(theta)])
    assert ret.episode_seeds(theta) == [5, 6]
    ret.close()


def test_seeds_per_theta_are_fresh_per_theta_and_reproducible() -> None:
    ret = EpisodeReturn("CartPole-v1", repeats=3, seed=7, seeds="per_theta")
    a, b = np.full(5, 0.1), np.full(5, 0.2)
    assert ret.episode_seeds(a) == ret.episode_seeds(a.copy())
    assert ret.episode_seeds(a) != ret.episode_seeds(b)
    assert len(set(ret.episode_seeds(a))) == 3
    other = EpisodeReturn("CartPole-v1", repeats=3, seed=8, seeds="per_theta")
    assert other.episode_seeds(a) != ret.episode_seeds(a)


def test_max_steps_cuts_episodes() -> None:
    keep_up = np.array([0.0, 0.0, 1.0, 1.0, 0.0])  # balances for long
    assert EpisodeReturn("CartPole-v1", max_steps=30)(keep_up) == 30.0


def test_episode_return_pickles_and_is_thread_safe() -> None:
    ret = EpisodeReturn("Pendulum-v1", seed=3)
    thetas = np.random.default_rng(2).uniform(-1, 1, size=(8, ret.dim))
    expected = [ret(t) for t in thetas]
    copy = pickle.loads(pickle.dumps(ret))
    assert [copy(t) for t in thetas] == expected
    results: dict[int, float] = {}

    def work(i: int) -> None:
        results[i] = ret(thetas[i])

    threads = [threading.Thread(target=work, args=(i,)) for i in range(8)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert [results[i] for i in range(8)] == expected


def test_a_callable_env_factory() -> None:
    def make_env(**kwargs: Any) -> Any:
        return gym.make("CartPole-v1", **kwargs)

    ret = EpisodeReturn(make_env, env_kwargs={"max_episode_steps": 20})
    assert ret(np.array([0.0, 0.0, 1.0, 1.0, 0.0])) == 20.0


@pytest.mark.parametrize("seed", [0, 3, 6])
def test_policy_search_solves_cartpole(seed: int) -> None:
    # fresh episodes for every θ, so the best θ is not tuned to one start state
    res = policy_search("CartPole-v1", 200, seed=seed, seeds="per_theta")
    assert isinstance(res.optimizer, rlpf.RLPF)
    assert res.optimizer.trials == 200
    assert res.best_reward == 500.0  # the episode cap
    first = int(np.argmax(res.optimizer.rewards >= 500.0))
    assert first < 150  # with room to spare
    # The best θ of single episodes can be a lucky one: held out, 84-500 on
    # seeds 0-9, against about 20 for a random policy.
    held_out = EpisodeReturn("CartPole-v1", repeats=5, seed=10_000)(res.best_theta)
    assert held_out > 60.0


def test_policy_search_mountain_car_reaches_the_goal() -> None:
    res = policy_search("MountainCarContinuous-v0", 60, seed=2, repeats=2, seeds="per_theta")
    assert res.best_reward > 90.0
    held_out = EpisodeReturn("MountainCarContinuous-v0", repeats=5, seed=10_000)(res.best_theta)
    assert held_out > 90.0


def test_policy_search_is_reproducible_and_takes_a_policy() -> None:
    policy = MLPPolicy.for_env("Acrobot-v1", hidden=(2,))
    a = policy_search("Acrobot-v1", 12, policy=policy, scale=2.0, seed=4, max_steps=50)
    b = policy_search("Acrobot-v1", 12, policy=policy, scale=2.0, seed=4, max_steps=50)
    assert a.optimizer.to_bytes() == b.optimizer.to_bytes()
    assert a.optimizer.dim == policy.dim
    assert np.all(np.abs(a.optimizer.thetas) <= 2.0)
