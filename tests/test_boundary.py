"""What crosses the Python boundary: arrays in every layout, impossible sizes, files
that are not checkpoints, and the exception classes a caller can act on."""

from __future__ import annotations

import os
import pickle
import subprocess
import sys
import threading
from pathlib import Path
from typing import Any, Callable

import numpy as np
import pytest

import rlpf

LOW, HIGH = np.array([-3.0, -2.0, -1.0]), np.array([1.0, 2.0, 3.0])
EXPECTED_BOUNDS = [[-3.0, 1.0], [-2.0, 2.0], [-1.0, 3.0]]


def layouts(a: np.ndarray) -> dict[str, np.ndarray]:
    """``a`` as C order, Fortran order, a strided view, big-endian, float32 and int where exact."""
    a = np.asarray(a, dtype=np.float64)
    out = {
        "C": np.ascontiguousarray(a),
        "F": np.asfortranarray(a),
        "big-endian": a.astype(">f8"),
    }
    wide = np.zeros(a.shape[:-1] + (2 * a.shape[-1],)) if a.ndim else None
    if wide is not None:
        wide[..., ::2] = a
        out["strided"] = wide[..., ::2]
        assert not out["strided"].flags.c_contiguous
    if np.all(a == a.astype(np.float32)):
        out["float32"] = a.astype(np.float32)
    if np.all(a == np.round(a)):
        out["int"] = a.astype(np.int64)
    return out


@pytest.mark.parametrize("layout", ["C", "F", "strided", "big-endian", "float32", "int"])
def test_bounds_are_read_by_index(layout: str) -> None:
    bounds = layouts(np.array([LOW, HIGH]).T)[layout]
    assert rlpf.RLPF(bounds, seed=0).bounds.tolist() == EXPECTED_BOUNDS
    assert np.array([LOW, HIGH]).T.flags.f_contiguous  # the everyday idiom is F-ordered


@pytest.mark.parametrize("layout", ["C", "F", "strided", "big-endian", "float32"])
def test_batch_thetas_and_rewards_are_read_by_index(layout: str) -> None:
    x = np.array([[0.125, 0.25, 0.375], [0.625, 0.75, 0.875]])  # exact in float32
    rewards = np.array([1.0, 2.0, 3.0])
    opt = rlpf.RLPF([[0, 1]] * 2, seed=0)
    opt.tell(layouts(x.T)[layout], layouts(rewards[:, None])[layout][:, 0])
    np.testing.assert_array_equal(opt.thetas, x.T)
    np.testing.assert_array_equal(opt.rewards, rewards)


@pytest.mark.parametrize("layout", ["C", "F", "strided", "big-endian", "float32"])
def test_single_theta_and_eps0_are_read_by_index(layout: str) -> None:
    theta = np.array([0.5, -0.25, 2.0])
    opt = rlpf.RLPF(
        np.array([LOW, HIGH]).T, seed=0, eps0=layouts(np.array([0.5, 0.25, 0.125]))[layout]
    )
    opt.tell(layouts(theta)[layout], np.float64(1.0))
    np.testing.assert_array_equal(opt.thetas[0], theta)


def test_zero_dimensional_values() -> None:
    opt = rlpf.RLPF([[0.0, 1.0]], seed=0, eps0=np.array(0.1))
    opt.tell(np.array([0.5]), np.array(2.0))
    assert opt.rewards.tolist() == [2.0]
    with pytest.raises(ValueError, match="bounds"):
        rlpf.RLPF(np.array(1.0))


# ------------------------------------------------------------------ sizes


def no_panic(call: Callable[[], Any]) -> BaseException:
    """The exception ``call`` raises: an Exception subclass, never a Rust panic."""
    with pytest.raises(BaseException) as info:
        call()
    assert isinstance(info.value, Exception), repr(info.value)
    assert type(info.value).__name__ != "PanicException"
    return info.value


@pytest.mark.parametrize("d", [2, 3])
@pytest.mark.parametrize("n", [2**31, 2**60, 2**63, 2**64 - 1])
def test_impossible_asks_raise_and_change_nothing(n: int, d: int) -> None:
    opt = rlpf.RLPF([[0.0, 1.0]] * d, seed=0)
    opt.tell(opt.ask(), 1.0)
    before = opt.to_bytes()
    e = no_panic(lambda: opt.ask(n))
    assert isinstance(e, (ValueError, MemoryError))
    if isinstance(e, ValueError):
        assert "n must be at most" in str(e) and str(n) in str(e)
    assert opt.to_bytes() == before
    assert opt.ask(2).shape == (2, d)


@pytest.mark.parametrize("capacity", [2**31, 10**12, 2**62, 2**64 - 1])
def test_a_huge_capacity_is_not_preallocated(capacity: int) -> None:
    opt = rlpf.RLPF([[0.0, 1.0]], seed=0, variant="sir", capacity=capacity)
    for _ in range(50):
        t = opt.ask()
        opt.tell(t, float(t[0]))
    assert len(opt) <= 50


@pytest.mark.parametrize("n", [-1, 2**64, 1.5, True, "3"])
def test_a_bad_ask_count_is_a_value_error(n: Any) -> None:
    opt = rlpf.RLPF([[0.0, 1.0]], seed=0)
    e = no_panic(lambda: opt.ask(n))
    assert isinstance(e, ValueError) and "n must be a non-negative integer" in str(e)


def test_out_of_memory_in_a_tell_is_a_memory_error_and_changes_nothing() -> None:
    # A child process with 1.5 GB of address space: a 10^8-row batch cannot be read.
    code = """
import resource, numpy as np, rlpf
opt = rlpf.RLPF([[0.0, 1.0]] * 2, seed=0)
opt.tell(np.array([[0.5, 0.5]]), np.array([1.0]))
before = opt.to_bytes()
big = np.broadcast_to(np.array([0.5, 0.5]), (10**8, 2))
r = np.broadcast_to(np.array(1.0), (10**8,))
resource.setrlimit(resource.RLIMIT_AS, (1_500_000_000, 1_500_000_000))
try:
    opt.tell(big, r)
except MemoryError:
    print("memory-error", opt.to_bytes() == before, len(opt))
"""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.split() == ["memory-error", "True", "1"]


# ------------------------------------------------------------------ checkpoints from files


def test_load_refuses_what_is_not_a_regular_file(tmp_path: Path) -> None:
    for path in (Path("/dev/zero"), tmp_path):
        with pytest.raises(OSError, match="not a regular file"):
            rlpf.RLPF.load(path)


def test_load_of_a_pipe_nobody_writes_does_not_block(tmp_path: Path) -> None:
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    result: list[BaseException] = []

    def load() -> None:
        try:
            rlpf.RLPF.load(fifo)
        except BaseException as e:  # noqa: B036 - recorded for the main thread
            result.append(e)

    t = threading.Thread(target=load, daemon=True)
    t.start()
    t.join(10)
    assert not t.is_alive(), "load blocked on a pipe"
    assert isinstance(result[0], OSError) and "not a regular file" in str(result[0])


def test_load_reads_only_the_header_of_a_huge_foreign_file(tmp_path: Path) -> None:
    path = tmp_path / "zeros"
    with open(path, "wb") as f:
        f.truncate(1 << 30)  # 1 GiB, sparse
    with pytest.raises(rlpf.CheckpointError, match="bad magic"):
        rlpf.RLPF.load(path)
    # A valid header claiming more than the file holds is refused before reading it.
    opt = rlpf.RLPF([[0.0, 1.0]], seed=0)
    blob = bytearray(opt.to_bytes())
    blob[6:14] = (1 << 40).to_bytes(8, "little")
    path.write_bytes(bytes(blob))
    with pytest.raises(rlpf.CheckpointError, match="truncated payload"):
        rlpf.RLPF.load(path)


def test_exception_classes(tmp_path: Path) -> None:
    assert issubclass(rlpf.CheckpointError, ValueError)
    with pytest.raises(FileNotFoundError):
        rlpf.RLPF.load(tmp_path / "missing.rlpf")
    with pytest.raises(rlpf.CheckpointError, match="magic"):
        rlpf.RLPF.from_bytes(b"PK\x03\x04 not a checkpoint")
    (tmp_path / "bad.rlpf").write_bytes(b"RLPF")
    with pytest.raises(rlpf.CheckpointError, match="truncated header"):
        rlpf.RLPF.load(tmp_path / "bad.rlpf")
    with pytest.raises(FileNotFoundError):
        rlpf.RLPF([[0.0, 1.0]], seed=0).save(tmp_path / "no" / "such" / "folder" / "x.rlpf")


@pytest.mark.skipif(os.geteuid() == 0, reason="root reads every file")
def test_a_refused_file_is_a_permission_error(tmp_path: Path) -> None:
    path = tmp_path / "locked.rlpf"
    rlpf.RLPF([[0.0, 1.0]], seed=0).save(path)
    path.chmod(0)
    with pytest.raises(PermissionError):
        rlpf.RLPF.load(path)


# ------------------------------------------------------------------ messages


@pytest.mark.parametrize(
    ("options", "text"),
    [
        ({"seed": 2**64}, "seed must be an integer in [0, 2**64 - 1], got 18446744073709551616"),
        ({"seed": -1}, "seed must be an integer in [0, 2**64 - 1], got -1"),
        ({"p_explore": ()}, "p_explore spec must be"),
        ({"p_explore": (5, 0.1)}, "p_explore spec must be"),
        ({"p_explore": ("linear", 0.1)}, "p_explore spec must be"),
        ({"p_explore": True}, "p_explore must be a probability"),
    ],
)
def test_messages_state_the_real_value_and_rule(options: dict[str, Any], text: str) -> None:
    with pytest.raises(ValueError) as info:
        rlpf.RLPF([[0.0, 1.0]], **options)
    assert text in str(info.value)


def test_a_reward_of_none_is_named_as_none() -> None:
    opt = rlpf.RLPF([[0.0, 1.0]], seed=0)
    with pytest.raises(
        ValueError, match="reward must be a number or an array of numbers, got None"
    ):
        opt.tell(np.array([0.5]), None)  # type: ignore[arg-type]
    assert len(opt) == 0


def test_min_reward_percentage_is_stated_as_given() -> None:
    opt = rlpf.RLPF([[0.0, 1.0]], seed=0)
    opt.tell(np.array([0.5]), 1.0)
    with pytest.raises(ValueError, match=r"percentage must be in \(0%, 100%\], got '150%'"):
        opt.modes(min_reward="150%")


# ------------------------------------------------------------------ copies


def explore_a_third(n: int) -> float:
    return 0.3


def test_copy_is_independent_and_continues_exactly() -> None:
    import copy

    opt = rlpf.RLPF([[0.0, 1.0]] * 2, seed=4, p_explore=explore_a_third)
    for _ in range(40):
        t = opt.ask()
        opt.tell(t, float(t.sum()))
    for twin in (opt.copy(), copy.copy(opt), copy.deepcopy(opt), pickle.loads(pickle.dumps(opt))):
        assert twin is not opt and twin.to_bytes() == opt.to_bytes()
        np.testing.assert_array_equal(twin.ask(3), opt.copy().ask(3))
    c = opt.copy()
    c.tell(c.ask(), 1.0)
    assert len(c) == len(opt) + 1
