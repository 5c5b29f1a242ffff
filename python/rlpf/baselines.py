"""The paper's baselines, GRS and PoWER, with the ask/tell interface of :class:`rlpf.RLPF`.

Section 7 of "Direct Policy Search Reinforcement Learning based on Particle
Filtering" compares RLPF with two policy-search methods:

- :class:`GRS`, global random sampling in Θ (Figure 2 and the GRS reference
  row of the 2-D experiment). It is RLPF's degenerate case P_explore ≡ 1.
- :class:`PoWER`, Policy learning by Weighting Exploration with the Returns
  (Kober & Peters 2009), a local EM-based method, run with random restarts
  (Figure 4: 25 restarts × 80 trials).

Both speak the same protocol as :class:`rlpf.RLPF`::

    >>> from rlpf.baselines import GRS, PoWER
    >>> from rlpf.problems import paper_2d, PAPER_2D_BOUNDS
    >>> opt = PoWER(PAPER_2D_BOUNDS, seed=0)
    >>> for _ in range(160):
    ...     theta = opt.ask()
    ...     opt.tell(theta, paper_2d(theta))
    >>> len(opt), opt.initial_policies.shape
    (160, (2, 2))

``ask()`` returns a float64 array of shape ``(d,)``, ``ask(n)`` one of
shape ``(n, d)``; ``tell(theta, reward)`` takes one θ and a float, or
``(m, d)`` thetas and ``m`` rewards. Rewards are maximised. ``thetas`` and
``rewards`` hold what was told, in order; ``best`` is the best told
``(theta, reward)`` or None; ``len(opt)`` counts told trials and
``opt.trials`` asked ones. The same seed and the same calls give the same
numbers. Bad input raises :class:`ValueError` naming the argument and the
value, and a rejected tell changes nothing.
"""

from __future__ import annotations

import bisect
import math
from typing import SupportsIndex

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._checks import integer

__all__ = ["GRS", "PoWER"]

Array = NDArray[np.float64]


# ------------------------------------------------------------------ validation


def _as_bounds(bounds: ArrayLike) -> Array:
    """``bounds`` as a ``(d, 2)`` float64 array of finite ``low < high`` rows, else ValueError."""
    try:
        arr = np.array(bounds, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"bounds must be a real array of shape (d, 2), got {bounds!r}") from exc
    if arr.ndim != 2 or arr.shape[1] != 2 or arr.shape[0] == 0:
        raise ValueError(f"bounds must have shape (d, 2) with d >= 1, got shape {arr.shape}")
    for i, (low, high) in enumerate(arr):
        if not (math.isfinite(low) and math.isfinite(high) and low < high):
            raise ValueError(f"bounds[{i}] must be finite with low < high, got [{low!r}, {high!r}]")
    arr.flags.writeable = False
    return arr


def _as_seed(seed: object) -> int:
    if seed is None:
        # Like rlpf.RLPF: None draws a seed from the OS; opt.seed reads it back.
        return int(np.random.SeedSequence().entropy % (1 << 64))  # type: ignore[operator]
    return integer(seed, "seed", 0)


def _as_positive(value: object, name: str) -> float:
    try:
        number = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        number = math.nan
    if not (math.isfinite(number) and number > 0.0):
        raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
    return number


def _as_scale(value: ArrayLike, dim: int, name: str) -> Array:
    """A positive finite scale, scalar or one per dimension, as a ``(dim,)`` array."""
    try:
        arr = np.array(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a number > 0 or {dim} of them, got {value!r}") from exc
    if arr.ndim == 0:
        arr = np.full(dim, float(arr))
    if arr.shape != (dim,):
        raise ValueError(f"{name} must be a number > 0 or {dim} of them, got {value!r}")
    for x in arr:
        if not (math.isfinite(x) and x > 0.0):
            raise ValueError(f"{name} must be finite and > 0, got {x!r} in {value!r}")
    return arr


def _reflect(x: Array, low: Array, high: Array) -> Array:
    """Fold ``x`` into ``[low, high]`` by mirroring at the bounds (any overshoot)."""
    if np.all((x >= low) & (x <= high)):
        return x
    width = high - low
    y = np.mod(x - low, 2.0 * width)
    y = np.where(y > width, 2.0 * width - y, y)
    return np.asarray(np.minimum(np.maximum(low + y, low), high), dtype=np.float64)


# ------------------------------------------------------------------ shared ask/tell core


class _Baseline:
    """Storage and input checks shared by the baselines (mirrors :class:`rlpf.RLPF`)."""

    def __init__(self, bounds: ArrayLike, seed: object) -> None:
        self._bounds = _as_bounds(bounds)
        self._low = np.array(self._bounds[:, 0])
        self._high = np.array(self._bounds[:, 1])
        self._seed = _as_seed(seed)
        self._rng = np.random.default_rng(self._seed)
        d = self._d = int(self._bounds.shape[0])
        self._thetas = np.empty((64, d))
        self._rewards = np.empty(64)
        self._n = 0
        self._trials = 0
        self._best: int | None = None

    # -- protocol -------------------------------------------------------------

    def ask(self, n: SupportsIndex | None = None) -> Array:
        """One θ of shape ``(d,)``, or with ``n`` an ``(n, d)`` array of θ, inside the bounds."""
        if n is None:
            self._trials += 1
            return self._draw(1)[0]
        count = integer(n, "n", 1)
        self._trials += count
        return self._draw(count)

    def tell(self, theta: ArrayLike, reward: ArrayLike) -> None:
        """Record trials: one θ ``(d,)`` with a float, or ``(m, d)`` thetas with ``m`` rewards."""
        thetas, rewards = self._check(theta, reward)
        for t, r in zip(thetas, rewards):
            self._before_tell()
            self._append(t, float(r))
            self._observe()

    def __len__(self) -> int:
        return self._n

    def __repr__(self) -> str:
        return f"{type(self).__name__}(dim={self.dim}, told={self._n}, seed={self._seed})"

    @property
    def dim(self) -> int:
        """d, the number of policy parameters."""
        return self._d

    @property
    def bounds(self) -> Array:
        """Θ as a ``(d, 2)`` array of ``[low, high]`` rows (a copy)."""
        return np.array(self._bounds)

    @property
    def seed(self) -> int:
        """The seed in use (drawn from the OS when None was given)."""
        return self._seed

    @property
    def trials(self) -> int:
        """Number of θ handed out by ``ask``."""
        return self._trials

    @property
    def thetas(self) -> Array:
        """Told θ, shape ``(len, d)``, in tell order (a copy)."""
        return np.array(self._thetas[: self._n])

    @property
    def rewards(self) -> Array:
        """Told rewards, shape ``(len,)``, in tell order (a copy)."""
        return np.array(self._rewards[: self._n])

    @property
    def best(self) -> tuple[Array, float] | None:
        """``(theta, reward)`` of the best told trial (the first of equals), or None."""
        if self._best is None:
            return None
        return np.array(self._thetas[self._best]), float(self._rewards[self._best])

    # -- hooks ----------------------------------------------------------------

    def _draw(self, count: int) -> Array:
        raise NotImplementedError

    def _before_tell(self) -> None:
        """Called before each told trial is stored."""

    def _observe(self) -> None:
        """Called after each told trial (the newest is at index ``self._n - 1``)."""

    # -- helpers --------------------------------------------------------------

    def _check(self, theta: ArrayLike, reward: ArrayLike) -> tuple[Array, Array]:
        """Validate a whole tell before anything is stored, so a bad batch changes nothing."""
        d = self._d
        try:
            t = np.asarray(theta, dtype=np.float64)
            r = np.asarray(reward, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise ValueError(
                f"theta and reward must be real arrays, got theta={theta!r}, reward={reward!r}"
            ) from exc
        if t.shape == (d,) and r.ndim == 0:
            t, r = t.reshape(1, d), r.reshape(1)
        elif not (t.ndim == 2 and t.shape[1] == d and r.shape == (t.shape[0],)):
            raise ValueError(
                f"theta must have shape ({d},) with a scalar reward, or (m, {d}) with rewards "
                f"of shape (m,); got theta shape {t.shape} and reward shape {r.shape}"
            )
        if not np.isfinite(r).all():
            raise ValueError(f"reward must be finite, got {r[~np.isfinite(r)][0]!r}")
        if not ((t >= self._low).all() and (t <= self._high).all()):  # also catches NaN
            outside = ~((t >= self._low) & (t <= self._high))
            row, col = np.argwhere(outside)[0]
            raise ValueError(
                f"theta[{col}] must lie in the bounds [{self._low[col]!r}, "
                f"{self._high[col]!r}], got {t[row, col]!r}"
            )
        return t, r

    def _append(self, theta: Array, reward: float) -> None:
        if self._n == self._rewards.shape[0]:
            # Amortised O(1) appends: double the room.
            self._thetas = np.concatenate([self._thetas, np.empty_like(self._thetas)])
            self._rewards = np.concatenate([self._rewards, np.empty_like(self._rewards)])
        self._thetas[self._n] = theta
        self._rewards[self._n] = reward
        if self._best is None or reward > self._rewards[self._best]:
            self._best = self._n
        self._n += 1


# ------------------------------------------------------------------ GRS


class GRS(_Baseline):
    """Global random sampling: every θ is drawn uniformly from Θ.

    The paper's baseline for Figure 2 (Section 7) and the degenerate case of
    Algorithm 1 with P_explore(n) ≡ 1 (line 7, θ_n ~ U(Θ), at every trial);
    the test-suite checks that both draw from the same distribution. Told
    rewards do not influence the draws; they are stored so that ``best``,
    ``thetas`` and ``rewards`` read as for :class:`rlpf.RLPF`.

    Example::

        from rlpf.baselines import GRS
        from rlpf.problems import paper_1d
        opt = GRS([[0.0, 5.0]], seed=0)
        for _ in range(100):
            theta = opt.ask()
            opt.tell(theta, paper_1d(theta))
        print(opt.best)

    Parameters
    ----------
    bounds:
        Θ, a ``(d, 2)`` array-like of finite ``[low, high]`` rows, low < high.
    seed:
        An int >= 0, or None to draw one from the OS (read back as ``seed``).
    """

    def __init__(self, bounds: ArrayLike, *, seed: int | None = None) -> None:
        super().__init__(bounds, seed)
        self._block = np.empty((0, self._d))
        self._next = 0

    def _draw(self, count: int) -> Array:
        # Uniforms come in blocks (one generator call per 256 trials instead of per trial);
        # the sequence of θ is the same however the asks are batched.
        rows = []
        while count > 0:
            if self._next == self._block.shape[0]:
                self._block = self._rng.random((max(256, count), self._d))
                self._next = 0
            take = min(count, self._block.shape[0] - self._next)
            rows.append(self._block[self._next : self._next + take])
            self._next += take
            count -= take
        u = rows[0] if len(rows) == 1 else np.concatenate(rows)
        # low + u·width stays below high for u < 1, except by rounding: clamp it.
        return np.minimum(self._low + u * (self._high - self._low), self._high)


# ------------------------------------------------------------------ PoWER


class PoWER(_Baseline):
    r"""PoWER, episodic and return-weighted, with random restarts (the paper's Figure 4).

    PoWER (Kober & Peters, "Policy search for motor primitives in robotics",
    NIPS 2008 / Machine Learning 2011) is an EM-based local policy search.
    With the episodic return R in place of the state-action value and the
    exploration constant during a rollout, its update of the policy mean θ
    is (Kober & Peters 2009, eq. 3 with Q = R):

    .. math::

        \theta \leftarrow \theta + \frac{\sum_{j \in B_k} q_j (\theta_j - \theta)}
                                         {\sum_{j \in B_k} q_j}

    where θ_j is the explored policy of rollout j, q_j its (non-negative)
    return and B_k the ``n_best`` rollouts with the highest returns so far
    in this restart: the importance sampler of Kober's reference Matlab
    code (``PoWER.m``), which keeps the rollouts sorted by return and uses
    the best 10. Exploration is Gaussian around the mean,
    θ_n = θ + σ ⊙ N(0, I), with the diagonal variance re-estimated after
    every rollout from the best ``n_best_variance`` rollouts (100 in Kober's
    code, "more rollouts for the variance calculation to avoid rapid
    convergence to 0")

    .. math::

        \sigma^2 \leftarrow \frac{\sum_{j \in B_v} q_j (\theta_j - \theta)^2}
                                  {\sum_{j \in B_v} q_j},
        \qquad 0.1\,\sigma_0^2 \le \sigma^2 \le 10\,\sigma_0^2

    (per dimension, with θ the mean before this rollout's update, from the
    second rollout of a restart on, and clipped as in Kober's code). As in
    that code, the first rollout of a restart is the initial policy itself,
    without exploration.

    Rewards must be non-negative for these weights. Returns told here may be
    any finite numbers: the weights are q_j = R_j − min(0, min R), the told
    reward minus the lowest reward of the current restart whenever that is
    negative (the paper's L = |inf R| shift, Section 4, estimated by the
    running minimum; ``shift`` reads the amount added). Non-negative
    rewards are used as they are. Where all weights are zero the update is
    skipped (Kober's code adds 1e-10 to the denominator instead, which
    would also damp updates of very small rewards).

    Restarts: PoWER is local, so the paper runs it from random initial
    policies, 25 times 80 trials. After every ``trials_per_restart`` told
    trials a new restart begins from a fresh initial policy drawn
    uniformly from Θ, with the variance reset to σ0² and only its own
    rollouts in the importance sampler. The new restart begins at the next
    ask or tell, so no initial policy is drawn that no trial uses. ``initial_policies`` lists the
    initial policy of every restart begun so far (Figure 4(a)'s circles).

    Differences from Kober's code, needed because Θ is a box: an explored θ
    outside Θ is mirrored back into it (as :class:`rlpf.RLPF`'s default
    ``boundary="reflect"``); ``ask(n)`` draws n rollouts from the current
    policy and ``tell`` of a batch updates after each of its rollouts, in order.

    Example::

        from rlpf.baselines import PoWER
        from rlpf.problems import paper_2d, PAPER_2D_BOUNDS
        opt = PoWER(PAPER_2D_BOUNDS, seed=0)          # 80 trials per restart
        for _ in range(2000):                          # 25 restarts, as in Figure 4
            theta = opt.ask()
            opt.tell(theta, paper_2d(theta))
        print(opt.best, opt.initial_policies.shape)    # (25, 2)

    Parameters
    ----------
    bounds:
        Θ, a ``(d, 2)`` array-like of finite ``[low, high]`` rows, low < high.
    seed:
        An int >= 0, or None to draw one from the OS (read back as ``seed``).
    sigma0:
        σ0, the initial exploration standard deviation in parameter units,
        scalar or one per dimension. None (default) is 10% of each
        dimension's width; the paper does not state the value it used.
    n_best:
        Rollouts in the mean update (10, as in Kober's code).
    n_best_variance:
        Rollouts in the variance update (100, as in Kober's code).
    variance_clip:
        ``(low, high)`` factors on σ0² bounding the variance ((0.1, 10)).
    trials_per_restart:
        Told trials per restart (80, as in the paper); None never restarts.
    initial_policy:
        The first restart's initial policy, shape ``(d,)`` inside Θ; None
        (default) draws it uniformly. Later restarts always draw theirs.
    """

    def __init__(
        self,
        bounds: ArrayLike,
        *,
        seed: int | None = None,
        sigma0: ArrayLike | None = None,
        n_best: int = 10,
        n_best_variance: int = 100,
        variance_clip: tuple[float, float] = (0.1, 10.0),
        trials_per_restart: int | None = 80,
        initial_policy: ArrayLike | None = None,
    ) -> None:
        super().__init__(bounds, seed)
        width = self._high - self._low
        self._sigma0 = 0.1 * width if sigma0 is None else _as_scale(sigma0, self.dim, "sigma0")
        self._var0 = self._sigma0**2
        self._n_best = integer(n_best, "n_best", 1)
        self._n_best_variance = integer(n_best_variance, "n_best_variance", 1)
        try:
            clip_low, clip_high = variance_clip
        except (TypeError, ValueError):
            raise ValueError(
                f"variance_clip must be a pair (low, high) with 0 < low <= high, "
                f"got {variance_clip!r}"
            ) from None
        self._clip_low = _as_positive(clip_low, "variance_clip")
        self._clip_high = _as_positive(clip_high, "variance_clip")
        if self._clip_low > self._clip_high:
            raise ValueError(
                f"variance_clip must be a pair (low, high) with 0 < low <= high, "
                f"got {variance_clip!r}"
            )
        self._var_low = self._clip_low * self._var0
        self._var_high = self._clip_high * self._var0
        self._per_restart = (
            None
            if trials_per_restart is None
            else integer(trials_per_restart, "trials_per_restart", 1)
        )
        first: Array | None = None
        if initial_policy is not None:
            first, _ = self._check(initial_policy, 0.0)
            first = first[0]
        self._initial: list[Array] = []
        self._begin_restart(first)

    # -- state ----------------------------------------------------------------

    @property
    def mean(self) -> Array:
        """θ, the current policy mean, shape ``(d,)`` (a copy)."""
        return np.array(self._mean)

    @property
    def variance(self) -> Array:
        """σ², the current exploration variance per dimension, shape ``(d,)`` (a copy)."""
        return np.array(self._var)

    @property
    def sigma0(self) -> Array:
        """σ0, the initial exploration standard deviation per dimension (a copy)."""
        return np.array(self._sigma0)

    @property
    def shift(self) -> float:
        """The amount added to this restart's rewards to make the weights >= 0 (0 if none)."""
        if self._n == self._start:
            return 0.0
        return max(0.0, -float(self._rewards[self._start : self._n].min()))

    @property
    def restart(self) -> int:
        """Index of the current restart (0 for the first)."""
        return len(self._initial) - 1

    @property
    def initial_policies(self) -> Array:
        """The initial policy of each restart begun so far, shape ``(restarts, d)``."""
        return np.array(self._initial)

    # -- algorithm ------------------------------------------------------------

    def _begin_restart(self, initial: Array | None = None) -> None:
        if initial is None:
            initial = self._rng.uniform(self._low, self._high)
        self._mean = np.array(initial, dtype=np.float64)
        self._var = np.array(self._var0)
        self._initial.append(np.array(self._mean))
        self._start = self._n  # this restart's rollouts are [start, n)
        self._order: list[tuple[float, int]] = []
        self._initial_pending = True

    def _roll(self) -> None:
        """Begin the next restart once this one has its trials (lazily, so none is left unused)."""
        if self._per_restart is not None and self._n - self._start >= self._per_restart:
            self._begin_restart()

    def _before_tell(self) -> None:
        self._roll()

    def _draw(self, count: int) -> Array:
        self._roll()
        noise = self._rng.standard_normal((count, self.dim))
        thetas = _reflect(self._mean + np.sqrt(self._var) * noise, self._low, self._high)
        if self._initial_pending:
            # Kober's code runs the initial policy itself as a restart's first rollout.
            thetas[0] = self._mean
            self._initial_pending = False
        return thetas

    def _observe(self) -> None:
        newest = self._n - 1
        # The importance sampler's lookup table: this restart's rollouts sorted by return,
        # ascending, the later of equal returns last (Matlab's sortrows of [R, iter]).
        bisect.insort(self._order, (float(self._rewards[newest]), newest))
        # q_j >= 0: shift by the lowest reward of the restart when it is negative (Section 4's L).
        offset = min(0.0, self._order[0][0])

        best = np.array([j for _, j in self._order[-self._n_best :]])
        q = self._rewards[best] - offset
        total = float(q.sum())
        new_mean = self._mean
        if total > 0.0:
            # θ ← θ + Σ q_j (θ_j − θ) / Σ q_j over the best n_best rollouts
            new_mean = self._mean + (q @ (self._thetas[best] - self._mean)) / total

        if len(self._order) > 1:
            best_v = np.array([j for _, j in self._order[-self._n_best_variance :]])
            q_v = self._rewards[best_v] - offset
            total_v = float(q_v.sum())
            if total_v > 0.0:
                # σ² ← Σ q_j (θ_j − θ)² / Σ q_j, θ the mean before this update, then clipped
                var = (q_v @ (self._thetas[best_v] - self._mean) ** 2) / total_v
                self._var = np.minimum(np.maximum(var, self._var_low), self._var_high)
        # The new mean is a convex combination of told θ_j, so inside Θ; the clip only
        # removes rounding.
        self._mean = np.minimum(np.maximum(new_mean, self._low), self._high)
