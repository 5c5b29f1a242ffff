"""rlpf.online.run: the one-trial-at-a-time loop, its exact checkpoints and failing trials."""

from __future__ import annotations

import logging
import math
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from numpy.typing import NDArray

import rlpf
from rlpf.online import RunStats, TrialInfo, run

UNIT2 = [[0.0, 1.0], [0.0, 1.0]]
N = 300
EVERY = 50


def bowl(t: NDArray[np.float64]) -> float:
    return float(-np.sum((t - 0.3) ** 2))


def flaky(t: NDArray[np.float64]) -> float:
    """Fails on about one θ in ten, deterministically: raises on some, returns NaN on others."""
    digit = int(t[1] * 1e6) % 20
    if digit == 0:
        raise RuntimeError("trial failed")
    if digit == 1:
        return math.nan
    return bowl(t)


class Recorder:
    """A trial that records every θ it runs and raises KeyboardInterrupt on call ``stop``."""

    def __init__(self, f: Callable[[NDArray[np.float64]], float], stop: int | None = None):
        self.f = f
        self.stop = stop
        self.calls = 0
        self.asked: list[NDArray[np.float64]] = []

    def __call__(self, t: NDArray[np.float64]) -> float:
        self.calls += 1
        if self.calls == self.stop:
            raise KeyboardInterrupt
        self.asked.append(t.copy())
        return self.f(t)


def make(**options: Any) -> rlpf.RLPF:
    return rlpf.RLPF(UNIT2, seed=11, n_explore=20, **options)


def uninterrupted(f: Callable[[NDArray[np.float64]], float], on_error: str, **options: Any):
    rec = Recorder(f)
    opt = run(make(**options), rec, N, on_error=on_error)
    return np.array(rec.asked), opt.to_bytes()


def told_in(opt: rlpf.RLPF) -> int:
    return len(opt)


# Trial calls at which the interrupt is raised: the first, either side of a
# checkpoint boundary (EVERY), right after one, between, and the last trial.
STOPS = [1, 2, EVERY - 1, EVERY, EVERY + 1, EVERY + 2, 2 * EVERY + 1, 137, N - 1, N]


@pytest.mark.parametrize("stop", STOPS)
def test_interrupted_and_resumed_is_identical(tmp_path: Path, stop: int) -> None:
    ref_asks, ref_state = uninterrupted(bowl, "raise")
    path = tmp_path / "run.rlpf"

    first = Recorder(bowl, stop=stop)
    opt = make()
    with pytest.raises(KeyboardInterrupt):
        run(opt, first, N, checkpoint=path, every=EVERY)
    resumed = rlpf.RLPF.load(path)
    # the state right after the last completed tell: no told trial is lost
    assert resumed.trials == stop - 1
    assert told_in(resumed) == stop - 1
    np.testing.assert_array_equal(resumed.thetas, ref_asks[: stop - 1])

    second = Recorder(bowl)
    run(resumed, second, N - told_in(resumed), checkpoint=path, every=EVERY)
    asks = np.array(first.asked + second.asked)
    assert asks.shape == ref_asks.shape
    np.testing.assert_array_equal(asks, ref_asks)  # ask for ask
    assert resumed.to_bytes() == ref_state
    assert rlpf.RLPF.load(path).to_bytes() == ref_state
    assert sorted(os.listdir(tmp_path)) == ["run.rlpf"]  # no temporary file left behind


@pytest.mark.parametrize("on_error", ["skip", "worst"])
@pytest.mark.parametrize("stop", [EVERY + 1, 173])
def test_resume_is_identical_with_failing_trials(tmp_path: Path, on_error: str, stop: int) -> None:
    ref_asks, ref_state = uninterrupted(flaky, on_error)
    path = tmp_path / "run.rlpf"
    first = Recorder(flaky, stop=stop)
    opt = make()
    with pytest.raises(KeyboardInterrupt):
        run(opt, first, N, checkpoint=path, every=EVERY, on_error=on_error)
    resumed = rlpf.RLPF.load(path)
    assert resumed.trials == stop - 1  # dropped trials spent their asks, and are kept spent
    second = Recorder(flaky)
    stats = RunStats()
    done = told_in(resumed)
    run(resumed, second, N - done, checkpoint=path, every=EVERY, on_error=on_error, stats=stats)
    np.testing.assert_array_equal(np.array(first.asked + second.asked), ref_asks)
    assert resumed.to_bytes() == ref_state
    assert stats.told == N - done
    assert stats.failed > 0


@pytest.mark.parametrize("stop", [EVERY + 1, 90])
def test_resume_is_identical_under_sir_with_a_capacity(tmp_path: Path, stop: int) -> None:
    # SIR resampling draws from the generator during tell: the rebuild must replay it.
    options = {"variant": "sir", "capacity": 32}
    ref_asks, ref_state = uninterrupted(bowl, "raise", **options)
    path = tmp_path / "run.rlpf"
    first = Recorder(bowl, stop=stop)
    with pytest.raises(KeyboardInterrupt):
        run(make(**options), first, N, checkpoint=path, every=EVERY)
    resumed = rlpf.RLPF.load(path)
    assert resumed.resamplings > 0
    second = Recorder(bowl)
    run(resumed, second, N - (stop - 1), checkpoint=path, every=EVERY)
    np.testing.assert_array_equal(np.array(first.asked + second.asked), ref_asks)
    assert resumed.to_bytes() == ref_state


def test_interrupt_inside_tell_keeps_the_trial_untold(tmp_path: Path) -> None:
    # A callable transform runs inside tell: an interrupt there rejects the tell.
    calls = [0]

    def weight(r: float) -> float:
        calls[0] += 1
        if calls[0] == 71:
            raise KeyboardInterrupt
        return math.exp(10.0 * r)

    ref = rlpf.RLPF(UNIT2, seed=3, transform=lambda r: math.exp(10.0 * r))
    ref_rec = Recorder(bowl)
    run(ref, ref_rec, 120)

    path = tmp_path / "run.rlpf"
    rec = Recorder(bowl)
    with pytest.raises(KeyboardInterrupt):
        run(rlpf.RLPF(UNIT2, seed=3, transform=weight), rec, 120, checkpoint=path, every=50)
    resumed = rlpf.RLPF.load(path, transform=weight)
    assert resumed.trials == 70 and len(resumed) == 70
    more = Recorder(bowl)
    run(resumed, more, 50)
    np.testing.assert_array_equal(np.array(rec.asked[:70] + more.asked), ref_rec.asked)
    assert resumed.to_bytes() == ref.to_bytes()


def test_periodic_checkpoints_lose_at_most_every_trials(tmp_path: Path) -> None:
    path = tmp_path / "run.rlpf"
    states: list[bytes] = []
    seen_on_disk: list[int] = []

    def trial(t: NDArray[np.float64]) -> float:
        # what a hard kill at this moment would leave
        seen_on_disk.append(rlpf.RLPF.load(path).trials if path.exists() else 0)
        return bowl(t)

    def callback(opt: rlpf.RLPF, info: TrialInfo) -> None:
        states.append(opt.to_bytes())

    run(make(), trial, 230, checkpoint=path, every=EVERY, callback=callback)
    for k, on_disk in enumerate(seen_on_disk):  # trial k runs after k tells
        assert on_disk == EVERY * (k // EVERY)
        assert k - on_disk < EVERY
    for k in range(EVERY, 230, EVERY):
        # the periodic file is the exact state after its tell, not an approximation
        assert rlpf.RLPF.from_bytes(states[k - 1]).trials == k
    assert rlpf.RLPF.load(path).to_bytes() == states[-1]  # and the final one on return


def test_returns_the_optimizer_and_checkpoints_on_return(tmp_path: Path) -> None:
    path = tmp_path / "run.rlpf"
    opt = make()
    stats = RunStats()
    assert run(opt, bowl, 120, checkpoint=path, every=EVERY, stats=stats) is opt
    assert opt.trials == 120 and len(opt) == 120
    assert rlpf.RLPF.load(path).to_bytes() == opt.to_bytes()
    assert stats.told == 120 and stats.failed == 0
    assert stats.checkpoints == 4  # at the start, at 50, at 100 and on return


def test_without_checkpoint_same_as_plain_loop() -> None:
    opt = run(make(), bowl, 80)
    plain = make()
    for _ in range(80):
        t = plain.ask()
        plain.tell(t, bowl(t))
    assert opt.to_bytes() == plain.to_bytes()


def test_raise_checkpoints_without_the_failed_trial(tmp_path: Path) -> None:
    path = tmp_path / "run.rlpf"
    calls = [0]

    def trial(t: NDArray[np.float64]) -> float:
        calls[0] += 1
        if calls[0] == 64:
            raise OSError("robot unreachable")
        return bowl(t)

    with pytest.raises(OSError, match="robot unreachable"):
        run(make(), trial, N, checkpoint=path, every=EVERY)
    assert rlpf.RLPF.load(path).trials == 63


def test_raise_on_non_finite_reward(tmp_path: Path) -> None:
    path = tmp_path / "run.rlpf"
    rewards = iter([1.0, 2.0, math.inf])
    with pytest.raises(ValueError, match="non-finite reward inf"):
        run(make(), lambda t: next(rewards), 10, checkpoint=path)
    assert rlpf.RLPF.load(path).trials == 2


def test_skip_drops_failed_trials_and_counts_them() -> None:
    stats = RunStats()
    opt = run(make(), flaky, N, on_error="skip", stats=stats)
    assert len(opt) == N and stats.told == N
    assert stats.skipped == stats.errors + stats.non_finite
    assert stats.errors > 0 and stats.non_finite > 0
    assert opt.trials == N + stats.skipped  # every dropped trial spent an ask
    assert np.all(np.isfinite(opt.rewards))
    assert stats.last_error is not None


def test_worst_tells_the_worst_reward_so_far() -> None:
    stats = RunStats()
    told: list[tuple[str, float | None, float | None]] = []
    lowest = [math.inf]

    def callback(opt: rlpf.RLPF, info: TrialInfo) -> None:
        told.append((info.status, info.reward, lowest[0]))
        if info.reward is not None:
            lowest[0] = min(lowest[0], info.reward)

    opt = run(make(), flaky, N, on_error="worst", stats=stats, callback=callback)
    assert stats.worst > 0
    assert stats.told == N == len(opt)
    assert stats.worst + stats.skipped == stats.failed
    for status, reward, before in told:
        if status == "worst":
            assert reward == before  # the worst told so far
        if status == "skipped":  # only possible before anything was told
            assert before == math.inf
    assert sum(s == "worst" for s, _, _ in told) == stats.worst


def test_worst_with_costs_is_the_largest_cost() -> None:
    rewards = iter([3.0, 5.0, 1.0, math.nan, 2.0])
    infos: list[TrialInfo] = []
    opt = rlpf.RLPF(UNIT2, seed=0, maximize=False)
    run(opt, lambda t: next(rewards), 5, on_error="worst", callback=lambda o, i: infos.append(i))
    assert [i.status for i in infos] == ["told"] * 3 + ["worst", "told"]
    assert infos[3].reward == 5.0
    np.testing.assert_array_equal(opt.rewards, [3.0, 5.0, 1.0, 5.0, 2.0])


def test_always_failing_trial_does_not_loop_forever(tmp_path: Path) -> None:
    def broken(t: NDArray[np.float64]) -> float:
        raise RuntimeError("simulator crashed")

    stats = RunStats()
    with pytest.raises(RuntimeError, match="max_errors"):
        run(make(), broken, 20, on_error="skip", stats=stats, checkpoint=tmp_path / "c")
    assert stats.errors == 21 and stats.skipped == 20
    with pytest.raises(RuntimeError, match="max_errors: more than 3"):
        run(make(), broken, 20, on_error="worst", max_errors=3)


def test_keyboard_interrupt_is_never_swallowed_by_on_error() -> None:
    def stop(t: NDArray[np.float64]) -> float:
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run(make(), stop, 5, on_error="skip")


def test_callback_can_stop_and_its_errors_keep_the_told_trial(tmp_path: Path) -> None:
    path = tmp_path / "run.rlpf"
    opt = run(make(), bowl, N, checkpoint=path, callback=lambda o, i: i.index == 9)
    assert opt.trials == 10 and rlpf.RLPF.load(path).trials == 10

    def bad(o: rlpf.RLPF, info: TrialInfo) -> None:
        if info.index == 4:
            raise RuntimeError("callback failed")

    with pytest.raises(RuntimeError, match="callback failed"):
        run(make(), bowl, N, checkpoint=path, callback=bad)
    assert rlpf.RLPF.load(path).trials == 5  # the trial was told before the callback


def test_trial_gets_a_copy_and_must_return_a_number(tmp_path: Path) -> None:
    def vandal(t: NDArray[np.float64]) -> float:
        r = bowl(t)
        t[:] = 99.0
        return r

    opt = run(make(), vandal, 20)
    assert np.all(opt.thetas <= 1.0)
    with pytest.raises(TypeError, match="trial must return a real number"):
        run(make(), lambda t: None, 5, on_error="skip")


def test_progress_and_log(capsys: pytest.CaptureFixture[str], caplog: Any) -> None:
    with caplog.at_level(logging.INFO, logger="rlpf.online"):
        run(make(), flaky, 40, on_error="skip", progress=True)
    assert "40/40" in capsys.readouterr().err
    assert "40 told" in caplog.text and "skipped" in caplog.text


@pytest.mark.parametrize(
    ("kwargs", "name", "value"),
    [
        ({"on_error": "foo"}, "on_error", "foo"),
        ({"every": 0}, "every", 0),
        ({"every": 2.5}, "every", 2.5),
        ({"max_errors": -1}, "max_errors", -1),
        ({"checkpoint": 3}, "checkpoint", 3),
    ],
)
def test_bad_options(raises_named: Any, kwargs: dict[str, Any], name: str, value: object) -> None:
    with raises_named(name, value):
        run(make(), bowl, 10, **kwargs)


@pytest.mark.parametrize("n_trials", [0, -2, 1.5, None])
def test_bad_n_trials(raises_named: Any, n_trials: Any) -> None:
    with raises_named("n_trials", n_trials):
        run(make(), bowl, n_trials)


def test_bad_types() -> None:
    with pytest.raises(TypeError, match="opt"):
        run(object(), bowl, 10)  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="trial"):
        run(make(), 3.0, 10)  # type: ignore[arg-type]


def test_a_checkpoint_changed_by_someone_else_is_detected(tmp_path: Path) -> None:
    path = tmp_path / "run.rlpf"
    calls = [0]

    def trial(t: NDArray[np.float64]) -> float:
        calls[0] += 1
        if calls[0] == EVERY + 10:
            make().save(path)  # another run writing to the same file
            raise KeyboardInterrupt
        return bowl(t)

    with pytest.raises(RuntimeError, match="changed by someone else"):
        run(make(), trial, N, checkpoint=path, every=EVERY)


def test_missing_folder_for_the_checkpoint_fails_at_the_start(tmp_path: Path) -> None:
    rec = Recorder(bowl)
    with pytest.raises(OSError):
        run(make(), rec, 5, checkpoint=tmp_path / "no" / "c")
    assert rec.calls == 0
