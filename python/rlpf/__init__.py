"""rlpf: global direct policy search by particle filtering.

RLPF (Kormushev & Caldwell, "Direct Policy Search Reinforcement Learning
based on Particle Filtering") treats the reward landscape R(θ) over a box Θ
of policy parameters as an unnormalised density and samples it with a
particle filter. Every trial becomes a particle; a new θ is drawn uniformly
from Θ (exploration) or from a particle picked in proportion to g(R) plus a
decaying noise (exploitation). The algorithm runs in a Rust core; this
package is its ask/tell front end.

>>> import rlpf
>>> from rlpf.problems import paper_2d, PAPER_2D_BOUNDS
>>> opt = rlpf.RLPF(PAPER_2D_BOUNDS, seed=0, n_explore=400)
>>> for _ in range(2000):
...     theta = opt.ask()
...     opt.tell(theta, paper_2d(theta))
>>> bool(opt.best[1] > 999.0)
True

The options of ``RLPF(bounds, *, ...)``, their defaults and meaning are in
``help(rlpf.RLPF)``; ``rlpf.DEFAULTS`` holds the defaults as the core uses
them (the paper gives none for ε0, λ, g or P_explore after the initial
phase; the README says why each was chosen). A checkpoint that does not
restore raises :class:`CheckpointError`, a ``ValueError``.

``opt.modes(*, min_reward=None, radius=None)`` lists the distinct optima found
so far, best first, as :class:`Mode` objects (``theta``, ``reward``, ``count``
of particles in the basin, their RMS ``spread`` around ``theta``, ``index``).
It is nearest-better clustering (Preuss 2010) of the particles, with a cut that
also compares each edge with the particle's nearest-neighbour distance; no new
trial is evaluated. ``min_reward`` is a reward (a cost with maximize=False) or
a string such as ``"95%"``: within 5% of |best| of the best. ``radius`` (in
parameter units) merges a mode into a better one closer than it.
"""

from __future__ import annotations

import importlib
from typing import Any

from . import problems
from ._rlpf import DEFAULTS, FORMAT_VERSION, RLPF, CheckpointError, Mode, __version__
from .optimize import OptimizeResult, optimize

# Submodules imported on first use (PEP 562), so that ``import rlpf`` stays
# light and loads no optional dependency: ``rlpf.rl`` needs gymnasium,
# ``rlpf.ray`` Ray, ``rlpf.optuna`` Optuna, ``rlpf.plot`` matplotlib, each
# named with its extra when missing.
_SUBMODULES = (
    "baselines",
    "experiments",
    "online",
    "optuna",
    "plot",
    "ray",
    "rl",
    "space",
)


def __getattr__(name: str) -> Any:
    if name in _SUBMODULES:
        module = importlib.import_module(f".{name}", __name__)
        globals()[name] = module
        return module
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_SUBMODULES))


__all__ = [
    "DEFAULTS",
    "FORMAT_VERSION",
    "RLPF",
    "CheckpointError",
    "Mode",
    "OptimizeResult",
    "__version__",
    "optimize",
    "problems",
]
