"""An Optuna sampler that runs RLPF: :class:`RLPFSampler`.

Install with ``pip install 'rlpf[optuna]'``::

    import optuna
    from rlpf.optuna import RLPFSampler

    study = optuna.create_study(sampler=RLPFSampler(seed=0), direction="minimize")
    study.optimize(objective, n_trials=200)

It samples every float, int and categorical parameter of the study's
search space jointly (Optuna's relative sampling), through the encoding of
:mod:`rlpf.space`: a log parameter on a log axis, integers and steps as
whole cells, categories as cells of one option each. Parameters that
appear in only some trials, and the first trial (before any search space
is known), are sampled by ``independent_sampler`` (default: Optuna's
``RandomSampler``). Through Optuna it also serves Ray Tune
(``OptunaSearch(sampler=RLPFSampler())``), ``OptunaSearchCV`` and
Optuna's plots and dashboard.

Which trials are told, with the study's direction (rewards maximised for
``"maximize"``, costs minimised for ``"minimize"``):

- COMPLETE: its value, with the exact point of the box it was asked at
  (kept in the trial's system attribute ``rlpf:theta``), or, for a trial
  this sampler did not ask (enqueued, independent, from another sampler),
  its parameters encoded at the centre of their cells;
- PRUNED: ``pruned="worst"`` (default) tells the worst value told so far,
  so that the basin is not sampled again as a good one; ``"last"`` its last
  intermediate value; ``"skip"`` nothing;
- FAIL: nothing (the ask is spent).

State, and several workers on one study: each process (each
``RLPFSampler`` object) keeps its own optimiser in memory, per process,
not in the storage. Before each sample it tells every finished trial of
the study it has not told yet, whichever worker ran it, so workers sharing
an RDB storage learn from one another. A restarted worker rebuilds its
optimiser from the study's trials in the same way. With ``seed`` given,
each worker seeds its optimiser from ``seed`` and the number of the first
trial it samples, so workers started with the same seed do not ask the
same points.
"""

from __future__ import annotations

import json
import threading
from collections.abc import Sequence
from typing import Any

import numpy as np

from ._checks import require

optuna = require("optuna", "rlpf.optuna", "optuna")

from optuna.distributions import (  # noqa: E402
    BaseDistribution,
    CategoricalDistribution,
    FloatDistribution,
    IntDistribution,
)
from optuna.samplers import BaseSampler, RandomSampler  # noqa: E402
from optuna.search_space import IntersectionSearchSpace  # noqa: E402
from optuna.study import Study, StudyDirection  # noqa: E402
from optuna.trial import FrozenTrial, TrialState  # noqa: E402

from ._rlpf import RLPF  # noqa: E402
from .space import Choice, Float, Int, Space  # noqa: E402

__all__ = ["RLPFSampler"]

_THETA_KEY = "rlpf:theta"
_SYSTEM_ATTR_LIMIT = 2000  # RDB storage keeps system attributes below 2046 characters
_PRUNED = ("worst", "last", "skip")


def _parameter(dist: BaseDistribution) -> Any:
    """The :mod:`rlpf.space` parameter of an Optuna distribution (steps count from 0)."""
    if isinstance(dist, FloatDistribution):
        if dist.step is None:
            return Float(dist.low, dist.high, log=dist.log)
        return Int(0, int(round((dist.high - dist.low) / dist.step)))
    if isinstance(dist, IntDistribution):
        if dist.step == 1:
            return Int(dist.low, dist.high, log=dist.log)
        return Int(0, (dist.high - dist.low) // dist.step)
    if isinstance(dist, CategoricalDistribution):
        return Choice(list(dist.choices))
    raise ValueError(f"RLPFSampler cannot sample the distribution {dist!r}")


def _to_optuna(dist: BaseDistribution, value: Any) -> Any:
    """A decoded value in Optuna's external representation."""
    if isinstance(dist, FloatDistribution) and dist.step is not None:
        return min(dist.low + value * dist.step, dist.high)
    if isinstance(dist, IntDistribution) and dist.step != 1:
        return dist.low + value * dist.step
    return value


def _from_optuna(dist: BaseDistribution, value: Any) -> Any:
    """An Optuna parameter value in the encoding of :func:`_parameter`."""
    if isinstance(dist, FloatDistribution) and dist.step is not None:
        return int(round((value - dist.low) / dist.step))
    if isinstance(dist, IntDistribution) and dist.step != 1:
        return (int(value) - dist.low) // dist.step
    return value


class _Run:
    """The optimiser of one search space, and which trials it has told."""

    def __init__(self, search_space: dict[str, BaseDistribution], opt: RLPF) -> None:
        self.search_space = search_space
        self.names = sorted(search_space)
        self.space = Space({name: _parameter(search_space[name]) for name in self.names})
        self.opt = opt
        self.told: list[int] = []  # trial numbers, in tell order
        self.told_set: set[int] = set()


class RLPFSampler(BaseSampler):
    """RLPF as an Optuna sampler (see :mod:`rlpf.optuna`).

    Parameters
    ----------
    seed:
        Seeds the optimiser (with the first trial number this sampler
        samples) and the independent sampler; None draws from the OS.
    pruned:
        What a PRUNED trial tells: ``"worst"``, ``"last"`` or ``"skip"``.
    independent_sampler:
        For parameters outside the relative search space; default
        ``RandomSampler(seed)``.
    **options:
        Keyword options of :class:`rlpf.RLPF` (``n_explore``,
        ``p_explore``, ``transform``, ...) but ``seed``, ``eps0`` (set per
        parameter by the encoding), ``maximize`` (the study's direction) and
        ``x0`` (a start is ``study.enqueue_trial(params)``).
    """

    def __init__(
        self,
        *,
        seed: int | None = None,
        pruned: str = "worst",
        independent_sampler: BaseSampler | None = None,
        **options: Any,
    ) -> None:
        for name in ("eps0", "maximize", "bounds"):
            if name in options:
                raise ValueError(
                    f"{name} is set by the sampler (the search space and the study's "
                    f"direction), got {name}={options[name]!r}"
                )
        if "x0" in options:
            raise ValueError(
                "x0 has no place in a sampler, whose search space is known only at the first "
                "trial: enqueue the start with study.enqueue_trial(params), "
                f"got x0={options['x0']!r}"
            )
        if pruned not in _PRUNED:
            raise ValueError(f"pruned must be one of {', '.join(_PRUNED)}, got {pruned!r}")
        if seed is not None and (isinstance(seed, bool) or not isinstance(seed, int) or seed < 0):
            raise ValueError(f"seed must be an integer >= 0 or None, got {seed!r}")
        RLPF([(0.0, 1.0)], seed=0, **options)  # bad options fail here, not at the first trial
        self._seed = seed
        self._pruned = pruned
        self._options = options
        self._independent = independent_sampler or RandomSampler(seed=seed)
        self._intersection = IntersectionSearchSpace(include_pruned=True)
        self._run: _Run | None = None
        self._lock = threading.RLock()

    # -- what a user may read ---------------------------------------------------

    @property
    def optimizer(self) -> RLPF | None:
        """This process's optimiser over the encoded box (None before the first relative sample)."""
        return None if self._run is None else self._run.opt

    @property
    def told_trials(self) -> list[int]:
        """Numbers of the trials told to :attr:`optimizer`, in tell order."""
        return [] if self._run is None else list(self._run.told)

    @property
    def space(self) -> Space | None:
        """The encoding of the current relative search space (parameters in name order)."""
        return None if self._run is None else self._run.space

    # -- pickling (Ray Tune checkpoints its searcher) ---------------------------

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        del state["_lock"]
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self._lock = threading.RLock()

    def reseed_rng(self) -> None:
        self._independent.reseed_rng()

    # -- the sampler protocol ------------------------------------------------------

    def infer_relative_search_space(
        self, study: Study, trial: FrozenTrial
    ) -> dict[str, BaseDistribution]:
        return {
            name: dist
            for name, dist in self._intersection.calculate(study).items()
            if not dist.single()
        }

    def sample_relative(
        self, study: Study, trial: FrozenTrial, search_space: dict[str, BaseDistribution]
    ) -> dict[str, Any]:
        self._raise_error_if_multi_objective(study)
        if not search_space:
            return {}
        with self._lock:
            run = self._ensure(study, trial, search_space)
            self._sync(study, run)
            theta = run.opt.ask()
            text = json.dumps([float(x) for x in theta])
            if len(text) <= _SYSTEM_ATTR_LIMIT:
                study._storage.set_trial_system_attr(trial._trial_id, _THETA_KEY, text)
            decoded = run.space.decode(theta)
            return {name: _to_optuna(search_space[name], decoded[name]) for name in run.names}

    def sample_independent(
        self,
        study: Study,
        trial: FrozenTrial,
        param_name: str,
        param_distribution: BaseDistribution,
    ) -> Any:
        return self._independent.sample_independent(study, trial, param_name, param_distribution)

    def before_trial(self, study: Study, trial: FrozenTrial) -> None:
        self._independent.before_trial(study, trial)

    def after_trial(
        self,
        study: Study,
        trial: FrozenTrial,
        state: TrialState,
        values: Sequence[float] | None,
    ) -> None:
        self._independent.after_trial(study, trial, state, values)
        with self._lock:
            run = self._run
            if run is None or trial.number in run.told_set:
                return
            # the trial is not stored as finished yet: tell it with the state and values given
            value = None if values is None or len(values) != 1 else float(values[0])
            self._tell(run, trial, state, value)

    # -- telling the study's trials ---------------------------------------------------

    def _ensure(
        self, study: Study, trial: FrozenTrial, search_space: dict[str, BaseDistribution]
    ) -> _Run:
        run = self._run
        if run is not None and run.search_space == search_space:
            return run
        seed = None
        if self._seed is not None:
            seed = int(np.random.SeedSequence([self._seed, trial.number]).generate_state(1)[0])
        space = Space({name: _parameter(search_space[name]) for name in sorted(search_space)})
        opt = RLPF(
            space.bounds,
            eps0=space.eps0,
            seed=seed,
            maximize=study.direction == StudyDirection.MAXIMIZE,
            **self._options,
        )
        # a new search space: a new optimiser, told every finished trial again by _sync
        self._run = _Run(search_space, opt)
        return self._run

    def _sync(self, study: Study, run: _Run) -> None:
        """Tell every finished trial of the study that ``run`` has not told yet."""
        finished = study._get_trials(
            deepcopy=False, states=(TrialState.COMPLETE, TrialState.PRUNED), use_cache=True
        )
        for t in sorted(finished, key=lambda t: t.number):
            if t.number not in run.told_set:
                self._tell(run, t, t.state, t.value if t.state == TrialState.COMPLETE else None)

    def _theta(self, run: _Run, trial: FrozenTrial) -> np.ndarray | None:
        text = trial.system_attrs.get(_THETA_KEY)
        if text is not None:
            theta = np.asarray(json.loads(text), dtype=np.float64)
            if theta.shape == (run.opt.dim,):
                bounds = run.opt.bounds
                if np.all((bounds[:, 0] <= theta) & (theta <= bounds[:, 1])):
                    return theta
        params = {}
        for name in run.names:
            dist = run.search_space[name]
            if name not in trial.params or trial.distributions.get(name) != dist:
                return None  # not a point of this search space
            params[name] = _from_optuna(dist, trial.params[name])
        return run.space.encode(params)

    def _tell(self, run: _Run, trial: FrozenTrial, state: TrialState, value: float | None) -> None:
        reward: float | None = None
        if state == TrialState.COMPLETE:
            reward = value
        elif state == TrialState.PRUNED:
            if self._pruned == "last" and trial.intermediate_values:
                reward = trial.intermediate_values[max(trial.intermediate_values)]
            elif self._pruned == "worst" and len(run.opt) > 0:
                rewards = run.opt.rewards
                reward = float(rewards.min() if run.opt.maximize else rewards.max())
        if reward is None or not np.isfinite(reward):
            run.told_set.add(trial.number)  # nothing to tell, and nothing later either
            return
        theta = self._theta(run, trial)
        if theta is not None:
            run.opt.tell(theta, reward)
            run.told.append(trial.number)
        run.told_set.add(trial.number)
