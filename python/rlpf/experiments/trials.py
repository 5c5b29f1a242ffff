"""The experiments' optimisers by name, their trial loop, sizes, and the library's defaults."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "N_EXPLORE_1D",
    "N_EXPLORE_2D",
    "TRIALS_2D",
    "Method",
    "Progress",
    "library_defaults",
    "make_method",
    "p_explore_floor",
    "run_trials",
]

#: Trials of the 2-D experiments (Figure 3(b): 2000 in total).
TRIALS_2D = 2000
#: L of the 2-D experiment: "the first 400 trials are exploratory global random trials".
N_EXPLORE_2D = 400
#: L of the 1-D experiments (the paper gives none; a fifth of the 100 trials of Figure 2).
N_EXPLORE_1D = 20

#: Called with the number of trials just completed (drives a progress bar).
Progress = Callable[[int], object]
Reward = Callable[[NDArray[np.float64]], Any]
Array = NDArray[np.float64]


class Method(Protocol):
    """What the experiments need of an optimiser: the ask/tell protocol of :class:`rlpf.RLPF`."""

    def ask(self) -> Array: ...
    def tell(self, theta: ArrayLike, reward: ArrayLike) -> None: ...
    @property
    def thetas(self) -> Array: ...
    @property
    def rewards(self) -> Array: ...


def make_method(name: str, bounds: ArrayLike, seed: int, **options: Any) -> Method:
    """An optimiser by name: ``"rlpf"`` (:class:`rlpf.RLPF`), ``"grs"`` or ``"power"``.

    ``options`` go to the constructor. RLPF runs the particle search
    (``search="particles"``, the paper's Algorithm 1) unless ``options`` say
    otherwise; the paper-task experiments pass only ``n_explore``, so they run
    it with the library's noise, sharing and transform defaults. The library's
    default search, the lineages, is one row of the sensitivity sweep.
    """
    if name == "rlpf":
        import rlpf

        return rlpf.RLPF(bounds, seed=seed, **{"search": "particles", **options})
    from rlpf.baselines import GRS, PoWER

    if name == "grs":
        return GRS(bounds, seed=seed, **options)
    if name == "power":
        return PoWER(bounds, seed=seed, **options)
    raise ValueError(f"method must be 'rlpf', 'grs' or 'power', got {name!r}")


def run_trials(
    opt: Method,
    reward: Reward,
    n_trials: int,
    after_ask: Callable[[Method], object] | None = None,
) -> None:
    """``n_trials`` rounds of ask, evaluate, tell, one trial at a time as in Algorithm 1.

    Batch asks would draw several θ from the same particle set, which is not
    the paper's sequential algorithm; a single ask/tell costs about a
    microsecond, so the reward function dominates anyway.
    """
    for _ in range(n_trials):
        theta = opt.ask()
        if after_ask is not None:
            after_ask(opt)
        opt.tell(theta, float(reward(theta)))


def library_defaults() -> dict[str, Any]:
    """The option defaults of the installed library, as the core exports them (``rlpf.DEFAULTS``).

    The report quotes them, so it states the defaults the experiments ran
    with rather than a copy that could go stale.
    """
    import rlpf

    return dict(rlpf.DEFAULTS)


def p_explore_floor() -> float:
    """The default P_explore after the initial phase."""
    return float(library_defaults()["p_explore"])
