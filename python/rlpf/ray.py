"""Trials on Ray: :class:`RayExecutor`, a ``concurrent.futures`` Executor over Ray.

Install with ``pip install 'rlpf[ray]'``. The same code runs on one machine
and on a cluster; only ``ray.init`` changes::

    import ray, rlpf, rlpf.rl
    from rlpf.ray import RayExecutor

    ray.init()                                   # this machine
    # ray.init(address="ray://head-node:10001")  # or a multi-machine cluster
    reward = rlpf.rl.EpisodeReturn("CartPole-v1", seeds="per_theta")
    with RayExecutor(actors=True) as ex:         # one warm environment per worker
        res = rlpf.optimize(reward, reward.bounds(), 500, executor=ex, seed=0)

Each submitted call runs as a Ray task (default) or on one of
``max_workers`` actors (``actors=True``). A task unpickles the function on
every call, so an :class:`rlpf.rl.EpisodeReturn` makes its environment
anew each time; an actor keeps every function it has seen, with the
environment it made on its first call, warm for the next ones. The function
is put into the object store once (per function object), not sent with every
call. On a cluster, rlpf must be importable on every node (install it there,
or use a Ray ``runtime_env``).
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from concurrent.futures import Executor, Future, InvalidStateError
from typing import Any

try:
    import ray  # the Ray package, not this module: imports are absolute
except ImportError as exc:  # pragma: no cover - exercised only without the extra
    raise ImportError("rlpf.ray needs Ray: pip install 'rlpf[ray]'") from exc

from ._checks import positive_int

__all__ = ["RayExecutor"]


def _call(fn: Callable[..., Any], args: tuple[Any, ...], kwargs: dict[str, Any]) -> Any:
    return fn(*args, **kwargs)


_task: Any = ray.remote(_call)


class _WorkerActor:
    """An actor that keeps the functions it was sent (and their environments) alive."""

    def __init__(self) -> None:
        self.functions: dict[str, Any] = {}

    def run(self, key: str, boxed: list[Any], args: tuple[Any, ...], kwargs: dict[str, Any]) -> Any:
        fn = self.functions.get(key)
        if fn is None:
            # boxed in a list, so Ray hands over the reference rather than resolving it per call
            fn = self.functions[key] = ray.get(boxed[0])
        return fn(*args, **kwargs)


_Worker: Any = ray.remote(_WorkerActor)


class _RayFuture(Future[Any]):
    """A Future for one Ray call; cancelling it cancels the Ray task where Ray can."""

    def __init__(self, ref: Any) -> None:
        super().__init__()
        self.ref = ref

    def cancel(self) -> bool:
        if not super().cancel():
            return False
        try:
            ray.cancel(self.ref)
        except Exception:  # already finished, or not cancellable (actor tasks on older Ray)
            pass
        return True


class RayExecutor(Executor):
    """A ``concurrent.futures.Executor`` that runs calls as Ray tasks or on Ray actors.

    Ray must be initialised (``ray.init(...)``) before, or it is started
    locally. ``shutdown`` kills the actors; it never shuts Ray down.

    Parameters
    ----------
    max_workers:
        Calls to run at once: the actors made with ``actors=True``, and the
        default ``n_workers`` of :func:`rlpf.optimize`. None: the cluster's
        CPUs divided by ``num_cpus``.
    actors:
        Run calls on ``max_workers`` long-lived actors, each given the next
        call when it has the fewest outstanding; functions (and what they
        cache, such as an environment) stay warm between calls.
    num_cpus:
        CPUs Ray reserves for each call (task) or actor.
    options:
        More Ray options for the tasks or actors (``num_gpus``,
        ``resources``, ``runtime_env``, ...).
    """

    def __init__(
        self,
        max_workers: int | None = None,
        *,
        actors: bool = False,
        num_cpus: float = 1.0,
        options: dict[str, Any] | None = None,
    ) -> None:
        if not (isinstance(num_cpus, (int, float)) and num_cpus > 0):
            raise ValueError(f"num_cpus must be a number > 0, got {num_cpus!r}")
        if not ray.is_initialized():
            ray.init()
        if max_workers is None:
            cpus = float(ray.cluster_resources().get("CPU", 1.0))
            self.max_workers = max(1, int(cpus // num_cpus))
        else:
            self.max_workers = positive_int(max_workers, "max_workers")
        self.actors = bool(actors)
        self._options = {"num_cpus": num_cpus, **(options or {})}
        self._lock = threading.Lock()
        self._shutdown = False
        self._pending: set[_RayFuture] = set()
        # Functions put into the object store, by identity (kept alive: ids stay unique).
        self._functions: dict[int, tuple[Any, Any]] = {}
        self._workers: list[Any] = []
        self._load: list[int] = []
        if self.actors:
            make = _Worker.options(**self._options)
            self._workers = [make.remote() for _ in range(self.max_workers)]
            self._load = [0] * self.max_workers

    def _function_ref(self, fn: Callable[..., Any]) -> Any:
        entry = self._functions.get(id(fn))
        if entry is None or entry[0] is not fn:
            if len(self._functions) >= 16:
                self._functions.pop(next(iter(self._functions)))
            entry = self._functions[id(fn)] = (fn, ray.put(fn))
        return entry[1]

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> Future[Any]:
        """Run ``fn(*args, **kwargs)`` on Ray; returns a ``concurrent.futures.Future``."""
        with self._lock:
            if self._shutdown:
                raise RuntimeError("cannot submit after shutdown")
            fn_ref = self._function_ref(fn)
            if self.actors:
                slot = min(range(len(self._load)), key=self._load.__getitem__)
                self._load[slot] += 1
                ref = self._workers[slot].run.remote(fn_ref.hex(), [fn_ref], args, kwargs)
            else:
                slot = -1
                ref = _task.options(**self._options).remote(fn_ref, args, kwargs)
            future = _RayFuture(ref)
            self._pending.add(future)

        def settle(done: Future[Any]) -> None:
            with self._lock:
                self._pending.discard(future)
                if slot >= 0:
                    self._load[slot] -= 1
            try:
                error = done.exception()
                if error is None:
                    future.set_result(done.result())
                else:
                    future.set_exception(error)
            except InvalidStateError:  # cancelled meanwhile
                pass

        ref.future().add_done_callback(settle)
        return future

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        """Stop accepting calls; optionally cancel pending ones, wait for the rest, kill actors."""
        with self._lock:
            self._shutdown = True
            pending = list(self._pending)
        if cancel_futures:
            for future in pending:
                future.cancel()
        if wait:
            for future in pending:
                if not future.cancelled():
                    try:
                        future.exception()
                    except Exception:
                        pass
        for worker in self._workers:
            ray.kill(worker)
        self._workers = []

    def __repr__(self) -> str:
        kind = "actors" if self.actors else "tasks"
        return f"RayExecutor(max_workers={self.max_workers}, {kind})"
