"""The online loop: one trial at a time, as on a robot, with exact checkpoints.

A trial here is expensive (an episode of a simulator, a run of a robot), may
fail, and the run may be stopped at any moment. :func:`run` keeps asking,
running and telling (Algorithm 1, one trial per iteration) and checkpoints
so that nothing told is lost and a resumed run continues exactly::

    import rlpf, rlpf.online

    opt = rlpf.RLPF(bounds, seed=0)
    try:
        rlpf.online.run(opt, run_robot, 1000, checkpoint="run.rlpf", every=50)
    except KeyboardInterrupt:
        pass                                  # the checkpoint is already written
    # later, or after a crash:
    opt = rlpf.RLPF.load("run.rlpf")
    if opt.told < 1000:                       # the first run may also have finished
        rlpf.online.run(opt, run_robot, 1000 - opt.told, checkpoint="run.rlpf", every=50)

The checkpoint
--------------
``opt.save(checkpoint)`` (temporary file, fsync, rename) runs at the start,
every ``every`` completed trials and on every exit: return, exception,
KeyboardInterrupt. On exit it holds the state right after the last
completed trial, as if the interrupted one had never been asked. An ask
advances the generator, so that state is not the optimiser's own at that
moment; :func:`run` rebuilds it by loading the last periodic checkpoint and
replaying the few trials completed since (their θ and rewards are kept,
O(d) per trial, and the replay checks every θ against the one asked). The
cost is one ``save`` per ``every`` trials, O(n) for n particles, and nothing
else per trial. A run interrupted anywhere and resumed with
``RLPF.load`` and :func:`run` therefore asks exactly what the uninterrupted
run asks, and a hard kill (power cut, SIGKILL) loses at most ``every``
trials. After an exception keep using the checkpoint, not the in-memory
optimiser, whose generator has moved on by the interrupted ask.

Failing trials
--------------
A trial that raises an ``Exception`` or returns NaN/±inf follows
``on_error``: ``"raise"`` (the default) re-raises after checkpointing (a NaN
raises ValueError); ``"skip"`` drops the trial (its ask is spent, nothing is
told) and asks again; ``"worst"`` tells the θ with the worst reward in the
particle set (the worst seen so far; under SIR, of those resampling kept),
or drops it while the set is empty. The counts are in :class:`RunStats`.
KeyboardInterrupt and SystemExit always end the run. A trial returning
something that is not a number is a bug and raises TypeError.
"""

from __future__ import annotations

import logging
import math
import os
from collections.abc import Callable
from dataclasses import dataclass, field
from enum import Enum
from typing import TYPE_CHECKING, Any, SupportsIndex, Union

import numpy as np
from numpy.typing import NDArray
from tqdm.auto import tqdm

from ._checks import positive_int

if TYPE_CHECKING:
    from ._rlpf import RLPF

__all__ = ["RunStats", "TrialInfo", "run"]

_log = logging.getLogger(__name__)

_ON_ERROR = ("raise", "skip", "worst")
_Path = Union[str, "os.PathLike[str]"]


@dataclass
class RunStats:
    """Counts of one :func:`run`, updated after every trial.

    Attributes
    ----------
    told:
        Trials told, including failed ones told as the worst reward.
    skipped:
        Failed trials dropped (``on_error="skip"``, or ``"worst"`` while the
        particle set was empty).
    worst:
        Failed trials told with the worst reward (``on_error="worst"``).
    errors:
        Trials that raised an Exception.
    non_finite:
        Trials that returned NaN or ±inf.
    checkpoints:
        Checkpoint files written.
    last_error:
        ``repr`` of the last failure, or None.
    """

    told: int = 0
    skipped: int = 0
    worst: int = 0
    errors: int = 0
    non_finite: int = 0
    checkpoints: int = 0
    last_error: str | None = None

    @property
    def failed(self) -> int:
        """Trials that raised or returned a non-finite reward."""
        return self.errors + self.non_finite


@dataclass(frozen=True)
class TrialInfo:
    """What the callback of :func:`run` learns about each completed trial.

    ``status`` is ``"told"``, ``"worst"`` (a failed trial told as the worst
    reward) or ``"skipped"``; ``reward`` is the reward told (None when
    skipped); ``index`` counts completed trials of this run from 0.
    """

    index: int
    theta: NDArray[np.float64]
    reward: float | None
    status: str
    stats: RunStats = field(repr=False)


class _Journal:
    """The trials completed since the last checkpoint, to rebuild the exact state.

    The base is the checkpoint file itself (written atomically, so it is the
    state after its tell); every entry is ``(θ, reward)``, or ``(θ, None)``
    for a dropped trial whose ask was spent. Rebuilding loads the file and
    replays the entries.
    """

    def __init__(self, opt: RLPF, path: _Path) -> None:
        # The callables a state with a callable P_explore or transform must be loaded with.
        self.p_explore = opt.p_explore if callable(opt.p_explore) else None
        self.transform = opt.transform if callable(opt.transform) else None
        self.path = path
        self.rebase(opt)

    def rebase(self, opt: RLPF) -> None:
        """The file now holds ``opt``'s state."""
        self.trials = opt.trials
        self.entries: list[tuple[NDArray[np.float64], float | None]] = []

    def replay(self) -> RLPF:
        from ._rlpf import RLPF

        opt = RLPF.load(self.path, p_explore=self.p_explore, transform=self.transform)
        if opt.trials != self.trials:
            raise RuntimeError(
                f"checkpoint: {os.fspath(self.path)!r} was changed by someone else during the run"
            )
        for theta, reward in self.entries:
            again = opt.ask()
            if not np.array_equal(again, theta):
                raise RuntimeError(
                    "checkpoint: replaying the trials since the last checkpoint asked a "
                    "different theta (is a p_explore or transform callable not deterministic?)"
                )
            if reward is not None:
                opt.tell(again, reward)
        return opt


def _worst_reward(opt: RLPF) -> float | None:
    """The worst reward in the particle set in the caller's sense, or None if it is empty."""
    rewards = opt.rewards
    if len(rewards) == 0:
        return None
    return float(rewards.min() if opt.maximize else rewards.max())


class _Phase(Enum):
    """Where the loop is, for the exit checkpoint."""

    CLEAN = "no ask outstanding"
    ASKED = "an ask may be outstanding"
    TELLING = "the pending trial may have been told"


def run(
    opt: RLPF,
    trial: Callable[[NDArray[np.float64]], Any],
    n_trials: SupportsIndex,
    *,
    checkpoint: _Path | None = None,
    every: SupportsIndex = 100,
    on_error: str = "raise",
    callback: Callable[[RLPF, TrialInfo], Any] | None = None,
    progress: bool = False,
    stats: RunStats | None = None,
    max_errors: SupportsIndex | None = None,
) -> RLPF:
    """Ask → ``trial(θ)`` → tell, one trial at a time, until ``n_trials`` more are told.

    Parameters
    ----------
    opt:
        The :class:`rlpf.RLPF` optimiser; it is advanced in place and returned.
    trial:
        Runs one trial of θ (a float64 array of shape ``(d,)``, a copy) and
        returns its reward.
    n_trials:
        Trials to tell in this call (dropped trials do not count).
    checkpoint:
        A file path: ``opt.save`` writes it at the start, every ``every``
        completed trials and on any exit, holding the state after the last completed trial
        (see the module docs). None: no checkpoints.
    every:
        Completed trials (told or dropped) between periodic checkpoints.
    on_error:
        ``"raise"``, ``"skip"`` or ``"worst"``: what a trial that raises or
        returns NaN/±inf leads to (see the module docs).
    callback:
        ``callback(opt, info)`` after every completed trial, with a
        :class:`TrialInfo`; a truthy return value ends the run (after the
        checkpoint).
    progress:
        Show a tqdm progress bar with the best reward and the failure counts.
    stats:
        A :class:`RunStats` to fill in (the counts are also logged at INFO
        on exit, logger ``rlpf.online``).
    max_errors:
        With ``"skip"`` or ``"worst"``, raise RuntimeError (after the
        checkpoint) once more than this many trials have failed; None allows
        ``n_trials`` failures, so a trial that always fails cannot loop forever.

    Returns
    -------
    RLPF
        ``opt``.

    Raises
    ------
    ValueError
        For a non-positive ``n_trials``, ``every`` or ``max_errors`` (0 is
        allowed for the latter), an unknown ``on_error``, or (with
        ``"raise"``) a trial returning NaN/±inf.
    TypeError
        If ``opt`` is not an RLPF, ``trial`` is not callable, or a trial
        returns something that is not a real number.
    """
    from ._rlpf import RLPF

    if not isinstance(opt, RLPF):
        raise TypeError(f"opt must be an rlpf.RLPF, got {opt!r}")
    if not callable(trial):
        raise TypeError(f"trial must be callable, got {trial!r}")
    total = positive_int(n_trials, "n_trials")
    period = positive_int(every, "every")
    if on_error not in _ON_ERROR:
        raise ValueError(f"on_error must be 'raise', 'skip' or 'worst', got {on_error!r}")
    if max_errors is None:
        error_limit = total
    elif (
        isinstance(max_errors, bool)
        or not isinstance(max_errors, SupportsIndex)
        or (int(max_errors) < 0)
    ):
        raise ValueError(f"max_errors must be an integer >= 0 or None, got {max_errors!r}")
    else:
        error_limit = int(max_errors)
    if checkpoint is not None and not isinstance(checkpoint, (str, os.PathLike)):
        raise ValueError(f"checkpoint must be a path or None, got {checkpoint!r}")
    if callback is not None and not callable(callback):
        raise TypeError(f"callback must be callable, got {callback!r}")
    counts = stats if stats is not None else RunStats()
    loop = _Run(opt, trial, checkpoint, period, on_error, callback, progress, counts, error_limit)
    loop.run(total)
    return opt


class _Run:
    """One call of :func:`run`: its state between trials and its exit checkpoint."""

    def __init__(
        self,
        opt: RLPF,
        trial: Callable[[NDArray[np.float64]], Any],
        checkpoint: _Path | None,
        period: int,
        on_error: str,
        callback: Callable[[RLPF, TrialInfo], Any] | None,
        progress: bool,
        counts: RunStats,
        error_limit: int,
    ) -> None:
        self.opt, self.trial, self.checkpoint, self.period = opt, trial, checkpoint, period
        self.on_error, self.callback, self.progress = on_error, callback, progress
        self.counts, self.error_limit = counts, error_limit
        self.journal: _Journal | None = None
        self.phase = _Phase.CLEAN
        self.pending: tuple[NDArray[np.float64], float | None] | None = None
        self.completed = self.told_here = 0

    def run(self, total: int) -> None:
        bar = tqdm(total=total, disable=not self.progress, desc="rlpf", unit="trial")
        try:
            if self.checkpoint is not None:
                self.write(self.opt)  # the base the exit checkpoint is rebuilt from
                self.journal = _Journal(self.opt, self.checkpoint)
            while self.told_here < total:
                if self.step(bar):
                    break
        except BaseException:
            if self.checkpoint is not None:
                self.write(self.exact_state())
            raise
        else:
            if self.checkpoint is not None:
                self.write(self.opt)
        finally:
            bar.close()
            c = self.counts
            _log.info(
                "rlpf.online.run: %d told, %d skipped, %d told as worst, %d raised, "
                "%d non-finite, %d checkpoints",
                c.told,
                c.skipped,
                c.worst,
                c.errors,
                c.non_finite,
                c.checkpoints,
            )

    def step(self, bar: Any) -> bool:
        """One trial: ask, run, tell (or drop); True when the callback ends the run."""
        opt, counts = self.opt, self.counts
        self.phase = _Phase.ASKED
        theta = opt.ask()
        failure, reward = self.evaluate(theta)
        status = "told"
        told: float | None = reward
        if failure is not None:
            counts.last_error = failure
            if counts.failed > self.error_limit:
                raise RuntimeError(
                    f"max_errors: more than {self.error_limit} trials failed; the last: {failure}"
                )
            told = _worst_reward(opt) if self.on_error == "worst" else None
            status = "skipped" if told is None else "worst"

        if told is None:
            if self.journal is not None:
                self.journal.entries.append((theta, None))
            self.phase = _Phase.CLEAN
            counts.skipped += 1
        else:
            self.pending = (theta, told)
            self.phase = _Phase.TELLING
            opt.tell(theta, told)
            if self.journal is not None:
                self.journal.entries.append(self.pending)
            self.phase = _Phase.CLEAN
            counts.told += 1
            self.told_here += 1
            counts.worst += status == "worst"
            bar.update(1)
        self.completed += 1

        if self.journal is not None and self.completed % self.period == 0:
            self.write(opt)
            self.journal.rebase(opt)
        if self.progress:
            best = opt.best
            post = {"best": f"{best[1]:.6g}"} if best is not None else {}
            if counts.failed:
                post.update(skipped=str(counts.skipped), worst=str(counts.worst))
            bar.set_postfix(post, refresh=False)
        return self.callback is not None and bool(
            self.callback(opt, TrialInfo(self.completed - 1, theta, told, status, counts))
        )

    def evaluate(self, theta: NDArray[np.float64]) -> tuple[str | None, float]:
        """Runs the trial: (None, reward), or (what failed, NaN) under "skip" and "worst"."""
        counts = self.counts
        try:
            value = self.trial(theta.copy())
        except Exception as exc:
            if self.on_error == "raise":
                raise
            counts.errors += 1
            return repr(exc), math.nan
        try:
            reward = float(value)
        except (TypeError, ValueError):
            raise TypeError(f"trial must return a real number, got {value!r}") from None
        if not math.isfinite(reward):
            if self.on_error == "raise":
                raise ValueError(
                    f"trial returned a non-finite reward {reward!r} for theta {theta!r}"
                )
            counts.non_finite += 1
            return f"non-finite reward {reward!r}", math.nan
        return None, reward

    def write(self, state: RLPF) -> None:
        assert self.checkpoint is not None
        state.save(self.checkpoint)
        self.counts.checkpoints += 1

    def exact_state(self) -> RLPF:
        """The state after the last completed trial (module docs, "The checkpoint")."""
        if self.phase is _Phase.CLEAN or self.journal is None:
            return self.opt
        before = self.journal.replay()
        entries = self.journal.entries
        if self.phase is _Phase.TELLING and not (entries and entries[-1] is self.pending):
            # The tell may or may not have gone through: compare with "asked, not told".
            probe = before.copy()
            probe.ask()
            if probe.to_bytes() != self.opt.to_bytes():
                return self.opt  # told: opt is right after it
        return before
