"""A one-call driver around the :class:`rlpf.RLPF` ask/tell optimiser.

:func:`optimize` builds an optimiser, runs ``n_trials`` ask -> evaluate ->
tell rounds on a user function and returns an :class:`OptimizeResult`.
With ``executor=`` and ``n_workers=`` the trials run in parallel, any
``concurrent.futures``-style executor keeping ``n_workers`` in flight (see
:func:`optimize`). :mod:`rlpf.online` runs the one-trial-at-a-time loop with
exact checkpoints and failing trials; use the class directly when the
evaluation loop has to be under your own control.
"""

from __future__ import annotations

import collections
import logging
import math
import time
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, wait
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, SupportsIndex

import numpy as np
from numpy.typing import ArrayLike, NDArray
from tqdm.auto import tqdm

from . import _checks
from ._checks import positive_int

if TYPE_CHECKING:
    from concurrent.futures import Executor

    from ._rlpf import RLPF

__all__ = ["OptimizeResult", "Trial", "optimize"]

_log = logging.getLogger(__name__)


@dataclass(frozen=True)
class OptimizeResult:
    """Outcome of :func:`optimize`.

    Attributes
    ----------
    best_theta:
        Parameter vector of the best trial, shape ``(d,)``, float64.
    best_reward:
        Its reward, in the caller's sense: the largest reward, or the
        smallest cost when the optimiser was built with ``maximize=False``.
    n_trials:
        Number of evaluated trials.
    optimizer:
        The :class:`rlpf.RLPF` instance, to inspect (``thetas``,
        ``rewards``), checkpoint (``save``) or continue (``ask``/``tell``).
    success:
        False only when a ``target`` was given and not reached.
    message:
        Why the run stopped: the budget, the target, the time limit, the
        patience or a callback.

    The names of :class:`scipy.optimize.OptimizeResult` are there too:
    ``x`` is ``best_theta``, ``fun`` is ``best_reward`` (a reward when
    maximising, a cost with ``maximize=False``) and ``nfev`` is ``n_trials``.
    """

    best_theta: NDArray[np.float64]
    best_reward: float
    n_trials: int
    optimizer: RLPF
    success: bool = True
    message: str = ""

    @property
    def x(self) -> NDArray[np.float64]:
        """scipy's name of :attr:`best_theta`."""
        return self.best_theta

    @property
    def fun(self) -> float:
        """scipy's name of :attr:`best_reward`."""
        return self.best_reward

    @property
    def nfev(self) -> int:
        """scipy's name of :attr:`n_trials`: the trials evaluated and told."""
        return self.n_trials


@dataclass(frozen=True)
class Trial:
    """One told trial, as a callback of :func:`optimize` receives it.

    ``number`` counts the told trials of the run from 0; ``theta`` is a copy
    of the parameter vector and ``reward`` what ``f`` returned for it.
    """

    number: int
    theta: NDArray[np.float64]
    reward: float


Callback = Callable[["RLPF", Trial], Any]


class _StopRules:
    """The stop rules of :func:`optimize`, checked after every told trial."""

    def __init__(
        self,
        optimizer: RLPF,
        total: int,
        callbacks: list[Callback],
        target: float | None,
        max_time: float | None,
        patience: int | None,
    ) -> None:
        self.optimizer = optimizer
        self.total = total
        self.callbacks = callbacks
        self.target = target
        self.max_time = max_time
        self.patience = patience
        self.maximize = bool(optimizer.maximize)
        self.start = time.monotonic()
        self.told = 0
        self.best = -math.inf if self.maximize else math.inf
        self.since_best = 0
        self.reached = False
        self.stopped = False  # the first reason to stop is the one reported
        self.message = f"n_trials={total} trials told"
        self.every = max(1, total // 10)
        self.word = "reward" if self.maximize else "cost"

    def remaining(self) -> float | None:
        """Seconds left under ``max_time`` (None: no limit)."""
        if self.max_time is None:
            return None
        return max(0.0, self.max_time - (time.monotonic() - self.start))

    def stop(self, message: str) -> bool:
        if not self.stopped:
            self.stopped = True
            self.message = message
        return True

    def out_of_time(self) -> bool:
        left = self.remaining()
        if left is not None and left <= 0.0:
            return self.stop(f"max_time={self.max_time:g} s reached after {self.told} trials")
        return False

    def after(self, theta: NDArray[np.float64], reward: float) -> bool:
        """Account for one told trial; True when the run must stop."""
        number = self.told
        self.told += 1
        better = reward > self.best if self.maximize else reward < self.best
        if better:
            self.best = reward
            self.since_best = 0
            _log.debug("trial %d: new best %s %.6g", number, self.word, reward)
        else:
            self.since_best += 1
        if self.told % self.every == 0:
            _log.info(
                "%d/%d trials, best %s %.6g, %.1f s",
                self.told,
                self.total,
                self.word,
                self.best,
                time.monotonic() - self.start,
            )
        stop = False
        if self.callbacks:
            trial = Trial(number=number, theta=np.array(theta, dtype=np.float64), reward=reward)
            for callback in self.callbacks:
                if callback(self.optimizer, trial):
                    name = getattr(callback, "__name__", repr(callback))
                    stop = self.stop(f"stopped by callback {name} after {self.told} trials")
                    break
        if self.target is not None:
            hit = self.best >= self.target if self.maximize else self.best <= self.target
            if hit and not self.reached:
                self.reached = True
                stop = self.stop(f"target={self.target:g} reached after {self.told} trials")
        if self.patience is not None and self.since_best >= self.patience:
            stop = self.stop(
                f"patience={self.patience}: no better reward in the last "
                f"{self.since_best} trials (after {self.told} trials)"
            )
        if self.told < self.total and self.out_of_time():
            stop = True
        return stop


def _scalar_reward(value: object) -> float:
    try:
        return float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise TypeError(f"f must return a real number, got {value!r}") from None


def _evaluate_batch(
    f: Callable[..., Any], thetas: NDArray[np.float64], vectorized: bool
) -> NDArray[np.float64]:
    """Evaluate ``f`` on the rows of ``thetas`` and return rewards of shape ``(k,)``.

    Batched evaluation in the calling thread (the executor path asks one
    trial at a time instead, see :func:`_run_parallel`).
    """
    # f gets copies: an f that modifies its argument must not change what is told.
    if vectorized:
        rewards = np.asarray(f(thetas.copy()), dtype=np.float64)
        if rewards.shape != (thetas.shape[0],):
            raise ValueError(
                f"vectorized f must return shape ({thetas.shape[0]},) for thetas of "
                f"shape {thetas.shape}, got shape {rewards.shape}"
            )
        return rewards
    return np.array([_scalar_reward(f(theta.copy())) for theta in thetas], dtype=np.float64)


def _worker_count(executor: Executor | None, n_workers: SupportsIndex | None) -> int | None:
    """Trials to keep in flight, or None for the sequential loop."""
    if executor is None:
        if n_workers is None:
            return None
        k = positive_int(n_workers, "n_workers")
        if k > 1:
            raise ValueError(
                f"n_workers={k} needs an executor (executor=...) to run the trials on, got None"
            )
        return None
    if not callable(getattr(executor, "submit", None)):
        raise ValueError(f"executor must have a submit(fn, *args) method, got {executor!r}")
    if n_workers is not None:
        return positive_int(n_workers, "n_workers")
    for name in ("max_workers", "_max_workers"):  # concurrent.futures pools, RayExecutor
        limit = getattr(executor, name, None)
        if isinstance(limit, int) and not isinstance(limit, bool) and limit >= 1:
            return limit
    raise ValueError(f"n_workers: give the trials to keep in flight for {executor!r}, got None")


def _run_parallel(
    optimizer: RLPF,
    f: Callable[..., Any],
    total: int,
    executor: Executor,
    k: int,
    ordered: bool,
    on_told: Callable[[NDArray[np.float64], float], bool],
    remaining: Callable[[], float | None],
) -> int:
    """Keep ``k`` trials of ``f`` in flight on ``executor`` and tell each result.

    An ask needs only the particles told so far, so there is no generation
    barrier: a finished trial is told and replaced by a new ask at once.
    Ordered: the oldest trial is told first, then one new trial is asked, so
    the sequence of asks and tells does not depend on timing. ``on_told``
    returns True to stop (a stop rule); ``remaining`` bounds each wait by the
    time left. Returns the number of told trials.
    """
    # Insertion order is submission order; the value is the θ that was asked.
    in_flight: collections.OrderedDict[Future[Any], NDArray[np.float64]] = collections.OrderedDict()
    submitted = told = 0

    def submit() -> None:
        nonlocal submitted
        theta = optimizer.ask()
        # f gets a copy: a worker (thread) that modifies it must not change what is told.
        in_flight[executor.submit(f, theta.copy())] = theta
        submitted += 1

    try:
        while submitted < min(k, total):
            submit()
        while told < total:
            waiting = [next(iter(in_flight))] if ordered else list(in_flight)
            done, _ = wait(waiting, timeout=remaining(), return_when=FIRST_COMPLETED)
            if not done:
                return told  # max_time passed while waiting
            # results that arrived together are told in submission order
            ready = [fut for fut in in_flight if fut in done]
            for fut in ready:
                reward = _scalar_reward(fut.result())  # raises f's error
                theta = in_flight.pop(fut)
                optimizer.tell(theta, reward)
                told += 1
                if on_told(theta, reward):
                    return told
                if ordered and submitted < total:
                    submit()
            while not ordered and submitted < total and len(in_flight) < k:
                submit()
        return told
    finally:
        for fut in in_flight:
            fut.cancel()


def optimize(
    f: Callable[..., Any],
    bounds: ArrayLike,
    n_trials: SupportsIndex,
    *,
    batch_size: SupportsIndex | None = None,
    vectorized: bool = False,
    executor: Executor | None = None,
    n_workers: SupportsIndex | None = None,
    ordered: bool = False,
    progress: bool = False,
    callbacks: Callback | Sequence[Callback] | None = None,
    target: float | None = None,
    max_time: float | None = None,
    patience: SupportsIndex | None = None,
    **options: Any,
) -> OptimizeResult:
    """Maximise (or, with ``maximize=False``, minimise) ``f`` over a box with RLPF.

    Example::

        import numpy as np
        from rlpf.optimize import optimize
        res = optimize(lambda t: -np.sum((t - 0.3) ** 2), [[-1, 1], [-1, 1]], 500, seed=0)
        print(res.best_theta, res.best_reward)
        res.optimizer.save("run.rlpf")  # continue later with rlpf.RLPF.load

    In parallel, on any ``concurrent.futures``-style executor (the guard lets
    spawned worker processes import the script without starting pools of their own)::

        from concurrent.futures import ProcessPoolExecutor
        from rlpf.optimize import optimize
        if __name__ == "__main__":
            with ProcessPoolExecutor(4) as ex:
                res = optimize(f, bounds, 200, executor=ex, n_workers=4, seed=0)

    Parameters
    ----------
    f:
        The reward function. It receives one parameter vector, a float64
        ndarray of shape ``(d,)``, and returns a real number. With
        ``vectorized=True`` it receives a ``(k, d)`` array instead and returns
        ``k`` rewards. With an executor it must be picklable if the executor
        sends it to other processes (a module-level function, a
        :class:`functools.partial` of one, an :class:`rlpf.rl.EpisodeReturn`).
    bounds:
        ``(d, 2)`` array-like of ``[low, high]`` rows.
    n_trials:
        Number of trials (evaluated parameter vectors), a positive integer.
    batch_size:
        ``None`` (default) asks and tells one trial at a time, as in the
        paper's Algorithm 1. An integer ``k`` asks ``k`` parameter vectors at
        once and tells them together (the last batch may be shorter).
    vectorized:
        Call ``f`` once per batch with a ``(k, d)`` array; requires
        ``batch_size``.
    executor:
        Run the trials on this executor: anything with
        ``submit(fn, theta) -> Future``, such as
        :class:`concurrent.futures.ProcessPoolExecutor`, a Dask
        ``Client.get_executor()`` or :class:`rlpf.ray.RayExecutor`. The
        executor is used, not shut down. ``n_workers`` trials are kept in
        flight; every finished trial is told at once and replaced by a new
        ask. There is no generation barrier: an ask needs only the particles
        told so far.
    n_workers:
        Trials in flight (default: the executor's ``max_workers``). Without
        an executor only 1 (the sequential loop) is allowed.
    ordered:
        How results are told with an executor, and what that means for
        reproducibility.

        ``False`` (default): in the order they complete, which keeps every
        worker busy. Which particles exist when each θ is asked then depends
        on timing, so two runs with the same seed generally differ (each
        told pair is still ⟨θ, f(θ)⟩, and ``optimizer.thetas``/``rewards``
        record the order used, so a finished run saves and continues
        exactly).

        ``True``: in submission order. The first ``n_workers`` θ are asked,
        then the run alternates "tell the oldest result, ask one more".
        Every ask therefore sees exactly the results of all trials but the
        ``n_workers − 1`` still in flight, whatever the timing, the executor
        or the number of machines: the same seed gives a bit-identical run,
        and with ``n_workers=1`` exactly the sequential loop. It is not the
        sequential loop for ``n_workers > 1`` (each ask sees fewer results),
        and a slow trial holds back the telling of later ones, so workers
        may idle when trial durations vary.
    progress:
        Show a tqdm progress bar.
    callbacks:
        A callable, or a sequence of them, called after every told trial as
        ``callback(optimizer, trial)`` with the :class:`rlpf.RLPF` and a
        :class:`Trial` (``number``, ``theta``, ``reward``). A truthy return
        stops the run. In batches, each row is passed in turn after the
        batch is told.
    target:
        Stop as soon as the best reward reaches ``target`` (>= when
        maximising, <= for a cost with ``maximize=False``). The result's
        ``success`` says whether it was reached.
    max_time:
        Seconds of wall time: no trial is asked after they pass, and with an
        executor the wait for results ends then. A running ``f`` is not
        interrupted.
    patience:
        Stop after ``patience`` told trials in a row without a better reward.
    **options:
        Keyword options of :class:`rlpf.RLPF` (``seed``, ``n_explore``,
        ``p_explore``, ``eps0``, ``decay``, ``transform``, ``maximize``, ...).

    Returns
    -------
    OptimizeResult
        With ``n_trials`` (``nfev``) the trials told, fewer than the budget
        when a stop rule ended the run; with an executor, trials still in
        flight at the stop are cancelled where the executor allows and are
        not told.

    Progress is logged to the ``rlpf.optimize`` logger: every tenth of the
    budget and a summary at the end at INFO, every new best at DEBUG.

    Raises
    ------
    ValueError
        For a non-positive or non-integer ``n_trials``, ``batch_size`` or
        ``n_workers`` or ``patience``, a non-finite ``target``, a
        non-positive ``max_time``, ``callbacks`` that are not callable,
        ``vectorized=True`` without ``batch_size``,
        ``batch_size`` with an executor, ``n_workers > 1`` without one, a
        vectorized ``f`` returning the wrong shape, invalid
        ``bounds``/``options`` or a non-finite reward returned by ``f``.
    TypeError
        If ``f`` is not callable or does not return a real number.
    Exception
        Whatever ``f`` raises (with an executor: the future's exception);
        trials still in flight are cancelled where the executor allows.
    """
    from ._rlpf import RLPF

    if not callable(f):
        raise TypeError(f"f must be callable, got {f!r}")
    total = positive_int(n_trials, "n_trials")
    size: int | None = None
    if batch_size is not None:
        size = positive_int(batch_size, "batch_size")
    elif vectorized:
        raise ValueError("vectorized=True requires batch_size (an integer >= 1), got None")
    workers = _worker_count(executor, n_workers)
    if executor is not None and size is not None:
        raise ValueError(
            f"batch_size={size} cannot be combined with an executor (trials are asked one at a "
            "time as workers free up); pass batch_size=None"
        )

    hooks = _checks.callables(callbacks, "callbacks")
    goal = None if target is None else _checks.finite_real(target, "target")
    limit = None if max_time is None else _checks.positive_real(max_time, "max_time")
    wait_for = _checks.optional_positive_int(patience, "patience")

    optimizer = RLPF(bounds, **options)
    rules = _StopRules(optimizer, total, hooks, goal, limit, wait_for)

    done = 0
    with tqdm(total=total, disable=not progress, desc="rlpf", unit="trial") as bar:

        def advanced(k: int) -> None:
            nonlocal done
            done += k
            if progress:
                best = optimizer.best
                if best is not None and math.isfinite(best[1]):
                    bar.set_postfix(best=f"{best[1]:.6g}", refresh=False)
            bar.update(k)

        def told_one(theta: NDArray[np.float64], reward: float) -> bool:
            advanced(1)
            return rules.after(theta, reward)

        if executor is not None and workers is not None:
            _run_parallel(
                optimizer, f, total, executor, workers, bool(ordered), told_one, rules.remaining
            )
            if done < total and not rules.stopped and limit is not None:  # waited to max_time
                rules.stop(f"max_time={limit:g} s reached after {done} trials")
            stopped = True
        else:
            stopped = False
        while not stopped and done < total:
            if size is None:
                theta = optimizer.ask()
                reward = _scalar_reward(f(theta.copy()))
                optimizer.tell(theta, reward)
                stopped = told_one(theta, reward)
            else:
                k = min(size, total - done)
                thetas = optimizer.ask(k)
                rewards = _evaluate_batch(f, thetas, vectorized)
                optimizer.tell(thetas, rewards)
                for theta, reward in zip(thetas, rewards):
                    stopped = told_one(theta, float(reward)) or stopped

    best = optimizer.best
    assert best is not None  # at least one trial has been told
    best_theta, best_reward = best
    success = goal is None or rules.reached
    _log.info(
        "%s; best %s %.6g at %s; %.2f s",
        rules.message,
        rules.word,
        best_reward,
        np.array2string(np.asarray(best_theta), precision=6),
        time.monotonic() - rules.start,
    )
    return OptimizeResult(
        best_theta=np.array(best_theta, dtype=np.float64),
        best_reward=float(best_reward),
        n_trials=done,
        optimizer=optimizer,
        success=success,
        message=rules.message,
    )
