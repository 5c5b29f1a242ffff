"""Policy search on Gymnasium environments: policies π_θ, the return R(θ), and the loop.

RLPF searches a box of policy parameters θ; here a trial is one or more
episodes of a Gymnasium environment run with the policy π_θ, and the reward
of the trial is the mean episode return (Algorithm 1, lines 21–23: repeated
trials of one θ are averaged).

Example::

    import rlpf.rl
    res = rlpf.rl.policy_search("CartPole-v1", 200, seed=0)
    print(res.best_reward)                       # 500.0: the episode cap
    policy = rlpf.rl.LinearPolicy.for_env("CartPole-v1")
    ret = rlpf.rl.EpisodeReturn("CartPole-v1", policy, seed=1000)
    print(ret(res.best_theta))                   # on an episode it never saw

Policies (θ → action)
---------------------
A policy maps an observation o to an action through a small feed-forward
network whose weights are θ. The observation is first normalised:
``x = (o − mid) / half`` on every component whose observation bounds are
finite (so it lies in [−1, 1]); unbounded components are passed unchanged.

- :class:`LinearPolicy`: ``z = W x + b`` (no hidden layer).
- :class:`MLPPolicy`: ``h = tanh(W₁ x + b₁)``, ..., ``z = W_k h + b_k``.

The output z becomes the action:

- ``Discrete(n)``: z has n − 1 components, the logits of actions 1..n−1; the
  logit of action 0 is fixed at 0 (the redundant row of a full argmax policy
  is dropped, which changes no policy and saves obs+1 parameters), and
  ``a = start + argmax([0, z])``, ties going to the lower action.
- ``Box`` of shape (m,): z has m components; ``squash="clip"`` gives
  ``a = clip(z, low, high)``, ``squash="tanh"`` gives
  ``a = mid + half · tanh(z)`` (bounds required).

θ is the concatenation, layer by layer from the input, of the weight matrix
(row-major, shape outputs × inputs) and then the bias of each layer, so its
size is ``Σ (inputs + 1) · outputs``; a linear policy on CartPole-v1
(4 observations, 2 actions) has d = (4 + 1) · 1 = 5. The parameter box is
``policy.bounds(scale)``, ``[−scale, scale]`` for every component.
"""

from __future__ import annotations

import functools
import math
import threading
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any, SupportsIndex

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._checks import integer, positive_int, require
from .optimize import OptimizeResult, optimize

if TYPE_CHECKING:
    from concurrent.futures import Executor

__all__ = [
    "EpisodeReturn",
    "LinearPolicy",
    "MLPPolicy",
    "Policy",
    "policy_search",
]

EnvSpec = Any  # an environment id (str) or a callable returning a gymnasium.Env


def _make_env(env: EnvSpec, env_kwargs: dict[str, Any] | None) -> Any:
    if isinstance(env, str):
        gym = require("gymnasium", "rlpf.rl", "rl")
        # The passive checker only warns, and costs a Python call per step.
        return gym.make(env, disable_env_checker=True, **(env_kwargs or {}))
    if callable(env):
        return env(**(env_kwargs or {}))
    raise ValueError(f"env must be a Gymnasium id or a callable returning an env, got {env!r}")


def _spaces(env: EnvSpec, env_kwargs: dict[str, Any] | None = None) -> tuple[Any, Any]:
    if hasattr(env, "observation_space") and hasattr(env, "action_space"):
        return env.observation_space, env.action_space
    made = _make_env(env, env_kwargs)
    try:
        return made.observation_space, made.action_space
    finally:
        made.close()


class Policy:
    """A feed-forward policy π_θ(o) with tanh hidden layers (see the module docs).

    Parameters
    ----------
    observation_space:
        A ``gymnasium.spaces.Box`` of rank 1.
    action_space:
        ``gymnasium.spaces.Discrete`` or a rank-1 ``Box``.
    hidden:
        Sizes of the hidden layers; ``()`` is a linear policy.
    squash:
        ``"clip"`` or ``"tanh"``, how a Box action is brought into its bounds.
    normalize:
        Scale bounded observation components to [−1, 1] (default True).
    """

    def __init__(
        self,
        observation_space: Any,
        action_space: Any,
        *,
        hidden: Sequence[int] = (),
        squash: str = "clip",
        normalize: bool = True,
    ) -> None:
        spaces = require("gymnasium.spaces", "rlpf.rl", "rl")
        if not isinstance(observation_space, spaces.Box) or len(observation_space.shape) != 1:
            raise ValueError(f"observation_space must be a rank-1 Box, got {observation_space!r}")
        if squash not in ("clip", "tanh"):
            raise ValueError(f"squash must be 'clip' or 'tanh', got {squash!r}")
        self.hidden = tuple(positive_int(h, "hidden") for h in hidden)
        self.squash = squash
        self.normalize = bool(normalize)
        self.observation_space = observation_space
        self.action_space = action_space

        n_obs = int(observation_space.shape[0])
        if isinstance(action_space, spaces.Discrete):
            if action_space.n < 2:
                raise ValueError(f"action_space must have at least 2 actions, got {action_space!r}")
            self.discrete = True
            n_out = int(action_space.n) - 1
            self._start = int(action_space.start)
        elif isinstance(action_space, spaces.Box) and len(action_space.shape) == 1:
            self.discrete = False
            n_out = int(action_space.shape[0])
            low = np.asarray(action_space.low, dtype=np.float64)
            high = np.asarray(action_space.high, dtype=np.float64)
            if squash == "tanh" and not (np.all(np.isfinite(low)) and np.all(np.isfinite(high))):
                raise ValueError(
                    f"squash='tanh' needs a bounded action space, got {action_space!r}"
                )
            self._low, self._high = low, high
            self._mid, self._half = (low + high) / 2.0, (high - low) / 2.0
        else:
            raise ValueError(f"action_space must be Discrete or a rank-1 Box, got {action_space!r}")

        low = np.asarray(observation_space.low, dtype=np.float64)
        high = np.asarray(observation_space.high, dtype=np.float64)
        finite = np.isfinite(low) & np.isfinite(high) & (high > low) & normalize
        self._obs_mid = np.zeros_like(low)
        self._obs_half = np.ones_like(low)
        self._obs_mid[finite] = (low[finite] + high[finite]) / 2.0
        self._obs_half[finite] = (high[finite] - low[finite]) / 2.0

        sizes = (n_obs, *self.hidden, n_out)
        self.layer_sizes: tuple[int, ...] = sizes
        self.dim: int = sum((i + 1) * o for i, o in zip(sizes[:-1], sizes[1:]))

    @classmethod
    def for_env(
        cls, env: EnvSpec, *, env_kwargs: dict[str, Any] | None = None, **options: Any
    ) -> Policy:
        """The policy for an environment (an id, a callable making one, or an env)."""
        observation_space, action_space = _spaces(env, env_kwargs)
        return cls(observation_space, action_space, **options)

    def bounds(self, scale: float = 1.0) -> NDArray[np.float64]:
        """The parameter box ``[−scale, scale]^d`` as a ``(d, 2)`` array."""
        if not (isinstance(scale, (int, float)) and math.isfinite(scale) and scale > 0):
            raise ValueError(f"scale must be a finite number > 0, got {scale!r}")
        return np.tile(np.array([-float(scale), float(scale)]), (self.dim, 1))

    def layers(self, theta: ArrayLike) -> list[tuple[NDArray[np.float64], NDArray[np.float64]]]:
        """θ split into ``(W, b)`` per layer, W of shape (outputs, inputs) (views, no copy)."""
        t = np.asarray(theta, dtype=np.float64)
        if t.shape != (self.dim,):
            raise ValueError(f"theta must have shape ({self.dim},), got shape {t.shape}")
        out = []
        at = 0
        for n_in, n_out in zip(self.layer_sizes[:-1], self.layer_sizes[1:]):
            w = t[at : at + n_in * n_out].reshape(n_out, n_in)
            at += n_in * n_out
            out.append((w, t[at : at + n_out]))
            at += n_out
        return out

    def actor(self, theta: ArrayLike) -> Callable[[Any], Any]:
        """π_θ as a function observation → action (θ unpacked once)."""
        layers = self.layers(np.array(theta, dtype=np.float64))
        *hidden, (w_out, b_out) = layers
        mid, half = self._obs_mid, self._obs_half

        def features(obs: Any) -> NDArray[np.float64]:
            x = (np.asarray(obs, dtype=np.float64) - mid) / half
            for w, b in hidden:
                x = np.tanh(w @ x + b)
            return np.asarray(w_out @ x + b_out)

        if self.discrete:
            start = self._start

            def act_discrete(obs: Any) -> int:
                z = features(obs)
                k = int(np.argmax(z))
                # action 0 has logit 0; argmax([0, z]) with ties to the lower action
                return start + (k + 1 if z[k] > 0.0 else 0)

            return act_discrete
        return self._box_head(features)

    def batch_actor(self, thetas: ArrayLike) -> Callable[[Any], Any]:
        """π_θ for the rows of ``thetas`` (n, d) at once: observations (n, obs) -> n actions.

        Row i acts with θ_i; each row's arithmetic is independent of the
        others, so a row's actions do not depend on the batch it is in.
        """
        t = np.array(thetas, dtype=np.float64, ndmin=2)
        if t.ndim != 2 or t.shape[1] != self.dim:
            raise ValueError(f"thetas must have shape (n, {self.dim}), got shape {t.shape}")
        n = t.shape[0]
        layers = []
        at = 0
        for n_in, n_out in zip(self.layer_sizes[:-1], self.layer_sizes[1:]):
            w = t[:, at : at + n_in * n_out].reshape(n, n_out, n_in)
            at += n_in * n_out
            layers.append((w, t[:, at : at + n_out]))
            at += n_out
        *hidden, (w_out, b_out) = layers
        mid, half = self._obs_mid, self._obs_half

        def features(obs: Any) -> NDArray[np.float64]:
            x = (np.asarray(obs, dtype=np.float64) - mid) / half
            for w, b in hidden:
                x = np.tanh(np.einsum("noi,ni->no", w, x) + b)
            return np.asarray(np.einsum("noi,ni->no", w_out, x) + b_out)

        if self.discrete:
            start = self._start
            rows = np.arange(n)

            def act_discrete(obs: Any) -> NDArray[np.int64]:
                z = features(obs)
                k = np.argmax(z, axis=1)
                # action 0 has logit 0; argmax([0, z]) with ties to the lower action
                return np.asarray(start + np.where(z[rows, k] > 0.0, k + 1, 0), dtype=np.int64)

            return act_discrete
        return self._box_head(features)

    def _box_head(
        self, features: Callable[[Any], NDArray[np.float64]]
    ) -> Callable[[Any], NDArray[np.float64]]:
        """Box actions from the output layer: squashed by tanh, or clipped."""
        if self.squash == "tanh":
            a_mid, a_half = self._mid, self._half
            return lambda obs: a_mid + a_half * np.tanh(features(obs))
        low, high = self._low, self._high
        return lambda obs: np.clip(features(obs), low, high)

    def act(self, theta: ArrayLike, obs: Any) -> Any:
        """The action π_θ(obs) (unpacks θ on every call; use :meth:`actor` in a loop)."""
        return self.actor(theta)(obs)

    def __repr__(self) -> str:
        kind = "discrete" if self.discrete else f"box, squash={self.squash!r}"
        return f"{type(self).__name__}(layers={self.layer_sizes}, dim={self.dim}, {kind})"


class LinearPolicy(Policy):
    """``z = W x + b``: the linear policy with bias (see :class:`Policy`)."""

    def __init__(
        self,
        observation_space: Any,
        action_space: Any,
        *,
        squash: str = "clip",
        normalize: bool = True,
    ) -> None:
        super().__init__(
            observation_space, action_space, hidden=(), squash=squash, normalize=normalize
        )


class MLPPolicy(Policy):
    """A tanh MLP policy, by default one hidden layer of 8 units (see :class:`Policy`)."""

    def __init__(
        self,
        observation_space: Any,
        action_space: Any,
        *,
        hidden: Sequence[int] = (8,),
        squash: str = "clip",
        normalize: bool = True,
    ) -> None:
        if len(hidden) == 0:
            raise ValueError(f"hidden must name at least one layer for MLPPolicy, got {hidden!r}")
        super().__init__(
            observation_space, action_space, hidden=hidden, squash=squash, normalize=normalize
        )


class EpisodeReturn:
    """R(θ): the mean return of ``repeats`` episodes of ``env`` under π_θ.

    The object is picklable (the environment is made lazily in each process,
    one per thread, and kept for later calls), so it can be handed to a
    thread or process pool, Dask or Ray (:class:`rlpf.ray.RayExecutor`) as
    it is.

    Parameters
    ----------
    env:
        A Gymnasium id (``"CartPole-v1"``) or a picklable callable returning
        an environment; ``env_kwargs`` are passed to ``gymnasium.make`` or the
        callable.
    policy:
        A :class:`Policy`; None builds a :class:`LinearPolicy` for ``env``.
    repeats:
        Episodes per trial, averaged (Algorithm 1, lines 22–23).
    seed:
        The base of the episode seeds (``env.reset(seed=...)``).
    seeds:
        ``"fixed"`` (default): every θ is run on the same episodes, seeds
        ``seed, seed+1, ..., seed+repeats−1``, so R is a deterministic
        function of θ (common random numbers). ``"per_theta"``: fresh
        episodes for every θ, their seeds derived from ``seed`` and the bytes
        of θ, so R is still a function of θ alone, reproducible whatever
        order or process evaluates it.
    max_steps:
        Cut episodes after this many steps (None: the environment's own limit).
    vector:
        ``False`` (default): one episode after another. ``True``: in
        lockstep, the ``repeats`` episodes of one θ and, called with a
        ``(k, d)`` array, the episodes of all k rows (k rewards returned; use
        it with ``optimize(..., batch_size=k, vectorized=True)``). Each step
        evaluates the policy for every running episode in one batched
        product, then steps those environments; an ended episode's
        environment is not stepped again. ``"gymnasium"``: the same lockstep
        on a ``gymnasium.vector.SyncVectorEnv``, which steps every
        environment until the longest episode ends (ended ones are reset
        and their steps discarded). A row's reward does not depend on the
        batch it is in; it equals the sequential one up to the rounding of
        the policy's sums (exactly, in the tests, for discrete actions).
    """

    def __init__(
        self,
        env: EnvSpec,
        policy: Policy | None = None,
        *,
        repeats: SupportsIndex = 1,
        seed: SupportsIndex = 0,
        seeds: str = "fixed",
        max_steps: SupportsIndex | None = None,
        env_kwargs: dict[str, Any] | None = None,
        vector: bool | str = False,
    ) -> None:
        if seeds not in ("fixed", "per_theta"):
            raise ValueError(f"seeds must be 'fixed' or 'per_theta', got {seeds!r}")
        integer(seed, "seed", 0)
        if not (isinstance(env, str) or callable(env)):
            raise ValueError(
                f"env must be a Gymnasium id or a callable returning an env, got {env!r}"
            )
        self.env = env
        self.env_kwargs = dict(env_kwargs or {})
        self.policy = (
            policy if policy is not None else LinearPolicy.for_env(env, env_kwargs=env_kwargs)
        )
        self.repeats = positive_int(repeats, "repeats")
        self.seed = int(seed)
        self.seeds = seeds
        self.max_steps = None if max_steps is None else positive_int(max_steps, "max_steps")
        if vector not in (False, True, "gymnasium"):
            raise ValueError(f"vector must be False, True or 'gymnasium', got {vector!r}")
        self.vector = vector
        self._local = threading.local()

    @property
    def dim(self) -> int:
        """d, the size of θ."""
        return self.policy.dim

    def bounds(self, scale: float = 1.0) -> NDArray[np.float64]:
        """The policy's parameter box, see :meth:`Policy.bounds`."""
        return self.policy.bounds(scale)

    def episode_seeds(self, theta: ArrayLike) -> list[int]:
        """The seeds of the episodes a trial of θ runs."""
        if self.seeds == "fixed":
            return [self.seed + i for i in range(self.repeats)]
        t = np.ascontiguousarray(theta, dtype=np.float64)
        entropy = [self.seed, *np.frombuffer(t.tobytes(), dtype=np.uint32).tolist()]
        return [int(s) for s in np.random.SeedSequence(entropy).generate_state(self.repeats)]

    def episode(self, theta: ArrayLike, seed: int) -> float:
        """The return of one episode of π_θ, started with ``env.reset(seed=seed)``."""
        env = getattr(self._local, "env", None)
        if env is None:
            env = self._local.env = _make_env(self.env, self.env_kwargs)
        act = self.policy.actor(theta)
        obs, _ = env.reset(seed=int(seed))
        total, steps = 0.0, 0
        limit = self.max_steps
        while True:
            obs, reward, terminated, truncated, _ = env.step(act(obs))
            total += float(reward)
            steps += 1
            if terminated or truncated or (limit is not None and steps >= limit):
                return total

    def __call__(self, theta: ArrayLike) -> Any:
        """R(θ): the mean return over the trial's episodes.

        With ``vector=True`` θ may also be a ``(k, d)`` array: then the
        ``(k,)`` rewards of its rows, all episodes run in lockstep.
        """
        if self.vector:
            t = np.asarray(theta, dtype=np.float64)
            if t.ndim == 2:
                return self._lockstep(t)
            return float(self._lockstep(t[None, :])[0])
        returns = [self.episode(theta, s) for s in self.episode_seeds(theta)]
        return float(np.mean(returns))

    def _vector_env(self, n: int) -> Any:
        """This thread's vector environment of ``n`` copies (kept for later calls)."""
        cache = getattr(self._local, "vector_envs", None)
        if cache is None:
            cache = self._local.vector_envs = {}
        vec = cache.get(n)
        if vec is None:
            gym = require("gymnasium", "rlpf.rl", "rl")
            make = functools.partial(_make_env, self.env, self.env_kwargs)
            vec = cache[n] = gym.vector.SyncVectorEnv([make] * n)
        return vec

    def _envs(self, n: int) -> list[Any]:
        """At least ``n`` environments of this thread (kept for later calls)."""
        envs = getattr(self._local, "envs", None)
        if envs is None:
            envs = self._local.envs = []
        while len(envs) < n:
            envs.append(_make_env(self.env, self.env_kwargs))
        return envs

    def _lockstep(self, thetas: NDArray[np.float64]) -> NDArray[np.float64]:
        """The rewards of the rows of ``thetas``, all their episodes run in lockstep."""
        if thetas.ndim != 2 or thetas.shape[1] != self.dim or thetas.shape[0] < 1:
            raise ValueError(f"theta must have shape (k, {self.dim}), got shape {thetas.shape}")
        k, r = thetas.shape[0], self.repeats
        n = k * r
        seeds = [s for t in thetas for s in self.episode_seeds(t)]
        rows = np.repeat(thetas, r, axis=0)
        totals = np.zeros(n)
        if self.vector == "gymnasium":
            self._vector_steps(rows, seeds, totals)
        else:
            self._own_steps(rows, seeds, totals)
        return np.array([np.mean(totals[i * r : (i + 1) * r]) for i in range(k)])

    def _own_steps(self, rows: NDArray[np.float64], seeds: list[int], totals: Any) -> None:
        n = len(rows)
        envs = self._envs(n)
        obs = np.array([envs[i].reset(seed=seeds[i])[0] for i in range(n)], dtype=np.float64)
        running = np.arange(n)
        steps = 0
        act = self.policy.batch_actor(rows)
        limit = self.max_steps
        while len(running):
            actions = act(obs[running])
            steps += 1
            still = []
            for j, i in enumerate(running):
                o, reward, terminated, truncated, _ = envs[i].step(actions[j])
                totals[i] += float(reward)
                obs[i] = o
                if not (terminated or truncated or (limit is not None and steps >= limit)):
                    still.append(i)
            if len(still) < len(running):
                running = np.array(still, dtype=np.int64)
                act = self.policy.batch_actor(rows[running])  # the running rows only

    def _vector_steps(self, rows: NDArray[np.float64], seeds: list[int], totals: Any) -> None:
        n = len(rows)
        vec = self._vector_env(n)
        act = self.policy.batch_actor(rows)
        obs, _ = vec.reset(seed=seeds)
        steps = np.zeros(n, dtype=np.int64)
        running = np.ones(n, dtype=bool)
        limit = self.max_steps
        while running.any():
            obs, reward, terminated, truncated, _ = vec.step(act(obs))
            # an ended environment is reset by the vector env on its next step: not counted
            totals[running] += np.asarray(reward, dtype=np.float64)[running]
            steps[running] += 1
            ended = np.asarray(terminated) | np.asarray(truncated)
            if limit is not None:
                ended |= steps >= limit
            running &= ~ended

    def close(self) -> None:
        """Close this thread's environments (made again on the next call)."""
        env = getattr(self._local, "env", None)
        if env is not None:
            env.close()
            self._local.env = None
        for vec in (getattr(self._local, "vector_envs", None) or {}).values():
            vec.close()
        self._local.vector_envs = None
        for other in getattr(self._local, "envs", None) or []:
            other.close()
        self._local.envs = None

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        del state["_local"]  # environments do not pickle; each process makes its own
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self._local = threading.local()

    def __repr__(self) -> str:
        return (
            f"EpisodeReturn({self.env!r}, {self.policy!r}, repeats={self.repeats}, "
            f"seed={self.seed}, seeds={self.seeds!r})"
        )


def policy_search(
    env: EnvSpec,
    n_trials: SupportsIndex,
    *,
    policy: Policy | None = None,
    hidden: Sequence[int] = (),
    squash: str = "clip",
    normalize: bool = True,
    scale: float = 1.0,
    repeats: SupportsIndex = 1,
    env_seed: SupportsIndex = 0,
    seeds: str = "fixed",
    max_steps: SupportsIndex | None = None,
    env_kwargs: dict[str, Any] | None = None,
    executor: Executor | None = None,
    n_workers: SupportsIndex | None = None,
    ordered: bool = False,
    progress: bool = False,
    **options: Any,
) -> OptimizeResult:
    """Search the parameters of a policy for ``env`` with RLPF; returns an OptimizeResult.

    ``n_trials`` trials of ``repeats`` episodes each (``n_trials · repeats``
    episodes in all). The policy is ``policy``, or a linear one (``hidden=()``)
    or an MLP (``hidden=(8,)``) built for the environment's spaces; θ lies in
    ``[−scale, scale]^d``. ``repeats``, ``env_seed``, ``seeds``,
    ``max_steps`` and ``env_kwargs`` build the :class:`EpisodeReturn`;
    ``executor``, ``n_workers``, ``ordered`` and ``progress`` go to
    :func:`rlpf.optimize`, the remaining options (``seed``, ``n_explore``,
    ``x0``, a policy's θ to start from, ...) to :class:`rlpf.RLPF`.
    """
    if policy is None:
        policy = Policy.for_env(
            env, env_kwargs=env_kwargs, hidden=hidden, squash=squash, normalize=normalize
        )
    reward = EpisodeReturn(
        env,
        policy,
        repeats=repeats,
        seed=env_seed,
        seeds=seeds,
        max_steps=max_steps,
        env_kwargs=env_kwargs,
    )
    return optimize(
        reward,
        policy.bounds(scale),
        n_trials,
        executor=executor,
        n_workers=n_workers,
        ordered=ordered,
        progress=progress,
        **options,
    )
