"""Benchmark reward functions from the RLPF paper.

The two synthetic problems of Section 7 of "Direct Policy Search Reinforcement
Learning based on Particle Filtering", written as plain numpy functions so
they can be handed straight to :class:`rlpf.RLPF` (ask/tell) or to
:func:`rlpf.optimize.optimize`.

Every function here takes either

* a single parameter vector of shape ``(d,)`` and returns a Python ``float``,
* or a batch of shape ``(n, d)`` and returns a float64 array of shape ``(n,)``.

Anything else (a scalar, a vector of the wrong length, a 3-D array,
non-numeric input) raises :class:`ValueError` naming the argument and the
value. Rewards are meant to be *maximised*.

The paper does not state the domains it used; the ``*_BOUNDS`` constants
below are the defaults chosen here and are documented with each function.

Example
-------
>>> import numpy as np
>>> from rlpf import problems
>>> problems.paper_1d(np.array([0.0]))
1.55
>>> problems.paper_2d(np.array([[25.0, 3.0], [0.0, 0.0]]))
array([1000.,  375.])
"""

from __future__ import annotations

from typing import Final

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "HIMMELBLAU_BOUNDS",
    "HIMMELBLAU_MAX_VALUE",
    "HIMMELBLAU_OPTIMA",
    "PAPER_1D_BOUNDS",
    "PAPER_1D_MAX_THETA",
    "PAPER_1D_MAX_VALUE",
    "PAPER_1D_WIDE_BOUNDS",
    "PAPER_1D_WIDE_MAX_THETA",
    "PAPER_1D_WIDE_MAX_VALUE",
    "PAPER_2D_BOUNDS",
    "PAPER_2D_MAX_VALUE",
    "PAPER_2D_OPTIMAL_THETA1",
    "himmelblau",
    "paper_1d",
    "paper_2d",
]

# --------------------------------------------------------------------------
# 1-D problem (Figure 1 / Figure 2 of the paper)
# --------------------------------------------------------------------------

_P1_OFFSET: Final = 1.55
_P1_AMPLITUDES: Final = np.array([0.3, 0.4, 0.2, 0.14, 0.08, 0.08], dtype=np.float64)
_P1_FREQUENCIES: Final = np.array([2.7, 4.5, 8.7, 20.0, 30.0, 50.0], dtype=np.float64)
_P1_AMPLITUDES.flags.writeable = False
_P1_FREQUENCIES.flags.writeable = False

#: Default search box of :func:`paper_1d`, shape ``(1, 2)``. The paper gives
#: no domain; ``[0, 5]`` shows the landscape of its Figure 1 (30 local maxima).
PAPER_1D_BOUNDS: Final = ((0.0, 5.0),)

#: A wider box for :func:`paper_1d` with many more local optima (63 local
#: maxima, and a slightly higher global maximum than on ``[0, 5]``).
PAPER_1D_WIDE_BOUNDS: Final = ((0.0, 10.0),)

# Global maxima of paper_1d, computed once with a grid of 2,000,001 points
# over the box followed by Newton refinement on R'(theta) = 0 (the test-suite
# recomputes and checks them).

#: Location of the global maximum of :func:`paper_1d` on ``PAPER_1D_BOUNDS``.
PAPER_1D_MAX_THETA: Final = 3.1778889961899437
#: Value of the global maximum of :func:`paper_1d` on ``PAPER_1D_BOUNDS``.
PAPER_1D_MAX_VALUE: Final = 2.5277135773578143
#: Location of the global maximum of :func:`paper_1d` on ``PAPER_1D_WIDE_BOUNDS``.
PAPER_1D_WIDE_MAX_THETA: Final = 7.332460997015522
#: Value of the global maximum of :func:`paper_1d` on ``PAPER_1D_WIDE_BOUNDS``.
PAPER_1D_WIDE_MAX_VALUE: Final = 2.5455495989024066

# --------------------------------------------------------------------------
# 2-D problem (eq. 2, Figure 3 / Figure 4 of the paper)
# --------------------------------------------------------------------------

#: Default search box of :func:`paper_2d`, shape ``(2, 2)``. The paper gives
#: no domain; ``[-50, 50]^2`` is the natural one for eq. (2): both optimal
#: lines lie in the middle of their half of the box.
PAPER_2D_BOUNDS: Final = ((-50.0, 50.0), (-50.0, 50.0))
#: Maximum value of :func:`paper_2d` (reached on the lines theta1 = +-25).
PAPER_2D_MAX_VALUE: Final = 1000.0
#: The two values of theta1 where :func:`paper_2d` is maximal (any theta2).
PAPER_2D_OPTIMAL_THETA1: Final = (-25.0, 25.0)


def _as_points(theta: ArrayLike, dim: int, name: str = "theta") -> tuple[NDArray[np.float64], bool]:
    """Return ``theta`` as an ``(n, dim)`` float64 array and whether it was a single vector."""
    try:
        arr = np.asarray(theta, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(
            f"{name} must be a real array of shape ({dim},) or (n, {dim}), got {theta!r}"
        ) from exc
    if arr.ndim == 1 and arr.shape[0] == dim:
        return arr.reshape(1, dim), True
    if arr.ndim == 2 and arr.shape[1] == dim:
        return arr, False
    raise ValueError(
        f"{name} must have shape ({dim},) or (n, {dim}), got shape {arr.shape}: {theta!r}"
    )


def _finish(values: NDArray[np.float64], single: bool) -> float | NDArray[np.float64]:
    return float(values[0]) if single else values


def paper_1d(theta: ArrayLike) -> float | NDArray[np.float64]:
    r"""Synthetic 1-D reward with many local optima (Figure 1 of the paper).

    .. math::

        R(\theta) = 1.55 + 0.3 \sin(2.7\theta) + 0.4 \sin(4.5\theta)
                   + 0.2 \sin(8.7\theta) + 0.14 \sin(20\theta)
                   + 0.08 \sin(30\theta) + 0.08 \sin(50\theta)

    Domain: the paper gives none. The default here is ``PAPER_1D_BOUNDS =
    ((0.0, 5.0),)`` (30 local maxima); ``PAPER_1D_WIDE_BOUNDS = ((0.0,
    10.0),)`` is a wider box with many more local optima (63). The function
    is defined (and bounded, in ``[0.35, 2.75]``) on the whole real line.

    Optima: the global maximum on ``[0, 5]`` is ``PAPER_1D_MAX_VALUE``
    (about 2.52771) at ``PAPER_1D_MAX_THETA`` (about 3.17789); on ``[0, 10]``
    it is ``PAPER_1D_WIDE_MAX_VALUE`` (about 2.54555) at
    ``PAPER_1D_WIDE_MAX_THETA`` (about 7.33246).

    Parameters
    ----------
    theta:
        Shape ``(1,)`` for one point, or ``(n, 1)`` for a batch.

    Returns
    -------
    float or ndarray
        A float for a single point, a float64 array of shape ``(n,)`` for a
        batch.

    Raises
    ------
    ValueError
        If ``theta`` is not numeric or has another shape.
    """
    points, single = _as_points(theta, 1)
    values = _P1_OFFSET + np.sin(points * _P1_FREQUENCIES) @ _P1_AMPLITUDES
    return _finish(np.asarray(values, dtype=np.float64), single)


def paper_2d(theta: ArrayLike) -> float | NDArray[np.float64]:
    r"""2-D reward with two lines of optimal policies (eq. 2 of the paper).

    .. math::

        R(\theta) = 1000 - \min(|\theta_1 + 25|, |\theta_1 - 25|)^2

    ``theta_2`` has no influence on the reward.

    Domain: the paper gives none. The default here is ``PAPER_2D_BOUNDS =
    ((-50.0, 50.0), (-50.0, 50.0))``, the natural box for eq. (2).

    Optima: the maximum ``PAPER_2D_MAX_VALUE = 1000`` is reached on the two
    lines ``theta_1 = -25`` and ``theta_1 = +25`` (``PAPER_2D_OPTIMAL_THETA1``)
    for every ``theta_2``. On the default box the minimum is 375, at
    ``theta_1`` in ``{-50, 0, 50}``.

    Parameters
    ----------
    theta:
        Shape ``(2,)`` for one point, or ``(n, 2)`` for a batch.

    Returns
    -------
    float or ndarray
        A float for a single point, a float64 array of shape ``(n,)`` for a
        batch.

    Raises
    ------
    ValueError
        If ``theta`` is not numeric or has another shape.
    """
    points, single = _as_points(theta, 2)
    t1 = points[:, 0]
    dist = np.minimum(np.abs(t1 + 25.0), np.abs(t1 - 25.0))
    values = PAPER_2D_MAX_VALUE - dist * dist
    return _finish(np.asarray(values, dtype=np.float64), single)


# --------------------------------------------------------------------------
# A multimodal benchmark with known optima (CEC 2013 niching, F4)
# --------------------------------------------------------------------------

HIMMELBLAU_BOUNDS: Final = ((-6.0, 6.0), (-6.0, 6.0))
HIMMELBLAU_MAX_VALUE: Final = 200.0
HIMMELBLAU_OPTIMA: Final = np.array(
    [[3.0, 2.0], [-2.805118, 3.131312], [-3.779310, -3.283186], [3.584428, -1.848126]]
)
HIMMELBLAU_OPTIMA.flags.writeable = False


def himmelblau(theta: ArrayLike) -> float | NDArray[np.float64]:
    r"""Himmelblau's function, maximised: four global optima far apart.

    .. math::

        R(\theta) = 200 - (\theta_1^2 + \theta_2 - 11)^2 - (\theta_1 + \theta_2^2 - 7)^2

    As F4 of the CEC 2013 niching benchmark (Li, Engelbrecht & Epitropakis
    2013): on ``HIMMELBLAU_BOUNDS = [-6, 6]^2`` the maximum
    ``HIMMELBLAU_MAX_VALUE = 200`` is reached at the four rows of
    ``HIMMELBLAU_OPTIMA`` (to 6 decimals). Shapes and errors as for
    :func:`paper_2d`.
    """
    points, single = _as_points(theta, 2)
    a, b = points[:, 0], points[:, 1]
    values = HIMMELBLAU_MAX_VALUE - (a * a + b - 11.0) ** 2 - (a + b * b - 7.0) ** 2
    return _finish(np.asarray(values, dtype=np.float64), single)
