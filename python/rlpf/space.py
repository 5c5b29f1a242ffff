"""Search spaces: floats, log scales, integers and choices, nested in dicts.

The core optimises over a box of floats. A :class:`Space` maps a dict of
parameters onto that box, one coordinate a parameter, and back; an
:class:`Optimizer` asks and tells dicts through it::

    from rlpf.space import Choice, Float, Int, Optimizer

    opt = Optimizer({"lr": Float(1e-5, 1e-1, log=True), "layers": Int(1, 8),
                     "act": Choice(["relu", "tanh"])}, seed=0)
    params = opt.ask()                 # {"lr": 0.0031..., "layers": 3, "act": "tanh"}
    opt.tell(params, train(**params))  # rewards are maximised

How each parameter is encoded, and why the noise and sharing respect it:

- ``Float(low, high)``: the coordinate is the value; ``log=True`` puts
  ln(value) on the box, so the noise is relative (a learning rate moves by
  factors, not by steps of 1e-5).
- ``Int(low, high)``: integer k owns the cell [k − 0.5, k + 0.5) of the
  coordinate; decoding rounds. The noise scale ε0 is a whole number of
  steps, at least one, so the sharing cells (ε0 wide, from the lower
  bound) hold whole integers, never a part of one. A child moves to another
  integer only when its noise crosses a cell edge: with probability set by
  its parent's step size, which the 1/5th success rule adapts, as CMA-ES
  with margin (CMAwM) turns its step size into the probability of an
  integer change. ``log=True`` encodes ln(k) on [ln(low − 0.5),
  ln(high + 0.5)] (low >= 1); its cells are log-spaced, not whole steps.
- ``Choice(options)``: option i owns the cell [i, i + 1) and ε0 is one
  category, so every option is a sharing cell of its own. A child switches
  category with the probability that its step size gives to leaving the
  cell, learned as above, and moves to a neighbouring option more often
  than to a far one: the ordered transitions of nevergrad's
  ``TransitionChoice``. Put options that behave alike next to each other.

Exploration (``p_explore``, 2% of the asks by default) draws the box
uniformly, so every integer and every option keeps a probability of at
least p_explore / (number of values) on every ask; that is the lower bound
CatCMA's margin keeps on its category probabilities, here without a
parameter of its own.

A told dict that was asked is told with the exact coordinates that were
asked, so the particle, its lineage and its step size are those the core
drew; a dict that was never asked is encoded at the centre of its cells.
"""

from __future__ import annotations

import collections
import copy
import math
import os
import pickle
import tempfile
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import _checks
from ._rlpf import RLPF

__all__ = ["Choice", "Float", "Int", "Optimizer", "Space", "SpaceMode"]

# The core's default noise scale: 5% of each dimension's width.
_EPS0_SHARE = 0.05
# Asked dicts remembered for an exact tell; the oldest are forgotten first.
_PENDING_LIMIT = 1 << 16


class _Parameter:
    """One coordinate of the box: its bounds, its noise scale and the codec."""

    def box(self) -> tuple[float, float]:
        raise NotImplementedError

    def eps0(self) -> float:
        low, high = self.box()
        return _EPS0_SHARE * (high - low)

    def encode(self, value: Any) -> float:
        raise NotImplementedError

    def decode(self, x: float) -> Any:
        raise NotImplementedError


def _real_bounds(low: object, high: object, name: str) -> tuple[float, float]:
    lo = _checks.finite_real(low, f"{name} low")
    hi = _checks.finite_real(high, f"{name} high")
    if not lo < hi:
        raise ValueError(f"{name}: low must be below high, got low={low!r}, high={high!r}")
    return lo, hi


class Float(_Parameter):
    """A real parameter in [low, high]; ``log=True`` searches ln(value) (needs low > 0)."""

    def __init__(self, low: float, high: float, *, log: bool = False) -> None:
        self.low, self.high = _real_bounds(low, high, "Float")
        self.log = bool(log)
        if self.log and self.low <= 0:
            raise ValueError(f"Float(log=True) needs low > 0, got low={low!r}")

    def __repr__(self) -> str:
        return f"Float({self.low!r}, {self.high!r}, log={self.log})"

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Float) and (self.low, self.high, self.log) == (
            other.low,
            other.high,
            other.log,
        )

    def __hash__(self) -> int:
        return hash((Float, self.low, self.high, self.log))

    def box(self) -> tuple[float, float]:
        if self.log:
            return math.log(self.low), math.log(self.high)
        return self.low, self.high

    def encode(self, value: Any) -> float:
        v = _checks.finite_real(value, "Float value")
        if not self.low <= v <= self.high:
            raise ValueError(f"value {value!r} outside Float({self.low!r}, {self.high!r})")
        return math.log(v) if self.log else v

    def decode(self, x: float) -> float:
        v = math.exp(x) if self.log else float(x)
        return min(max(v, self.low), self.high)  # exp(ln(high)) may round past high


class Int(_Parameter):
    """An integer parameter in low..high (both included); ``log=True`` needs low >= 1."""

    def __init__(self, low: int, high: int, *, log: bool = False) -> None:
        self.low = _integer(low, "Int low")
        self.high = _integer(high, "Int high")
        if not self.low < self.high:
            raise ValueError(f"Int: low must be below high, got low={low!r}, high={high!r}")
        self.log = bool(log)
        if self.log and self.low < 1:
            raise ValueError(f"Int(log=True) needs low >= 1, got low={low!r}")

    def __repr__(self) -> str:
        return f"Int({self.low!r}, {self.high!r}, log={self.log})"

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Int) and (self.low, self.high, self.log) == (
            other.low,
            other.high,
            other.log,
        )

    def __hash__(self) -> int:
        return hash((Int, self.low, self.high, self.log))

    def box(self) -> tuple[float, float]:
        low, high = self.low - 0.5, self.high + 0.5
        return (math.log(low), math.log(high)) if self.log else (low, high)

    def eps0(self) -> float:
        if self.log:
            return super().eps0()
        # whole steps, so that the sharing cells, ε0 wide from low − 0.5, hold whole integers
        return float(max(1, round(_EPS0_SHARE * (self.high - self.low + 1))))

    def encode(self, value: Any) -> float:
        k = _integer(value, "Int value")
        if not self.low <= k <= self.high:
            raise ValueError(f"value {value!r} outside Int({self.low!r}, {self.high!r})")
        return math.log(k) if self.log else float(k)

    def decode(self, x: float) -> int:
        v = math.exp(x) if self.log else x
        return min(max(math.floor(v + 0.5), self.low), self.high)


class Choice(_Parameter):
    """One of ``options`` (any values comparable with ==); neighbours in the list are near."""

    def __init__(self, options: Sequence[Any]) -> None:
        if isinstance(options, (str, bytes)) or not isinstance(options, Sequence):
            raise ValueError(f"Choice options must be a list of values, got {options!r}")
        self.options = list(options)
        if len(self.options) < 1:
            raise ValueError(f"Choice needs at least one option, got {options!r}")

    def __repr__(self) -> str:
        return f"Choice({self.options!r})"

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Choice) and self.options == other.options

    def __hash__(self) -> int:
        return hash((Choice, len(self.options)))

    def box(self) -> tuple[float, float]:
        return 0.0, float(len(self.options))

    def eps0(self) -> float:
        return 1.0  # one category: each option is a sharing cell

    def index(self, value: Any) -> int:
        for i, option in enumerate(self.options):
            if option is value:
                return i
        for i, option in enumerate(self.options):
            try:
                if bool(option == value):
                    return i
            except (TypeError, ValueError):  # e.g. arrays compared elementwise
                continue
        raise ValueError(f"value {value!r} is not one of the Choice options {self.options!r}")

    def encode(self, value: Any) -> float:
        return self.index(value) + 0.5

    def decode(self, x: float) -> Any:
        i = min(max(int(math.floor(x)), 0), len(self.options) - 1)
        return self.options[i]


def _integer(value: object, name: str) -> int:
    if isinstance(value, bool):
        raise ValueError(f"{name} must be an integer, got {value!r}")
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)) and float(value).is_integer():
        return int(value)
    raise ValueError(f"{name} must be an integer, got {value!r}")


Path = tuple[str, ...]
SpaceSpec = Mapping[str, Any]


def _flatten(spec: Mapping[str, Any], prefix: Path = ()) -> Iterator[tuple[Path, Any]]:
    for key, value in spec.items():
        if not isinstance(key, str):
            raise ValueError(f"space keys must be strings, got {key!r}")
        path = (*prefix, key)
        if isinstance(value, Mapping):
            if not value:
                raise ValueError(f"space entry {'.'.join(path)!r} is an empty dict")
            yield from _flatten(value, path)
        else:
            yield path, value


class Space:
    """A (nested) dict of parameters mapped onto the core's box, one coordinate each.

    Entries that are not :class:`Float`, :class:`Int` or :class:`Choice`
    are constants, copied into every decoded dict.
    """

    def __init__(self, spec: SpaceSpec) -> None:
        if isinstance(spec, Space):
            spec = spec.spec
        if not isinstance(spec, Mapping):
            raise ValueError(f"space must be a dict of parameters, got {spec!r}")
        # the nested dicts are copied; parameters and constants are shared, not copied
        self.spec: dict[str, Any] = _copy_dicts(spec)
        entries = list(_flatten(self.spec))
        self.paths: list[Path] = [p for p, v in entries if isinstance(v, _Parameter)]
        self.parameters: list[_Parameter] = [v for _, v in entries if isinstance(v, _Parameter)]
        self.constants: list[tuple[Path, Any]] = [
            (p, v) for p, v in entries if not isinstance(v, _Parameter)
        ]
        if not self.parameters:
            raise ValueError(f"space has no Float, Int or Choice parameter: {spec!r}")

    def __repr__(self) -> str:
        return f"Space({self.spec!r})"

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Space) and self.spec == other.spec

    @property
    def names(self) -> list[str]:
        """Dotted names of the parameters, in coordinate order (``"model.layers"``)."""
        return [".".join(p) for p in self.paths]

    @property
    def dim(self) -> int:
        return len(self.parameters)

    @property
    def bounds(self) -> NDArray[np.float64]:
        """The core's box, shape ``(d, 2)``."""
        return np.array([p.box() for p in self.parameters], dtype=np.float64)

    @property
    def eps0(self) -> NDArray[np.float64]:
        """The noise scale (and sharing cell width) of each coordinate, shape ``(d,)``."""
        return np.array([p.eps0() for p in self.parameters], dtype=np.float64)

    def decode(self, theta: ArrayLike) -> dict[str, Any]:
        """The dict of parameters at the point ``theta`` of the box."""
        x = np.asarray(theta, dtype=np.float64)
        if x.shape != (self.dim,):
            raise ValueError(f"theta must have shape ({self.dim},), got shape {x.shape}")
        out: dict[str, Any] = {}
        for path, value in self.constants:
            _put(out, path, copy.deepcopy(value))
        for path, param, xi in zip(self.paths, self.parameters, x):
            _put(out, path, param.decode(float(xi)))
        return _ordered_like(self.spec, out)

    def encode(self, params: Mapping[str, Any]) -> NDArray[np.float64]:
        """A point of the box that decodes to ``params`` (the centre of its cells)."""
        if not isinstance(params, Mapping):
            raise ValueError(f"params must be a dict, got {params!r}")
        theta = np.empty(self.dim, dtype=np.float64)
        for i, (path, param) in enumerate(zip(self.paths, self.parameters)):
            node: Any = params
            for key in path:
                if not isinstance(node, Mapping) or key not in node:
                    raise ValueError(f"params lack {'.'.join(path)!r}: {params!r}")
                node = node[key]
            try:
                theta[i] = param.encode(node)
            except ValueError as exc:
                raise ValueError(f"params[{'.'.join(path)!r}]: {exc}") from None
        return theta


def _copy_dicts(spec: Mapping[str, Any]) -> dict[str, Any]:
    return {k: _copy_dicts(v) if isinstance(v, Mapping) else v for k, v in spec.items()}


def _put(out: dict[str, Any], path: Path, value: Any) -> None:
    node = out
    for key in path[:-1]:
        node = node.setdefault(key, {})
    node[path[-1]] = value


def _ordered_like(spec: Mapping[str, Any], out: dict[str, Any]) -> dict[str, Any]:
    """``out`` with its keys in the order of ``spec``, at every level."""
    return {
        key: _ordered_like(value, out[key]) if isinstance(value, Mapping) else out[key]
        for key, value in spec.items()
    }


@dataclass(frozen=True)
class SpaceMode:
    """A mode of :meth:`Optimizer.modes`: :class:`rlpf.Mode` with its θ decoded."""

    params: dict[str, Any]
    reward: float
    count: int
    spread: float
    index: int
    theta: NDArray[np.float64]


Params = dict[str, Any]
_Pending = tuple[Params, NDArray[np.float64]]


class Optimizer:
    """RLPF over a :class:`Space`: asks and tells dicts of parameters.

    ``Optimizer(space, **options)`` takes a :class:`Space` or the dict that
    defines one, and the options of :class:`rlpf.RLPF` (``seed``,
    ``n_explore``, ``maximize``, ...) except ``eps0``, which the space sets
    per parameter (see :mod:`rlpf.space`); ``x0``, the first trial, is a
    dict of parameters, as ``ask`` returns. ``opt.rlpf`` is the core
    optimiser, on the encoded box.

    State is exact: ``to_bytes``/``from_bytes``, pickle and ``save``/
    ``load`` restore the space, the core (generator included) and the asks
    not yet told, so a restored optimiser asks what the original would.
    They use pickle: load only files you trust.
    """

    def __init__(self, space: Space | SpaceSpec, **options: Any) -> None:
        self.space = space if isinstance(space, Space) else Space(space)
        if "eps0" in options:
            raise ValueError(
                "eps0 is set per parameter by the space (5% of a Float's width, whole steps "
                f"for an Int, one option for a Choice), got eps0={options['eps0']!r}"
            )
        if options.get("x0") is not None:
            try:
                options["x0"] = self.space.encode(options["x0"])
            except ValueError as exc:
                raise ValueError(f"x0: {exc}") from None
        self.rlpf = RLPF(self.space.bounds, eps0=self.space.eps0, **options)
        # id(dict) -> (the dict as asked, its θ); the object is kept, so its id stays unique
        self._pending: collections.OrderedDict[int, tuple[Params, Params, NDArray[np.float64]]]
        self._pending = collections.OrderedDict()

    # -- ask and tell --------------------------------------------------------

    def _remember(self, theta: NDArray[np.float64]) -> Params:
        params = self.space.decode(theta)
        self._pending[id(params)] = (params, copy.deepcopy(params), theta.copy())
        while len(self._pending) > _PENDING_LIMIT:
            self._pending.popitem(last=False)
        return params

    def ask(self, n: int | None = None) -> Any:
        """One dict of parameters, or with ``n`` a list of ``n`` dicts."""
        if n is None:
            return self._remember(self.rlpf.ask())
        count = _checks.positive_int(n, "n")
        return [self._remember(theta) for theta in self.rlpf.ask(count)]

    def _theta(self, params: Mapping[str, Any]) -> tuple[NDArray[np.float64], int | None]:
        """The θ to tell for ``params``: the asked one if it was asked, else its encoding."""
        entry = self._pending.get(id(params))
        if entry is not None and entry[0] is params and entry[1] == params:
            return entry[2], id(params)
        for key in reversed(self._pending):  # the newest ask first, as the core matches
            _, snapshot, theta = self._pending[key]
            if snapshot == params:
                return theta, key
        return self.space.encode(params), None

    def tell(self, params: Any, reward: Any) -> None:
        """Tell one dict and its reward, or a list of dicts and their rewards.

        A batch is checked whole first: a rejected one changes nothing.
        """
        if isinstance(params, Mapping):
            theta, key = self._theta(params)
            self.rlpf.tell(theta, reward)
            if key is not None:
                del self._pending[key]
            return
        if isinstance(params, (str, bytes)) or not isinstance(params, Sequence):
            raise ValueError(f"params must be a dict or a list of dicts, got {params!r}")
        if not params:
            raise ValueError("params is an empty list")
        found = [self._theta(p) for p in params]
        keys = [key for _, key in found]
        if len({k for k in keys if k is not None}) < sum(k is not None for k in keys):
            # the same asked dict twice in one batch: its θ once, the rest encoded
            seen: set[int] = set()
            for i, key in enumerate(keys):
                if key is not None and key in seen:
                    found[i] = (self.space.encode(params[i]), None)
                    keys[i] = None
                elif key is not None:
                    seen.add(key)
        rewards = np.asarray(reward, dtype=np.float64)
        if rewards.shape != (len(params),):
            raise ValueError(
                f"reward must have shape ({len(params)},) for {len(params)} dicts, "
                f"got shape {rewards.shape}"
            )
        self.rlpf.tell(np.array([theta for theta, _ in found]), rewards)
        for key in keys:
            if key is not None:
                self._pending.pop(key, None)

    # -- what the particles hold, decoded -------------------------------------

    @property
    def best(self) -> tuple[Params, float] | None:
        """``(params, reward)`` of the best particle, or None before any tell."""
        best = self.rlpf.best
        if best is None:
            return None
        return self.space.decode(best[0]), best[1]

    @property
    def params(self) -> list[Params]:
        """Every particle's parameters, in tell order (``rlpf.rewards`` are their rewards)."""
        return [self.space.decode(theta) for theta in self.rlpf.thetas]

    def modes(
        self, *, min_reward: float | str | None = None, radius: float | None = None
    ) -> list[SpaceMode]:
        """:meth:`rlpf.RLPF.modes` on the encoded box, each mode's θ decoded.

        Distances (``radius``, ``spread``) are in encoded units: ln for log
        parameters, steps for integers, options for a choice.
        """
        return [
            SpaceMode(
                params=self.space.decode(m.theta),
                reward=m.reward,
                count=m.count,
                spread=m.spread,
                index=m.index,
                theta=m.theta,
            )
            for m in self.rlpf.modes(min_reward=min_reward, radius=radius)
        ]

    def __len__(self) -> int:
        return len(self.rlpf)

    # -- exact state ------------------------------------------------------------

    def _state(self) -> dict[str, Any]:
        return {
            "space": self.space.spec,
            "core": self.rlpf.to_bytes(),
            "pending": [(snapshot, theta) for _, snapshot, theta in self._pending.values()],
        }

    @classmethod
    def _from_state(cls, state: Mapping[str, Any], **callables: Any) -> Optimizer:
        opt = cls.__new__(cls)
        opt.space = Space(state["space"])
        opt.rlpf = RLPF.from_bytes(state["core"], **callables)
        opt._pending = collections.OrderedDict()
        for snapshot, theta in state["pending"]:
            params = copy.deepcopy(snapshot)
            opt._pending[id(params)] = (params, snapshot, np.asarray(theta, dtype=np.float64))
        return opt

    def to_bytes(self) -> bytes:
        return pickle.dumps(self._state(), protocol=pickle.HIGHEST_PROTOCOL)

    @classmethod
    def from_bytes(cls, data: bytes, **callables: Any) -> Optimizer:
        """Restore; ``p_explore=``/``transform=`` callables as for :meth:`rlpf.RLPF.from_bytes`."""
        return cls._from_state(pickle.loads(data), **callables)

    def __reduce__(self) -> tuple[Any, ...]:
        return (Optimizer.from_bytes, (self.to_bytes(),))

    def save(self, path: str | os.PathLike[str]) -> None:
        """Write :meth:`to_bytes` atomically: a temporary file, fsync, then rename."""
        target = os.fspath(path)
        folder = os.path.dirname(os.path.abspath(target))
        fd, tmp = tempfile.mkstemp(dir=folder, prefix=".rlpf-space-")
        try:
            with os.fdopen(fd, "wb") as fh:
                fh.write(self.to_bytes())
                fh.flush()
                os.fsync(fh.fileno())
            os.replace(tmp, target)
        except BaseException:
            if os.path.exists(tmp):
                os.unlink(tmp)
            raise

    @classmethod
    def load(cls, path: str | os.PathLike[str], **callables: Any) -> Optimizer:
        with open(path, "rb") as fh:
            return cls.from_bytes(fh.read(), **callables)
