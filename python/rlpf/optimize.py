"""A one-call driver around the :class:`rlpf.RLPF` ask/tell optimiser.

:func:`optimize` builds an optimiser, runs ``n_trials`` ask -> evaluate ->
tell rounds on a user function and returns an :class:`OptimizeResult`.
Use the class directly when the evaluation loop has to be under your own
control (asynchronous trials, checkpoints between trials, ...).
"""

from __future__ import annotations

import math
import operator
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, SupportsIndex

import numpy as np
from numpy.typing import ArrayLike, NDArray
from tqdm.auto import tqdm

if TYPE_CHECKING:
    from ._rlpf import RLPF

__all__ = ["OptimizeResult", "optimize"]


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
    """

    best_theta: NDArray[np.float64]
    best_reward: float
    n_trials: int
    optimizer: RLPF


def _positive_int(value: object, name: str) -> int:
    """Return ``value`` as an int >= 1 (bools rejected), else raise ValueError naming ``name``."""
    number: int | None = None
    if isinstance(value, SupportsIndex) and not isinstance(value, bool):
        try:
            number = operator.index(value)
        except TypeError:
            number = None
    if number is None or number < 1:
        raise ValueError(f"{name} must be a positive integer, got {value!r}")
    return number


def _scalar_reward(value: object) -> float:
    try:
        return float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise TypeError(f"f must return a real number, got {value!r}") from None


def _evaluate_batch(
    f: Callable[..., Any], thetas: NDArray[np.float64], vectorized: bool
) -> NDArray[np.float64]:
    """Evaluate ``f`` on the rows of ``thetas`` and return rewards of shape ``(k,)``.

    Batched evaluation; a later ``executor=`` / ``n_workers=`` option for
    parallel evaluation belongs here.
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


def optimize(
    f: Callable[..., Any],
    bounds: ArrayLike,
    n_trials: SupportsIndex,
    *,
    batch_size: SupportsIndex | None = None,
    vectorized: bool = False,
    progress: bool = False,
    **options: Any,
) -> OptimizeResult:
    """Maximise (or, with ``maximize=False``, minimise) ``f`` over a box with RLPF.

    Example::

        import numpy as np
        from rlpf.optimize import optimize
        res = optimize(lambda t: -np.sum((t - 0.3) ** 2), [[-1, 1], [-1, 1]], 500, seed=0)
        print(res.best_theta, res.best_reward)
        res.optimizer.save("run.rlpf")  # continue later with rlpf.RLPF.load

    Parameters
    ----------
    f:
        The reward function. It receives one parameter vector, a float64
        ndarray of shape ``(d,)``, and returns a real number. With
        ``vectorized=True`` it receives a ``(k, d)`` array instead and returns
        ``k`` rewards.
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
    progress:
        Show a tqdm progress bar.
    **options:
        Keyword options of :class:`rlpf.RLPF` (``seed``, ``n_explore``,
        ``p_explore``, ``eps0``, ``decay``, ``transform``, ``maximize``, ...).

    Returns
    -------
    OptimizeResult

    Raises
    ------
    ValueError
        For a non-positive or non-integer ``n_trials`` or ``batch_size``,
        ``vectorized=True`` without ``batch_size``, a vectorized ``f``
        returning the wrong shape, invalid ``bounds``/``options`` or a
        non-finite reward returned by ``f``.
    TypeError
        If ``f`` is not callable or does not return a real number.
    """
    from ._rlpf import RLPF

    if not callable(f):
        raise TypeError(f"f must be callable, got {f!r}")
    total = _positive_int(n_trials, "n_trials")
    size: int | None = None
    if batch_size is not None:
        size = _positive_int(batch_size, "batch_size")
    elif vectorized:
        raise ValueError("vectorized=True requires batch_size (an integer >= 1), got None")

    optimizer = RLPF(bounds, **options)

    done = 0
    with tqdm(total=total, disable=not progress, desc="rlpf", unit="trial") as bar:
        while done < total:
            if size is None:
                theta = optimizer.ask()
                optimizer.tell(theta, _scalar_reward(f(theta.copy())))
                k = 1
            else:
                k = min(size, total - done)
                thetas = optimizer.ask(k)
                optimizer.tell(thetas, _evaluate_batch(f, thetas, vectorized))
            done += k
            if progress:
                best = optimizer.best
                if best is not None and math.isfinite(best[1]):
                    bar.set_postfix(best=f"{best[1]:.6g}", refresh=False)
            bar.update(k)

    best = optimizer.best
    assert best is not None  # at least one trial has been told
    best_theta, best_reward = best
    return OptimizeResult(
        best_theta=np.array(best_theta, dtype=np.float64),
        best_reward=float(best_reward),
        n_trials=total,
        optimizer=optimizer,
    )
