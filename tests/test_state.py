"""Determinism and exact state: same seed and calls give bit-identical asks, also across
to_bytes/from_bytes, pickle and save/load."""

from __future__ import annotations

import pickle
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from numpy.typing import NDArray

import rlpf

BOX = [[-1.0, 2.0], [0.0, 1e-3], [-50.0, 50.0]]

CONFIGS: list[dict[str, Any]] = [
    {},
    {"n_explore": 0, "p_explore": 0.3},
    {"variant": "sir", "capacity": 12, "resampling": "multinomial"},
    {"variant": "sir", "capacity": 12, "resampling": "stratified"},
    {"variant": "sir", "capacity": 12, "resampling": "systematic"},
    {"variant": "sir", "capacity": 12, "resampling": "residual"},
    {"variant": "sir", "ess_threshold": 0.9},
    {"boundary": "clip", "noise": "uniform"},
    {"boundary": "resample", "eps0": [0.5, 1e-3, 30.0], "decay": 0.97},
    {"transform": "shift"},
    {"transform": "power", "power": 3.0},
    {"transform": "identity"},
    {"transform": "exp", "beta": 2.0, "relative_beta": False},
    {"maximize": False},
]
IDS = [repr(c) for c in CONFIGS]


def _reward(ts: NDArray[np.float64]) -> NDArray[np.float64]:
    """Positive, multimodal, defined on BOX; (k, d) -> (k,)."""
    ts = np.atleast_2d(ts)
    return np.asarray(
        2.0 + np.sin(3.0 * ts[:, 0]) * np.cos(ts[:, 2] / 7.0) + 100.0 * ts[:, 1], dtype=np.float64
    )


def _make(config: dict[str, Any], seed: int = 0) -> Any:
    return rlpf.RLPF(BOX, **{"seed": seed, "n_explore": 8, **config})


def _step(opt: Any, i: int) -> NDArray[np.float64]:
    """One scripted round: mostly single asks, sometimes a batch, sometimes ask-ask-tell-tell."""
    if i % 7 == 3:
        ts = opt.ask(5)
        opt.tell(ts, _reward(ts))
        return np.asarray(ts)
    if i % 11 == 5:
        a, b = opt.ask(), opt.ask()
        opt.tell(b, float(_reward(b)[0]))
        opt.tell(a, float(_reward(a)[0]))
        return np.vstack([a, b])
    t = opt.ask()
    opt.tell(t, float(_reward(t)[0]))
    return np.asarray(t)[None, :]


def _run(opt: Any, start: int, steps: int) -> NDArray[np.float64]:
    asked = [_step(opt, i) for i in range(start, start + steps)]
    return np.concatenate(asked, axis=0) if asked else np.empty((0, opt.dim))


def _assert_same(a: Any, b: Any) -> None:
    assert len(a) == len(b)
    assert a.trials == b.trials
    assert a.dim == b.dim
    np.testing.assert_array_equal(a.bounds, b.bounds)
    np.testing.assert_array_equal(a.thetas, b.thetas)
    np.testing.assert_array_equal(a.rewards, b.rewards)
    if a.best is None:
        assert b.best is None
    else:
        np.testing.assert_array_equal(a.best[0], b.best[0])
        assert a.best[1] == b.best[1]


# ------------------------------------------------------------------ reproducibility


@pytest.mark.parametrize("config", CONFIGS, ids=IDS)
def test_same_seed_same_asks(config: dict[str, Any]) -> None:
    a, b = _make(config, seed=42), _make(config, seed=42)
    np.testing.assert_array_equal(_run(a, 0, 80), _run(b, 0, 80))
    _assert_same(a, b)
    assert a.to_bytes() == b.to_bytes()


@pytest.mark.parametrize("config", CONFIGS[:3], ids=IDS[:3])
def test_other_seed_other_asks(config: dict[str, Any]) -> None:
    assert not np.array_equal(
        _run(_make(config, seed=1), 0, 20), _run(_make(config, seed=2), 0, 20)
    )


def test_to_bytes_does_not_change_state() -> None:
    a, b = _make({}), _make({})
    for i in range(40):
        a.to_bytes()
        pickle.dumps(a)
        np.testing.assert_array_equal(_step(a, i), _step(b, i))


# ------------------------------------------------------------------ exact restore


Restore = Callable[[Any, Path], Any]


def _via_bytes(opt: Any, tmp: Path) -> Any:
    blob = opt.to_bytes()
    assert isinstance(blob, bytes)
    return rlpf.RLPF.from_bytes(blob)


def _via_pickle(opt: Any, tmp: Path) -> Any:
    return pickle.loads(pickle.dumps(opt))


def _via_pickle_v2(opt: Any, tmp: Path) -> Any:
    return pickle.loads(pickle.dumps(opt, protocol=2))


def _via_file_str(opt: Any, tmp: Path) -> Any:
    path = str(tmp / "ckpt.rlpf")
    opt.save(path)
    return rlpf.RLPF.load(path)


def _via_file_path(opt: Any, tmp: Path) -> Any:
    path = tmp / "ckpt.rlpf"
    opt.save(path)
    return rlpf.RLPF.load(path)


RESTORES: dict[str, Restore] = {
    "bytes": _via_bytes,
    "pickle": _via_pickle,
    "pickle2": _via_pickle_v2,
    "save-str": _via_file_str,
    "save-path": _via_file_path,
}


@pytest.mark.parametrize("how", list(RESTORES))
@pytest.mark.parametrize("split", [0, 3, 40])  # fresh, initial phase, exploitation
@pytest.mark.parametrize("config", CONFIGS, ids=IDS)
def test_restore_is_exact(config: dict[str, Any], split: int, how: str, tmp_path: Path) -> None:
    original = _make(config, seed=7)
    _run(original, 0, split)
    restored = RESTORES[how](original, tmp_path)
    assert isinstance(restored, rlpf.RLPF)
    _assert_same(original, restored)
    assert restored.to_bytes() == original.to_bytes()
    # both continue with the same calls and ask exactly the same
    np.testing.assert_array_equal(_run(original, split, 40), _run(restored, split, 40))
    _assert_same(original, restored)
    assert restored.to_bytes() == original.to_bytes()


def test_restored_is_independent() -> None:
    original = _make({}, seed=8)
    _run(original, 0, 20)
    blob = original.to_bytes()
    copy = rlpf.RLPF.from_bytes(blob)
    _run(copy, 20, 15)
    assert original.to_bytes() == blob
    assert len(copy) > len(original)


def test_restore_keeps_options() -> None:
    config: dict[str, Any] = {"variant": "sir", "capacity": 6, "maximize": False, "n_explore": 2}
    opt = rlpf.RLPF([[0.0, 1.0]], seed=9, **config)
    for _ in range(10):
        t = opt.ask()
        opt.tell(t, float(t[0] ** 2))
    restored = rlpf.RLPF.from_bytes(opt.to_bytes())
    for _ in range(30):
        t = restored.ask()
        restored.tell(t, float(t[0] ** 2))
        assert len(restored) <= 6  # capacity survives
    best = restored.best
    assert best is not None
    assert best[1] == pytest.approx(float(best[0][0] ** 2))  # still reported as a cost
    assert best[1] <= float(np.min(restored.rewards))  # and still the minimum


@given(
    seed=st.integers(min_value=0, max_value=2**64 - 1),
    config=st.sampled_from(CONFIGS),
    split=st.integers(min_value=0, max_value=30),
    more=st.integers(min_value=1, max_value=20),
)
def test_restore_anywhere(seed: int, config: dict[str, Any], split: int, more: int) -> None:
    original = _make(config, seed=seed)
    _run(original, 0, split)
    restored = rlpf.RLPF.from_bytes(original.to_bytes())
    np.testing.assert_array_equal(_run(original, split, more), _run(restored, split, more))
    assert original.to_bytes() == restored.to_bytes()


# ------------------------------------------------------------------ file checkpoints


def test_save_is_atomic_and_overwrites(tmp_path: Path) -> None:
    opt = _make({}, seed=10)
    _run(opt, 0, 10)
    path = tmp_path / "ckpt.rlpf"
    opt.save(path)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ckpt.rlpf"]  # no temporary left
    assert path.read_bytes() == opt.to_bytes()
    _run(opt, 10, 10)
    opt.save(path)  # replace an existing checkpoint
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ckpt.rlpf"]
    assert path.read_bytes() == opt.to_bytes()
    _assert_same(rlpf.RLPF.load(path), opt)
    # load reads what from_bytes reads
    _assert_same(rlpf.RLPF.from_bytes(path.read_bytes()), opt)


def test_save_into_missing_directory_fails(tmp_path: Path) -> None:
    with pytest.raises(OSError):
        _make({}).save(tmp_path / "missing" / "ckpt.rlpf")
    assert not (tmp_path / "missing").exists()
