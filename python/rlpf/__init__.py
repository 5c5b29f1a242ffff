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

Options of ``RLPF(bounds, *, ...)`` and their defaults (the paper gives none
for ε0, λ, g or P_explore after the initial phase; see the README):

- ``seed=None``: int >= 0; None draws one from the OS (read it back as ``opt.seed``).
- ``n_explore=None``: L, the initial phase of pure exploration; None is 10·d.
- ``p_explore=0.02``: P_explore after the initial phase; or a callable
  ``n -> probability`` (slower: one Python call per ask); or a tuple
  ``("constant", p)``, ``("initial", floor)``, ``("linear", floor, over)``,
  ``("exponential", floor, rate)``.
- ``eps0=None``: noise scale in parameter units, scalar or per dimension;
  None is 5% of each dimension's width.
- ``noise_scale="local"``: each particle carries its own noise scale, adapted
  by the 1/5th success rule, so every mode is refined on its own clock; or
  "global", the paper's single schedule ε_n = ε0·λ^(n−L−1).
- ``sharing=True``: divide each particle's weight by the number of particles
  already told in its cell (cells of width eps0), so equally good optima share
  the effort instead of the first-found one taking it all (fitness sharing).
- ``decay=None``: λ in ε_n = ε0·λ^(n−L−1); None is 1 with the local noise
  scale and 0.999 with the global one.
- ``transform="exp"``: g, one of "identity" (g = R, needs R > 0), "shift"
  (R − min R + 1% of the spread), "power" ((1 + R)^power for R >= 0),
  "exp" (exp(β(R − max R))), or a callable reward -> weight > 0 (slower). The
  callable receives rewards in the maximised sense (−cost when maximize=False).
- ``beta=20.0``, ``relative_beta=True``: β of "exp"; relative means
  β = beta / (reward spread), which makes the default scale-free.
- ``power=2.0``: the exponent of "power" (the paper's (1 + R)²), in (0, 100].
- ``variant="sis"``: the paper's SIS, or "sir" with resampling.
- ``resampling="systematic"``: "multinomial", "stratified", "systematic",
  "residual" (SIR resampling and the parents of ``ask(n)``).
- ``capacity=None``: SIR only; on reaching it the set is resampled to half.
- ``ess_threshold=0.5``: SIR resamples when ESS < ess_threshold·n.
- ``boundary="reflect"``: "clip", "reflect" or "resample" for noisy θ outside Θ.
- ``noise="gaussian"``: or "uniform".
- ``maximize=True``: False minimises costs; rewards and best are then costs.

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
from ._rlpf import FORMAT_VERSION, RLPF, Mode, __version__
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
    "FORMAT_VERSION",
    "RLPF",
    "Mode",
    "OptimizeResult",
    "__version__",
    "optimize",
    "problems",
]
