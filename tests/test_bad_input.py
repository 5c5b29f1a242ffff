"""Bad input raises ValueError naming the argument and the value, and changes nothing."""

from __future__ import annotations

import math
from collections.abc import Callable
from contextlib import AbstractContextManager
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from numpy.typing import NDArray

import rlpf

RaisesNamed = Callable[..., AbstractContextManager[pytest.ExceptionInfo[ValueError]]]

NAN = math.nan
INF = math.inf
UNIT2 = [[0.0, 1.0], [0.0, 1.0]]


# ------------------------------------------------------------------ bounds


@pytest.mark.parametrize(
    ("bounds", "value"),
    [
        ([[1.0, 1.0]], 1.0),  # low == high
        ([[2.0, 1.0]], 2.0),  # low > high
        ([[0.0, 1.0], [5.0, -5.0]], -5.0),
        ([[NAN, 1.0]], NAN),
        ([[0.0, NAN]], NAN),
        ([[0.0, INF]], INF),
        ([[-INF, 0.0]], -INF),
        ([[0.0, 1.0], [-INF, INF]], INF),
    ],
)
def test_invalid_bounds_values(bounds: Any, value: float, raises_named: RaisesNamed) -> None:
    with raises_named("bounds", value):
        rlpf.RLPF(bounds, seed=0)


@pytest.mark.parametrize(
    "bounds",
    [
        [],
        np.empty((0, 2)),
        [0.0, 1.0],  # (2,) instead of (1, 2)
        [[0.0, 1.0, 2.0]],
        [[0.0], [1.0]],
        [[[0.0, 1.0]]],
        5.0,
    ],
    ids=repr,
)
def test_invalid_bounds_shapes(bounds: Any, raises_named: RaisesNamed) -> None:
    with raises_named("bounds"):
        rlpf.RLPF(bounds, seed=0)


# ------------------------------------------------------------------ options


@pytest.mark.parametrize(
    ("name", "value", "extra"),
    [
        ("seed", -1, {}),
        ("n_explore", -1, {}),
        ("p_explore", -0.1, {}),
        ("p_explore", 1.5, {}),
        ("p_explore", NAN, {}),
        ("eps0", 0.0, {}),
        ("eps0", -0.1, {}),
        ("eps0", NAN, {}),
        ("eps0", INF, {}),
        ("decay", 0.0, {}),
        ("decay", 1.5, {}),
        ("decay", -0.5, {}),
        ("decay", NAN, {}),
        ("transform", "nope", {}),
        ("transform", "", {}),
        ("beta", 0.0, {"transform": "exp"}),
        ("beta", -1.0, {"transform": "exp"}),
        ("beta", NAN, {"transform": "exp"}),
        ("power", 0.0, {"transform": "power"}),
        ("power", -2.0, {"transform": "power"}),
        ("power", NAN, {"transform": "power"}),
        ("variant", "smc", {}),
        ("resampling", "bogus", {}),
        ("resampling", "bogus", {"variant": "sir"}),
        ("capacity", 1, {"variant": "sir"}),
        ("capacity", 0, {"variant": "sir"}),
        ("capacity", -3, {"variant": "sir"}),
        ("capacity", 10, {"variant": "sis"}),
        ("ess_threshold", 0.0, {"variant": "sir"}),
        ("ess_threshold", 1.5, {"variant": "sir"}),
        ("ess_threshold", -0.1, {"variant": "sir"}),
        ("ess_threshold", NAN, {"variant": "sir"}),
        ("boundary", "wrap", {}),
        ("noise", "cauchy", {}),
        ("sigma0", 0.0, {}),
        ("sigma0", -0.1, {}),
        ("sigma0", 1.5, {}),
        ("sigma0", NAN, {}),
    ],
)
def test_invalid_options(
    name: str, value: Any, extra: dict[str, Any], raises_named: RaisesNamed
) -> None:
    with raises_named(name, value):
        rlpf.RLPF(UNIT2, **{"seed": 0, **extra, name: value})


@pytest.mark.parametrize(
    "eps0", [[0.1], [0.1, 0.2, 0.3], [0.1, -0.2], [0.1, 0.0], [0.1, NAN], [[0.1, 0.1]]], ids=repr
)
def test_invalid_eps0_vectors(eps0: Any, raises_named: RaisesNamed) -> None:
    with raises_named("eps0"):
        rlpf.RLPF(UNIT2, seed=0, eps0=eps0)


@pytest.mark.parametrize(
    "x0",
    [[0.5], [0.5, 0.5, 0.5], [0.5, 1.5], [-0.1, 0.5], [NAN, 0.5], [0.5, INF], [[0.5, 0.5]]],
    ids=repr,
)
def test_invalid_x0_vectors(x0: Any, raises_named: RaisesNamed) -> None:
    with raises_named("x0"):
        rlpf.RLPF(UNIT2, seed=0, x0=x0)


# ------------------------------------------------------------------ single tells


def _fresh(**kw: Any) -> Any:
    opt = rlpf.RLPF(UNIT2, seed=1, n_explore=3, **kw)
    for _ in range(5):
        t = opt.ask()
        opt.tell(t, float(np.sum(t)))
    return opt


def _snapshot(opt: Any) -> tuple[int, int, NDArray[np.float64], NDArray[np.float64], Any]:
    return len(opt), opt.trials, opt.thetas, opt.rewards, opt.best


def _assert_same_state(
    opt: Any, snap: tuple[int, int, NDArray[np.float64], NDArray[np.float64], Any]
) -> None:
    n, trials, thetas, rewards, best = snap
    assert len(opt) == n
    assert opt.trials == trials
    np.testing.assert_array_equal(opt.thetas, thetas)
    np.testing.assert_array_equal(opt.rewards, rewards)
    now = opt.best
    assert (now is None) == (best is None)
    if best is not None:
        np.testing.assert_array_equal(now[0], best[0])
        assert now[1] == best[1]


@pytest.mark.parametrize("reward", [NAN, INF, -INF])
@pytest.mark.parametrize("maximize", [True, False])
def test_non_finite_reward(reward: float, maximize: bool, raises_named: RaisesNamed) -> None:
    opt = _fresh(maximize=maximize)
    snap = _snapshot(opt)
    theta = opt.ask()
    with raises_named("reward", reward):
        opt.tell(theta, reward)
    _assert_same_state(opt, (snap[0], snap[1] + 1, *snap[2:]))


@pytest.mark.parametrize(
    ("theta", "value"),
    [
        ([0.5, 1.0 + 1e-9], 1.0 + 1e-9),
        ([-1e-12, 0.5], -1e-12),
        ([0.5, 2.0], 2.0),
        ([NAN, 0.5], NAN),
        ([0.5, INF], INF),
        ([-INF, 0.5], -INF),
    ],
)
def test_bad_theta_values(theta: list[float], value: float, raises_named: RaisesNamed) -> None:
    opt = _fresh()
    snap = _snapshot(opt)
    with raises_named("theta", value):
        opt.tell(theta, 1.0)
    _assert_same_state(opt, snap)


@pytest.mark.parametrize(
    ("theta", "reward", "name"),
    [
        ([0.5, 0.5, 0.5], 1.0, "theta"),  # (d + 1,)
        ([0.5], 1.0, "theta"),  # (d - 1,)
        ([[0.5, 0.5, 0.5]], [1.0], "theta"),  # (1, d + 1)
        (np.full((2, 2, 2), 0.5), [1.0, 2.0], "theta"),  # 3-D
        # theta and reward do not match: either may be named
        ([[0.5, 0.5], [0.2, 0.2]], 1.0, "theta|reward"),  # (2, d) with one reward
        ([0.5, 0.5], [1.0, 2.0], "theta|reward"),  # one theta, two rewards
    ],
    ids=repr,
)
def test_bad_theta_shapes(theta: Any, reward: Any, name: str, raises_named: RaisesNamed) -> None:
    opt = _fresh()
    snap = _snapshot(opt)
    with raises_named(name):
        opt.tell(theta, reward)
    _assert_same_state(opt, snap)


@pytest.mark.parametrize(
    "rewards", [[1.0, 2.0], [1.0, 2.0, 3.0, 4.0], [], [[1.0, 2.0, 3.0]]], ids=repr
)
def test_batch_rewards_length_mismatch(rewards: Any, raises_named: RaisesNamed) -> None:
    opt = _fresh()
    snap = _snapshot(opt)
    thetas = opt.ask(3)
    with raises_named("reward"):
        opt.tell(thetas, rewards)
    _assert_same_state(opt, (snap[0], snap[1] + 3, *snap[2:]))


# ------------------------------------------------------------------ rejected batches change nothing


def _corrupt(
    kind: str, thetas: NDArray[np.float64], rewards: NDArray[np.float64]
) -> tuple[Any, Any, str, Any]:
    """A bad version of a good batch: (thetas, rewards, argument name, value to show)."""
    t, r = thetas.copy(), rewards.copy()
    mid = len(r) // 2
    if kind == "nan_reward":
        r[mid] = NAN
        return t, r, "reward", NAN
    if kind == "inf_reward":
        r[-1] = INF
        return t, r, "reward", INF
    if kind == "neg_inf_reward":
        r[0] = -INF
        return t, r, "reward", -INF
    if kind == "theta_outside":
        t[mid, 1] = 1.5
        return t, r, "theta", 1.5
    if kind == "theta_below":
        t[-1, 0] = -0.25
        return t, r, "theta", -0.25
    if kind == "theta_nan":
        t[mid, 0] = NAN
        return t, r, "theta", NAN
    if kind == "short_rewards":
        return t, r[:-1], "reward", None
    if kind == "wide_thetas":
        return np.hstack([t, t[:, :1]]), r, "theta", None
    raise AssertionError(kind)


KINDS = [
    "nan_reward",
    "inf_reward",
    "neg_inf_reward",
    "theta_outside",
    "theta_below",
    "theta_nan",
    "short_rewards",
    "wide_thetas",
]


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize(
    "options",
    [
        {},
        {"variant": "sir", "capacity": 8, "resampling": "residual"},
        {"maximize": False, "transform": "shift"},
    ],
    ids=["sis", "sir", "min-shift"],
)
def test_rejected_batch_changes_nothing(
    kind: str, options: dict[str, Any], raises_named: RaisesNamed
) -> None:
    def make() -> Any:
        return rlpf.RLPF(UNIT2, seed=2, n_explore=4, **options)

    opt, twin = make(), make()

    def reward(ts: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.asarray(1.0 + np.sum(ts, axis=1), dtype=np.float64)

    for o in (opt, twin):  # the same history
        for _ in range(3):
            ts = o.ask(4)
            o.tell(ts, reward(ts))
    thetas = opt.ask(6)
    np.testing.assert_array_equal(thetas, twin.ask(6))
    rewards = reward(thetas)
    bad_t, bad_r, name, value = _corrupt(kind, thetas, rewards)
    snap = _snapshot(twin)
    with raises_named(name, *(() if value is None else (value,))):
        opt.tell(bad_t, bad_r)
    _assert_same_state(opt, snap)
    # the next asks are those of the optimiser that never saw the bad batch
    np.testing.assert_array_equal(opt.ask(5), twin.ask(5))
    # and after the good batch both continue identically
    opt.tell(thetas, rewards)
    twin.tell(thetas, rewards)
    _assert_same_state(opt, _snapshot(twin))
    for _ in range(10):
        a, b = opt.ask(), twin.ask()
        np.testing.assert_array_equal(a, b)
        opt.tell(a, float(reward(a[None])[0]))
        twin.tell(b, float(reward(b[None])[0]))
    assert opt.to_bytes() == twin.to_bytes()


# ------------------------------------------------------------------ callable transforms


@pytest.mark.parametrize(
    "g",
    [lambda r: 0.0, lambda r: -1.0, lambda r: NAN, lambda r: INF, lambda r: -INF],
    ids=["zero", "negative", "nan", "inf", "neg-inf"],
)
def test_callable_transform_bad_weights(
    g: Callable[[float], float], raises_named: RaisesNamed
) -> None:
    opt = rlpf.RLPF(UNIT2, seed=3, n_explore=2, p_explore=0.0, transform=g)
    # whether the weight is checked at tell or at the next exploitation ask,
    # it must be rejected within a few rounds
    with raises_named("transform"):
        for _ in range(5):
            t = opt.ask()
            opt.tell(t, 1.0)


def test_callable_transform_bad_for_one_reward_only(raises_named: RaisesNamed) -> None:
    def g(r: float) -> float:
        return -1.0 if r > 5.0 else 1.0 + r

    opt = rlpf.RLPF(UNIT2, seed=4, n_explore=2, p_explore=0.0, transform=g)
    for _ in range(4):
        t = opt.ask()
        opt.tell(t, 1.0)
    with raises_named("transform"):
        for _ in range(5):
            t = opt.ask()
            opt.tell(t, 10.0)


# ------------------------------------------------------------------ corrupt state


def _blob() -> bytes:
    opt = rlpf.RLPF(UNIT2, seed=5, n_explore=3)
    for _ in range(10):
        t = opt.ask()
        opt.tell(t, float(np.sum(t)))
    blob = opt.to_bytes()
    assert isinstance(blob, bytes)
    return blob


def test_from_bytes_rejects_garbage() -> None:
    for bad in [b"", b"\x00", b"not an rlpf state", bytes(range(256)), b"\xff" * 64]:
        with pytest.raises(ValueError):  # the argument name of from_bytes is not fixed
            rlpf.RLPF.from_bytes(bad)


def test_from_bytes_rejects_truncated() -> None:
    blob = _blob()
    assert rlpf.RLPF.from_bytes(blob).to_bytes() == blob
    cuts = sorted({0, 1, 2, 3, 4, 8, len(blob) // 4, len(blob) // 2, len(blob) - 2, len(blob) - 1})
    for cut in cuts:
        with pytest.raises(ValueError):
            rlpf.RLPF.from_bytes(blob[:cut])


def test_load_rejects_corrupt_file(tmp_path: Path) -> None:
    path = tmp_path / "state.rlpf"
    path.write_bytes(_blob()[:-1])
    with pytest.raises(ValueError):
        rlpf.RLPF.load(path)
    with pytest.raises(OSError):
        rlpf.RLPF.load(tmp_path / "missing.rlpf")


@pytest.mark.parametrize("power", [0.0, -1.0, 101.0, float("inf"), float("nan")])
def test_power_outside_its_range_is_refused(power: float) -> None:
    with pytest.raises(ValueError, match="power"):
        rlpf.RLPF([(0.0, 1.0)], transform="power", power=power)
