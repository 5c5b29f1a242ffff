"""Argument checks shared by the Python drivers (private): one rule, one message.

Each check returns the value in its canonical type or raises ``ValueError``
naming the argument and showing the value, as every rlpf call does.
"""

from __future__ import annotations

import importlib
import math
import numbers
import operator
from collections.abc import Callable, Sequence
from types import ModuleType
from typing import Any, SupportsIndex

__all__ = [
    "callables",
    "finite_real",
    "integer",
    "optional_positive_int",
    "positive_int",
    "positive_real",
    "require",
]


def integer(value: object, name: str, minimum: int = 0) -> int:
    """``value`` as an int >= ``minimum``; bools and floats are refused.

    Raises ValueError naming ``name`` and the value otherwise.

    >>> integer(3, "n")
    3
    >>> integer(0, "n_trials", 1)
    Traceback (most recent call last):
    ...
    ValueError: n_trials must be a positive integer, got 0
    """
    if isinstance(value, SupportsIndex) and not isinstance(value, bool):
        try:
            number = operator.index(value)
        except TypeError:
            number = None
        if number is not None and number >= minimum:
            return number
    rule = "a positive integer" if minimum == 1 else f"an integer >= {minimum}"
    raise ValueError(f"{name} must be {rule}, got {value!r}")


def positive_int(value: object, name: str) -> int:
    """``value`` as an int >= 1 (see :func:`integer`)."""
    return integer(value, name, 1)


def optional_positive_int(value: object, name: str) -> int | None:
    """``None``, or ``value`` as an int >= 1."""
    return None if value is None else positive_int(value, name)


def _real(value: object) -> float | None:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        return None
    return float(value)


def finite_real(value: object, name: str) -> float:
    """Return ``value`` as a finite float (bools rejected), else raise ValueError."""
    number = _real(value)
    if number is None or not math.isfinite(number):
        raise ValueError(f"{name} must be a finite real number, got {value!r}")
    return number


def positive_real(value: object, name: str) -> float:
    """Return ``value`` as a float > 0 (``inf`` allowed: no limit), else raise ValueError."""
    number = _real(value)
    if number is None or math.isnan(number) or number <= 0:
        raise ValueError(f"{name} must be a positive number of seconds, got {value!r}")
    return number


def callables(value: object, name: str) -> list[Callable[..., Any]]:
    """``None`` -> [], one callable -> [it], a sequence of callables -> a list of them."""
    if value is None:
        return []
    if callable(value):
        return [value]
    if isinstance(value, Sequence) and not isinstance(value, (str, bytes)):
        items = list(value)
        for item in items:
            if not callable(item):
                raise ValueError(f"{name} must be callables, got {item!r} in {value!r}")
        return items
    raise ValueError(f"{name} must be a callable or a sequence of callables, got {value!r}")


def require(module: str, feature: str, extra: str) -> ModuleType:
    """Import ``module`` or raise ImportError saying which extra of rlpf installs it."""
    try:
        return importlib.import_module(module)
    except ImportError as exc:
        raise ImportError(
            f"{feature} needs {module.split('.')[0]}: pip install 'rlpf[{extra}]'"
        ) from exc
