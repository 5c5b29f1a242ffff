"""Argument checks shared by the Python drivers: one rule, one message."""

from __future__ import annotations

import operator
from typing import SupportsIndex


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
