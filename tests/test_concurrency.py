"""One optimiser shared by many threads: no crash, no lost or doubled particle.

Each thread tells particles whose θ names the thread and the tell's number, mixed
with asks, batch asks, reads, checkpoints to bytes and to one shared file, and
``modes``. At the end every told θ is in the set exactly once, and every snapshot
taken on the way is a consistent state: it restores, and holds, for each thread, a
prefix of what that thread told (a tell is atomic and in order).
"""

from __future__ import annotations

import sys
import sysconfig
import threading
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import rlpf

THREADS = 8
TELLS = 60  # per thread, as singles and batches
BOUNDS = [[0.0, THREADS], [0.0, TELLS]]


def _theta(thread: int, i: int) -> list[float]:
    """A θ that names its thread and number, inside BOUNDS."""
    return [thread + 0.5, i + 0.25]


def _run_threads(opt: Any, tmp_path: Path) -> tuple[list[bytes], list[BaseException]]:
    snapshots: list[bytes] = []
    errors: list[BaseException] = []
    barrier = threading.Barrier(THREADS)
    path = tmp_path / "shared.ckpt"
    lock = threading.Lock()

    def worker(t: int) -> None:
        try:
            rng = np.random.default_rng(t)
            barrier.wait()
            i = 0
            while i < TELLS:
                action = i % 6
                if action == 0 and i + 3 <= TELLS:
                    # a batch tell of three
                    opt.tell(
                        np.array([_theta(t, i + k) for k in range(3)]),
                        np.array([float(t), float(i), float(-i)]),
                    )
                    i += 3
                    continue
                opt.tell(np.array(_theta(t, i)), float(rng.normal()))
                i += 1
                if action == 1:
                    theta = opt.ask()
                    assert theta.shape == (2,)
                elif action == 2:
                    thetas = opt.ask(int(rng.integers(0, 20)))
                    assert thetas.ndim == 2 and thetas.shape[1] == 2
                elif action == 3:
                    blob = opt.to_bytes()
                    with lock:
                        snapshots.append(blob)
                elif action == 4:
                    opt.save(path)
                    _ = len(opt), opt.thetas, opt.rewards, opt.weights, opt.best
                elif action == 5 and hasattr(opt, "modes"):
                    for mode in opt.modes():
                        assert np.all(np.isfinite(mode.theta))
        except BaseException as e:  # noqa: BLE001 - reported by the main thread
            errors.append(e)

    threads = [threading.Thread(target=worker, args=(t,)) for t in range(THREADS)]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    return snapshots, errors


def _rows(thetas: np.ndarray) -> Counter[tuple[float, float]]:
    return Counter((float(a), float(b)) for a, b in thetas)


@pytest.mark.parametrize("config", [{}, {"noise_scale": "local"}], ids=["default", "local"])
def test_every_told_particle_is_there_exactly_once(config: dict[str, Any], tmp_path: Path) -> None:
    try:
        opt = rlpf.RLPF(BOUNDS, seed=0, n_explore=5, **config)
    except (TypeError, ValueError):
        pytest.skip(f"this build has no {config}")
    interval = sys.getswitchinterval()
    sys.setswitchinterval(1e-6)  # switch threads as often as possible
    try:
        snapshots, errors = _run_threads(opt, tmp_path)
    finally:
        sys.setswitchinterval(interval)
    assert not errors, errors
    told = Counter((t + 0.5, i + 0.25) for t in range(THREADS) for i in range(TELLS))
    assert len(opt) == THREADS * TELLS
    assert _rows(opt.thetas) == told
    assert np.all(np.isfinite(opt.rewards))
    best = opt.best
    assert best is not None and best[1] == 54.0 and best[0][1] == 55.25
    w = opt.weights
    assert np.all(w > 0) and np.isclose(w.sum(), 1.0)
    # The shared checkpoint file is whole (atomic writes from many threads).
    loaded = rlpf.RLPF.load(tmp_path / "shared.ckpt")
    assert 0 < len(loaded) <= len(opt)
    assert _rows(loaded.thetas) <= told
    # Every snapshot is a state some order of the tells reaches.
    assert snapshots
    for blob in snapshots:
        snap = rlpf.RLPF.from_bytes(blob)
        rows = _rows(snap.thetas)
        assert all(c == 1 for c in rows.values()) and rows <= told
        for t in range(THREADS):
            numbers = sorted(i - 0.25 for (a, i) in rows if a == t + 0.5)
            assert numbers == list(range(len(numbers))), f"thread {t}: not a prefix"


def test_sir_with_capacity_under_threads(tmp_path: Path) -> None:
    opt = rlpf.RLPF(BOUNDS, seed=1, n_explore=5, variant="sir", capacity=32)
    snapshots, errors = _run_threads(opt, tmp_path)
    assert not errors, errors
    assert 0 < len(opt) <= 32
    assert opt.thetas.shape == (len(opt), 2) and opt.rewards.shape == (len(opt),)
    w = opt.weights
    assert np.all(w > 0) and np.isclose(w.sum(), 1.0)
    for blob in snapshots:
        assert len(rlpf.RLPF.from_bytes(blob)) <= 32
    # The best ever told survives resampling: the batch reward i = 54.
    best = opt.best
    assert best is not None and best[1] == 54.0


def test_many_threads_save_to_one_file(tmp_path: Path) -> None:
    """Concurrent atomic saves to the same path: each succeeds, the file is whole."""
    opt = rlpf.RLPF(BOUNDS, seed=2)
    opt.tell(np.array([[0.5, 0.5], [1.5, 1.5]]), np.array([1.0, 2.0]))
    path = tmp_path / "one.ckpt"
    errors: list[BaseException] = []

    def saver() -> None:
        try:
            for _ in range(30):
                opt.save(path)
        except BaseException as e:  # noqa: BLE001
            errors.append(e)

    threads = [threading.Thread(target=saver) for _ in range(THREADS)]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    assert not errors, errors
    assert rlpf.RLPF.load(path).to_bytes() == opt.to_bytes()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["one.ckpt"], "temporary files left"


def test_free_threaded_python_keeps_the_gil_off() -> None:
    """On a free-threaded build, importing rlpf must not turn the GIL back on."""
    if not sysconfig.get_config_var("Py_GIL_DISABLED"):
        pytest.skip("not a free-threaded Python")
    assert not sys._is_gil_enabled()  # type: ignore[attr-defined]
