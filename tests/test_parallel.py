"""Parallel trials: optimize(executor=, n_workers=, ordered=) on process pools, threads and Ray."""

from __future__ import annotations

import multiprocessing
import os
import sys
import threading
import time
from collections.abc import Callable, Iterator
from concurrent.futures import Executor, Future, ProcessPoolExecutor, ThreadPoolExecutor
from typing import Any

import numpy as np
import pytest
from numpy.typing import NDArray

import rlpf
from rlpf.optimize import optimize

UNIT2 = [[0.0, 1.0], [0.0, 1.0]]


def bowl(t: NDArray[np.float64]) -> float:
    return float(-np.sum((t - 0.3) ** 2))


def jittered_bowl(t: NDArray[np.float64]) -> float:
    """bowl after a short sleep of varying length, so results come back out of order."""
    time.sleep(0.002 * (int(t[0] * 1e6) % 5))
    return bowl(t)


def failing(t: NDArray[np.float64]) -> float:
    raise ValueError(f"trial failed at {t[0]:.3f}")


class CallCounter:
    """Returns how many times this very object has been called (in its process)."""

    def __init__(self) -> None:
        self.calls = 0

    def __call__(self, t: NDArray[np.float64]) -> float:
        self.calls += 1
        return float(self.calls)


class InlineExecutor(Executor):
    """Runs every call at submit: the reference for ordered runs."""

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> Future[Any]:
        fut: Future[Any] = Future()
        try:
            fut.set_result(fn(*args, **kwargs))
        except Exception as exc:
            fut.set_exception(exc)
        return fut


@pytest.fixture(scope="module")
def processes() -> Iterator[ProcessPoolExecutor]:
    # spawn: never fork a process that may run Ray's threads
    with ProcessPoolExecutor(2, mp_context=multiprocessing.get_context("spawn")) as pool:
        yield pool


def ordered_run(executor: Executor, k: int, f: Callable[..., float] = jittered_bowl, n: int = 60):
    return optimize(f, UNIT2, n, executor=executor, n_workers=k, ordered=True, seed=3)


def test_ordered_on_processes_is_reproducible_and_executor_independent(
    processes: ProcessPoolExecutor,
) -> None:
    a = ordered_run(processes, 2)
    b = ordered_run(processes, 2)
    with ThreadPoolExecutor(2) as threads:
        c = ordered_run(threads, 2)
    d = ordered_run(InlineExecutor(), 2)
    assert a.optimizer.to_bytes() == b.optimizer.to_bytes()
    assert a.optimizer.to_bytes() == c.optimizer.to_bytes()
    assert a.optimizer.to_bytes() == d.optimizer.to_bytes()
    assert a.optimizer.trials == 60 and len(a.optimizer) == 60


def test_ordered_is_ask_k_then_tell_oldest_ask_one() -> None:
    # The documented sequence, written out by hand with k = 3.
    k, n = 3, 40
    res = ordered_run(InlineExecutor(), k, f=bowl, n=n)
    opt = rlpf.RLPF(UNIT2, seed=3)
    queue = [opt.ask() for _ in range(k)]
    for i in range(n):
        t = queue.pop(0)
        opt.tell(t, bowl(t))
        if i + k < n:
            queue.append(opt.ask())
    assert res.optimizer.to_bytes() == opt.to_bytes()


def test_ordered_with_one_worker_is_the_sequential_loop(processes: ProcessPoolExecutor) -> None:
    res = ordered_run(processes, 1, f=bowl)
    seq = optimize(bowl, UNIT2, 60, seed=3)
    assert res.optimizer.to_bytes() == seq.optimizer.to_bytes()


def test_unordered_on_processes_tells_every_result_with_its_theta(
    processes: ProcessPoolExecutor,
) -> None:
    res = optimize(jittered_bowl, UNIT2, 80, executor=processes, n_workers=2, seed=4)
    opt = res.optimizer
    assert opt.trials == 80 and len(opt) == 80
    np.testing.assert_array_equal(opt.rewards, [bowl(t) for t in opt.thetas])
    assert res.best_reward == opt.rewards.max()
    assert res.n_trials == 80


def test_unordered_has_no_generation_barrier() -> None:
    # One slow trial must not hold back the others: the fast worker keeps
    # asking and telling while it runs, and the slow one is told when it ends.
    first = threading.Event()

    def trial(t: NDArray[np.float64]) -> float:
        if not first.is_set():
            first.set()
            time.sleep(0.3)
        return bowl(t)

    with ThreadPoolExecutor(2) as threads:
        res = optimize(trial, UNIT2, 40, executor=threads, n_workers=2, seed=5)
    opt = res.optimizer
    first_asked = rlpf.RLPF(UNIT2, seed=5).ask()
    position = int(np.flatnonzero((opt.thetas == first_asked).all(axis=1))[0])
    assert position > 10  # told after many trials that were asked later


def test_never_more_than_n_workers_in_flight() -> None:
    lock = threading.Lock()
    running = [0, 0]  # now, most ever

    def trial(t: NDArray[np.float64]) -> float:
        with lock:
            running[0] += 1
            running[1] = max(running)
        time.sleep(0.002)
        with lock:
            running[0] -= 1
        return bowl(t)

    with ThreadPoolExecutor(8) as threads:
        res = optimize(trial, UNIT2, 60, executor=threads, n_workers=3, seed=6)
    assert res.optimizer.trials == 60
    assert running[1] == 3


def test_n_workers_defaults_to_the_executors_max_workers() -> None:
    with ThreadPoolExecutor(2) as threads:
        res = optimize(bowl, UNIT2, 30, executor=threads, ordered=True, seed=7)
    ref = optimize(bowl, UNIT2, 30, executor=InlineExecutor(), n_workers=2, ordered=True, seed=7)
    assert res.optimizer.to_bytes() == ref.optimizer.to_bytes()
    with pytest.raises(ValueError, match="n_workers"):
        optimize(bowl, UNIT2, 30, executor=InlineExecutor(), seed=7)


def test_errors_from_workers_propagate(processes: ProcessPoolExecutor) -> None:
    with pytest.raises(ValueError, match="trial failed"):
        optimize(failing, UNIT2, 20, executor=processes, n_workers=2, seed=8)
    with ThreadPoolExecutor(2) as threads:
        with pytest.raises(ValueError, match="reward"):
            optimize(lambda t: float("nan"), UNIT2, 20, executor=threads, seed=8)
        with pytest.raises(TypeError, match="f must return"):
            optimize(lambda t: None, UNIT2, 20, executor=threads, seed=8)


def test_workers_get_copies() -> None:
    def vandal(t: NDArray[np.float64]) -> float:
        r = bowl(t)
        t[:] = 99.0
        return r

    with ThreadPoolExecutor(2) as threads:
        res = optimize(vandal, UNIT2, 30, executor=threads, seed=9)
    np.testing.assert_array_equal(res.optimizer.rewards, [bowl(t) for t in res.optimizer.thetas])


@pytest.mark.parametrize(
    ("kwargs", "name", "value"),
    [
        ({"executor": InlineExecutor(), "n_workers": 0}, "n_workers", 0),
        ({"executor": InlineExecutor(), "n_workers": -2}, "n_workers", -2),
        ({"executor": InlineExecutor(), "n_workers": 1.5}, "n_workers", 1.5),
        ({"n_workers": 2}, "n_workers", 2),
        ({"executor": InlineExecutor(), "n_workers": 2, "batch_size": 4}, "batch_size", 4),
        ({"executor": "pool", "n_workers": 2}, "executor", "pool"),
    ],
)
def test_bad_parallel_options(
    raises_named: Any, kwargs: dict[str, Any], name: str, value: object
) -> None:
    with raises_named(name, value):
        optimize(bowl, UNIT2, 10, seed=0, **kwargs)


def test_one_worker_without_executor_is_allowed() -> None:
    a = optimize(bowl, UNIT2, 20, n_workers=1, seed=1)
    b = optimize(bowl, UNIT2, 20, seed=1)
    assert a.optimizer.to_bytes() == b.optimizer.to_bytes()


# --------------------------------------------------------------------------
# Ray: a real local instance with two CPUs, started once for these tests
# --------------------------------------------------------------------------


@pytest.fixture(scope="module")
def ray_local() -> Iterator[Any]:
    ray = pytest.importorskip("ray")
    # Ray's workers cannot import this test module: send its functions by value.
    ray.cloudpickle.register_pickle_by_value(sys.modules[__name__])
    started = not ray.is_initialized()
    if started:
        ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield ray
    if started:
        ray.shutdown()


def test_rlpf_ray_imports_the_real_ray(ray_local: Any) -> None:
    import rlpf.ray

    assert rlpf.ray.ray is ray_local
    assert callable(ray_local.remote)


@pytest.mark.parametrize("actors", [False, True])
def test_ray_executor_ordered_run_equals_the_reference(ray_local: Any, actors: bool) -> None:
    from rlpf.ray import RayExecutor

    with RayExecutor(actors=actors) as ex:
        assert ex.max_workers == 2  # the cluster's CPUs
        res = ordered_run(ex, 2, n=40)
        unordered = optimize(jittered_bowl, UNIT2, 40, executor=ex, seed=3)
    ref = ordered_run(InlineExecutor(), 2, n=40)
    assert res.optimizer.to_bytes() == ref.optimizer.to_bytes()
    opt = unordered.optimizer
    assert opt.trials == 40
    np.testing.assert_array_equal(opt.rewards, [bowl(t) for t in opt.thetas])


def test_ray_actors_keep_functions_warm_and_tasks_do_not(ray_local: Any) -> None:
    from rlpf.ray import RayExecutor

    counter = CallCounter()
    with RayExecutor(actors=True) as ex:
        warm = [ex.submit(counter, np.zeros(2)).result() for _ in range(6)]
    with RayExecutor(actors=False) as ex:
        cold = [ex.submit(counter, np.zeros(2)).result() for _ in range(4)]
    assert max(warm) >= 3  # the same actor object answered several calls
    assert cold == [1.0] * 4  # every task unpickles a fresh copy
    assert counter.calls == 0  # nothing ran here


def test_ray_executor_errors_and_shutdown(ray_local: Any) -> None:
    from rlpf.ray import RayExecutor

    ex = RayExecutor(max_workers=2, actors=True)
    fut = ex.submit(failing, np.array([0.5, 0.5]))
    with pytest.raises(ValueError, match="trial failed at 0.500"):
        fut.result(timeout=60)
    assert ex.submit(os.getpid).result(timeout=60) != os.getpid()  # ran in a worker
    ex.shutdown()
    with pytest.raises(RuntimeError, match="shutdown"):
        ex.submit(bowl, np.zeros(2))
    with pytest.raises(ValueError, match="max_workers"):
        RayExecutor(max_workers=0)
    with pytest.raises(ValueError, match="num_cpus"):
        RayExecutor(num_cpus=0)


def test_policy_search_on_ray_actors(ray_local: Any) -> None:
    import rlpf.rl
    from rlpf.ray import RayExecutor

    with RayExecutor(actors=True) as ex:
        res = rlpf.rl.policy_search(
            "CartPole-v1", 60, executor=ex, ordered=True, seed=0, seeds="per_theta"
        )
    ref = rlpf.rl.policy_search(
        "CartPole-v1",
        60,
        executor=InlineExecutor(),
        n_workers=2,
        ordered=True,
        seed=0,
        seeds="per_theta",
    )
    assert res.optimizer.to_bytes() == ref.optimizer.to_bytes()
