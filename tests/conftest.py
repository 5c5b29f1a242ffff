"""Shared helpers for the rlpf test-suite (exposed as fixtures)."""

from __future__ import annotations

import importlib.util
import math
import os
import sys
from collections.abc import Callable, Iterator
from contextlib import AbstractContextManager, contextmanager
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np
import pytest
from hypothesis import settings
from numpy.typing import NDArray

# Deterministic hypothesis runs: fixed example database-free seeds, no deadline
# (the first call of a compiled extension can be slow on a busy machine).
settings.register_profile("rlpf", deadline=None, derandomize=True, max_examples=25)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "rlpf"))

BENCHES = Path(__file__).resolve().parents[1] / "benches"


def _load_bench(script: str, name: str) -> ModuleType:
    """A script of benches/ (no package) imported as the module `name`."""
    spec = importlib.util.spec_from_file_location(name, BENCHES / script)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module  # dataclasses and pickling look the module up
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="session")
def load_bench() -> Callable[[str, str], ModuleType]:
    """`load_bench("bbob.py", "bbob_bench")`: a benchmark script as a module."""
    return _load_bench


def _value_forms(value: object) -> list[str]:
    """Spellings of ``value`` an error message may use (Python or Rust formatting)."""
    if isinstance(value, str):
        return [value]
    if isinstance(value, bool):
        return [str(value), str(value).lower()]
    if isinstance(value, int):
        return [str(value)]
    if isinstance(value, float):
        if math.isnan(value):
            return ["nan"]
        if math.isinf(value):
            return ["-inf"] if value < 0 else ["inf"]
        # Python repr, %g, Rust's Display (positional, shortest round-trip digits)
        # and numpy's array printing ("-1.e-12")
        forms = [
            repr(value),
            f"{value:g}",
            np.format_float_positional(value, trim="-"),
            np.format_float_scientific(value, trim="-"),
            np.format_float_scientific(value, trim="."),
        ]
        if value.is_integer():
            forms.append(str(int(value)))
        return forms
    return [str(value)]


@contextmanager
def _raises_named(name: str, *values: object) -> Iterator[pytest.ExceptionInfo[ValueError]]:
    """Expect a ValueError whose message names ``name`` and shows each of ``values``.

    ``name`` may list alternatives separated by ``|`` (e.g. ``"theta|reward"``).
    """
    with pytest.raises(ValueError) as info:
        yield info
    message = str(info.value).lower()
    names = name.lower().split("|")
    assert any(n in message for n in names), f"message does not name {name!r}: {info.value}"
    for value in values:
        forms = _value_forms(value)
        assert any(form.lower() in message for form in forms), (
            f"message does not show the value {value!r} (looked for {forms}): {info.value}"
        )


RaisesNamed = Callable[..., AbstractContextManager[pytest.ExceptionInfo[ValueError]]]


@pytest.fixture
def raises_named() -> RaisesNamed:
    """``with raises_named("decay", 0.0): ...`` -- a ValueError naming argument and value."""
    return _raises_named


def bowl(thetas: NDArray[np.float64], bounds: NDArray[np.float64]) -> NDArray[np.float64]:
    """Positive reward, maximal (10) at 30% of the box width in every dimension.

    Works for ``(d,)`` or ``(k, d)`` input; positive so that every transform
    (identity and power included) accepts it.
    """
    u = (np.asarray(thetas, dtype=np.float64) - bounds[:, 0]) / (bounds[:, 1] - bounds[:, 0])
    return np.asarray(10.0 - np.sum((u - 0.3) ** 2, axis=-1), dtype=np.float64)


Drive = Callable[..., NDArray[np.float64]]


def _drive(
    opt: Any,
    steps: int,
    *,
    batch: int | None = None,
    reward: Callable[[NDArray[np.float64]], Any] | None = None,
) -> NDArray[np.float64]:
    """Run ``steps`` ask/tell rounds (single asks, or asks of ``batch``); return all asks (k, d)."""
    bounds = opt.bounds

    def default_reward(t: NDArray[np.float64]) -> Any:
        values = bowl(t, bounds)
        return float(values) if values.ndim == 0 else values

    fn = default_reward if reward is None else reward
    asked: list[NDArray[np.float64]] = []
    for _ in range(steps):
        if batch is None:
            theta = opt.ask()
            opt.tell(theta, fn(theta))
            asked.append(np.asarray(theta)[None, :])
        else:
            thetas = opt.ask(batch)
            opt.tell(thetas, fn(thetas))
            asked.append(np.asarray(thetas))
    if not asked:
        return np.empty((0, opt.dim))
    return np.concatenate(asked, axis=0)


@pytest.fixture
def drive() -> Drive:
    """``drive(opt, steps, batch=None, reward=None)``: scripted ask/tell rounds; returns asks."""
    return _drive


@pytest.fixture
def bowl_reward() -> Callable[[NDArray[np.float64], NDArray[np.float64]], NDArray[np.float64]]:
    """The positive test reward :func:`bowl` (``bowl(thetas, bounds)``)."""
    return bowl
