"""rlpf.optimize.optimize: the ask -> evaluate -> tell driver and its OptimizeResult."""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
import pytest
from numpy.typing import NDArray

import rlpf
from rlpf.optimize import OptimizeResult, optimize

UNIT2 = [[0.0, 1.0], [0.0, 1.0]]


def neg_bowl(t: NDArray[np.float64]) -> float:
    return float(-np.sum((t - 0.3) ** 2))


def cost(t: NDArray[np.float64]) -> float:
    return float(np.sum((t - 0.3) ** 2))


def test_result_fields() -> None:
    res = optimize(neg_bowl, UNIT2, 50, seed=0)
    assert isinstance(res, OptimizeResult)
    assert res.n_trials == 50
    assert isinstance(res.optimizer, rlpf.RLPF)
    assert res.optimizer.trials == 50
    assert len(res.optimizer) == 50  # default variant keeps every particle
    assert isinstance(res.best_theta, np.ndarray)
    assert res.best_theta.shape == (2,)
    assert res.best_theta.dtype == np.float64
    assert isinstance(res.best_reward, float)
    assert res.best_reward == res.optimizer.rewards.max()
    best = res.optimizer.best
    assert best is not None
    np.testing.assert_array_equal(res.best_theta, best[0])
    assert res.best_reward == neg_bowl(res.best_theta)
    with pytest.raises(dataclasses.FrozenInstanceError):
        res.best_reward = 0.0  # type: ignore[misc]


def test_f_gets_float64_vectors_and_rewards_are_told() -> None:
    seen: list[NDArray[np.float64]] = []

    def f(t: NDArray[np.float64]) -> float:
        assert isinstance(t, np.ndarray)
        assert t.shape == (2,)
        assert t.dtype == np.float64
        seen.append(t.copy())
        value = neg_bowl(t)
        t[:] = -99.0  # modifying the argument must not change what is told
        return value

    res = optimize(f, UNIT2, 30, seed=1)
    assert len(seen) == 30
    np.testing.assert_array_equal(res.optimizer.thetas, np.array(seen))
    np.testing.assert_array_equal(res.optimizer.rewards, [neg_bowl(t) for t in seen])


def test_f_may_return_numpy_scalars_and_ints() -> None:
    res = optimize(lambda t: np.float32(t[0]), UNIT2, 10, seed=2)
    assert res.n_trials == 10
    res = optimize(lambda t: int(10 * t[0]), UNIT2, 10, seed=2)
    assert res.best_reward == max(res.optimizer.rewards)


def test_progress_bar(capsys: pytest.CaptureFixture[str]) -> None:
    res = optimize(neg_bowl, UNIT2, 25, seed=3, progress=True)
    assert res.n_trials == 25
    err = capsys.readouterr().err
    assert "25/25" in err
    quiet = optimize(neg_bowl, UNIT2, 25, seed=3, progress=False)
    assert capsys.readouterr().err == ""
    np.testing.assert_array_equal(res.optimizer.thetas, quiet.optimizer.thetas)


def test_progress_bar_batches(capsys: pytest.CaptureFixture[str]) -> None:
    optimize(neg_bowl, UNIT2, 23, seed=3, batch_size=5, progress=True)
    assert "23/23" in capsys.readouterr().err


@pytest.mark.parametrize("n_trials", [0, -1, 1.5, 10.0, "10", None, True, [3]])
def test_n_trials_validation(n_trials: Any) -> None:
    calls: list[object] = []

    def f(t: NDArray[np.float64]) -> float:
        calls.append(t)
        return 0.0

    with pytest.raises(ValueError, match="n_trials") as info:
        optimize(f, UNIT2, n_trials, seed=0)
    assert repr(n_trials) in str(info.value)
    assert not calls


def test_n_trials_accepts_numpy_integers() -> None:
    assert optimize(neg_bowl, UNIT2, np.int64(7), seed=0).n_trials == 7


@pytest.mark.parametrize("batch_size", [0, -3, 2.5, "4"])
def test_batch_size_validation(batch_size: Any) -> None:
    with pytest.raises(ValueError, match="batch_size"):
        optimize(neg_bowl, UNIT2, 10, batch_size=batch_size, seed=0)


def test_vectorized_requires_batch_size() -> None:
    with pytest.raises(ValueError, match="batch_size"):
        optimize(lambda ts: np.zeros(len(ts)), UNIT2, 10, vectorized=True, seed=0)


def test_f_must_be_callable() -> None:
    with pytest.raises(TypeError, match="f"):
        optimize(3.0, UNIT2, 10, seed=0)  # type: ignore[arg-type]


def test_f_must_return_a_number() -> None:
    with pytest.raises(TypeError, match="f must return"):
        optimize(lambda t: None, UNIT2, 10, seed=0)
    with pytest.raises(TypeError, match="f must return"):
        optimize(lambda t: [1.0, 2.0], UNIT2, 10, seed=0)


def test_non_finite_reward_from_f_is_rejected() -> None:
    with pytest.raises(ValueError, match="reward"):
        optimize(lambda t: float("nan"), UNIT2, 10, seed=0)


def test_options_are_passed_to_rlpf() -> None:
    res = optimize(neg_bowl, UNIT2, 40, seed=4, variant="sir", capacity=5, n_explore=3)
    assert len(res.optimizer) <= 5
    with pytest.raises(ValueError, match="decay"):
        optimize(neg_bowl, UNIT2, 10, seed=0, decay=0.0)
    with pytest.raises(ValueError, match="bounds"):
        optimize(neg_bowl, [[1.0, 0.0]], 10, seed=0)


def test_reproducible_with_seed() -> None:
    a = optimize(neg_bowl, UNIT2, 60, seed=5, n_explore=10)
    b = optimize(neg_bowl, UNIT2, 60, seed=5, n_explore=10)
    np.testing.assert_array_equal(a.optimizer.thetas, b.optimizer.thetas)
    np.testing.assert_array_equal(a.best_theta, b.best_theta)
    assert a.best_reward == b.best_reward
    c = optimize(neg_bowl, UNIT2, 60, seed=6, n_explore=10)
    assert not np.array_equal(a.optimizer.thetas, c.optimizer.thetas)


def test_same_as_manual_ask_tell_loop() -> None:
    res = optimize(neg_bowl, UNIT2, 40, seed=7, n_explore=5)
    opt = rlpf.RLPF(UNIT2, seed=7, n_explore=5)
    for _ in range(40):
        t = opt.ask()
        opt.tell(t, neg_bowl(t))
    assert res.optimizer.to_bytes() == opt.to_bytes()


@pytest.mark.parametrize(
    ("n_trials", "batch_size", "sizes"), [(10, 4, [4, 4, 2]), (6, 6, [6]), (3, 10, [3])]
)
def test_batches(n_trials: int, batch_size: int, sizes: list[int]) -> None:
    shapes: list[tuple[int, ...]] = []

    def vf(ts: NDArray[np.float64]) -> NDArray[np.float64]:
        shapes.append(ts.shape)
        return np.asarray(-np.sum((ts - 0.3) ** 2, axis=1))

    vec = optimize(vf, UNIT2, n_trials, batch_size=batch_size, vectorized=True, seed=8)
    assert shapes == [(k, 2) for k in sizes]
    assert vec.n_trials == n_trials
    assert vec.optimizer.trials == n_trials
    assert len(vec.optimizer) == n_trials

    calls: list[tuple[int, ...]] = []

    def f(t: NDArray[np.float64]) -> float:
        calls.append(t.shape)
        return neg_bowl(t)

    per_theta = optimize(f, UNIT2, n_trials, batch_size=batch_size, seed=8)
    assert calls == [(2,)] * n_trials
    # the same asks and rewards whether f is vectorized or not
    np.testing.assert_array_equal(vec.optimizer.thetas, per_theta.optimizer.thetas)
    np.testing.assert_array_equal(vec.optimizer.rewards, per_theta.optimizer.rewards)


@pytest.mark.parametrize(
    "bad", [lambda ts: np.zeros(len(ts) + 1), lambda ts: np.zeros((len(ts), 1)), lambda ts: 0.0]
)
def test_vectorized_wrong_shape(bad: Any) -> None:
    with pytest.raises(ValueError, match="shape"):
        optimize(bad, UNIT2, 8, batch_size=4, vectorized=True, seed=0)


def test_minimize() -> None:
    res = optimize(cost, UNIT2, 300, seed=9, n_explore=30, maximize=False)
    assert res.best_reward == res.optimizer.rewards.min()
    assert res.best_reward == cost(res.best_theta)  # reported as a cost, not negated
    assert res.best_reward < 1e-2
    np.testing.assert_allclose(res.best_theta, [0.3, 0.3], atol=0.1)
    # late trials concentrate: uniform sampling has E[cost] = 2 * (1/12 + 0.2**2) ~ 0.2467
    assert res.optimizer.rewards[-100:].mean() < 0.16


def test_minimize_batched() -> None:
    res = optimize(
        lambda ts: np.sum((ts - 0.3) ** 2, axis=1),
        UNIT2,
        300,
        batch_size=10,
        vectorized=True,
        seed=10,
        n_explore=30,
        maximize=False,
    )
    assert res.best_reward == res.optimizer.rewards.min()
    assert res.best_reward < 1e-2


# -- stop rules, callbacks, scipy's fields, logging ------------------------------------


def test_scipy_fields() -> None:
    res = optimize(neg_bowl, UNIT2, 40, seed=11)
    assert res.x is res.best_theta
    assert res.fun == res.best_reward
    assert res.nfev == res.n_trials == 40
    assert res.success is True
    assert "n_trials=40" in res.message


def test_callbacks_see_every_told_trial() -> None:
    seen: list[tuple[int, int, float]] = []

    def watch(opt: rlpf.RLPF, trial: Any) -> None:
        assert opt.told == trial.number + 1  # called after the tell
        np.testing.assert_array_equal(opt.thetas[-1], trial.theta)
        seen.append((trial.number, opt.told, trial.reward))

    res = optimize(neg_bowl, UNIT2, 30, seed=12, callbacks=watch)
    assert [n for n, _, _ in seen] == list(range(30))
    np.testing.assert_array_equal([r for _, _, r in seen], res.optimizer.rewards)
    # the same run as without the callback
    assert res.optimizer.to_bytes() == optimize(neg_bowl, UNIT2, 30, seed=12).optimizer.to_bytes()


@pytest.mark.parametrize("batch_size", [None, 4])
def test_truthy_callback_stops(batch_size: int | None) -> None:
    def stop_at_ten(opt: rlpf.RLPF, trial: Any) -> bool:
        return trial.number == 9

    res = optimize(neg_bowl, UNIT2, 100, seed=13, batch_size=batch_size, callbacks=[stop_at_ten])
    told = 10 if batch_size is None else 12  # the batch of the tenth trial is told whole
    assert res.nfev == res.optimizer.told == told
    assert "stop_at_ten" in res.message
    assert res.success


def test_target_stops_at_the_first_trial_reaching_it() -> None:
    res = optimize(neg_bowl, UNIT2, 2000, seed=14, target=-1e-3)
    rewards = res.optimizer.rewards
    assert res.nfev < 2000
    assert rewards[-1] >= -1e-3 and (rewards[:-1] < -1e-3).all()
    assert res.success and "target" in res.message
    costs = optimize(cost, UNIT2, 2000, seed=14, target=1e-3, maximize=False).optimizer.rewards
    assert costs[-1] <= 1e-3 and (costs[:-1] > 1e-3).all()


def test_target_not_reached_is_no_success() -> None:
    res = optimize(neg_bowl, UNIT2, 30, seed=15, target=1.0)
    assert res.nfev == 30
    assert res.success is False
    assert "n_trials=30" in res.message


def test_patience() -> None:
    res = optimize(lambda t: 1.0, UNIT2, 100, seed=16, patience=5)
    assert res.nfev == 6  # the first trial is the best; five more without a better one
    assert "patience=5" in res.message
    improving = optimize(lambda t: float(t[0] + t[1]), UNIT2, 300, seed=16, patience=300)
    assert improving.nfev == 300


def test_max_time_sequential() -> None:
    import time

    def slow(t: NDArray[np.float64]) -> float:
        time.sleep(0.01)
        return neg_bowl(t)

    start = time.monotonic()
    res = optimize(slow, UNIT2, 10_000, seed=17, max_time=0.3)
    elapsed = time.monotonic() - start
    assert 5 <= res.nfev < 10_000
    assert elapsed < 0.3 + 0.5
    assert "max_time=0.3" in res.message


@pytest.mark.parametrize("ordered", [False, True])
def test_max_time_and_callbacks_with_an_executor(ordered: bool) -> None:
    import time
    from concurrent.futures import ThreadPoolExecutor

    def slow(t: NDArray[np.float64]) -> float:
        time.sleep(0.05)
        return neg_bowl(t)

    with ThreadPoolExecutor(2) as ex:
        start = time.monotonic()
        res = optimize(slow, UNIT2, 10_000, seed=18, executor=ex, ordered=ordered, max_time=0.4)
        elapsed = time.monotonic() - start
        assert 2 <= res.nfev < 10_000 and res.nfev == res.optimizer.told
        assert elapsed < 0.4 + 0.5
        assert "max_time" in res.message
        res = optimize(
            slow,
            UNIT2,
            50,
            seed=18,
            executor=ex,
            ordered=ordered,
            callbacks=lambda opt, trial: trial.number == 4,
        )
        assert res.nfev == res.optimizer.told == 5


@pytest.mark.parametrize(
    ("name", "value"),
    [
        ("target", float("nan")),
        ("target", "1"),
        ("max_time", 0),
        ("max_time", -1.0),
        ("patience", 0),
        ("patience", 2.5),
        ("callbacks", 3),
        ("callbacks", [print, 3]),
    ],
)
def test_stop_rule_validation(name: str, value: Any, raises_named: Any) -> None:
    with raises_named(name):
        optimize(neg_bowl, UNIT2, 10, seed=0, **{name: value})


def test_progress_and_summary_are_logged(caplog: pytest.LogCaptureFixture) -> None:
    with caplog.at_level("INFO", logger="rlpf.optimize"):
        optimize(neg_bowl, UNIT2, 50, seed=19, target=0.5)
    messages = [r.getMessage() for r in caplog.records if r.name == "rlpf.optimize"]
    assert sum("/50 trials" in m for m in messages) == 10
    assert "n_trials=50 trials told; best reward" in messages[-1]
