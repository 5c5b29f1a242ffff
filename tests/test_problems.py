"""The paper's reward functions in rlpf.problems: formulas, shapes, optima, input checks."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from numpy.typing import NDArray

from rlpf import problems

finite = st.floats(min_value=-1e3, max_value=1e3, allow_nan=False, allow_infinity=False)


def _r1_reference(t: float) -> float:
    """Figure 1's formula written out term by term."""
    return (
        1.55
        + 0.3 * math.sin(2.7 * t)
        + 0.4 * math.sin(4.5 * t)
        + 0.2 * math.sin(8.7 * t)
        + 0.14 * math.sin(20 * t)
        + 0.08 * math.sin(30 * t)
        + 0.08 * math.sin(50 * t)
    )


def _r1_derivatives(t: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    a = np.array([0.3, 0.4, 0.2, 0.14, 0.08, 0.08])
    b = np.array([2.7, 4.5, 8.7, 20.0, 30.0, 50.0])
    x = np.multiply.outer(t, b)
    return np.cos(x) @ (a * b), -np.sin(x) @ (a * b * b)


def _grid_maximum(low: float, high: float) -> tuple[float, float]:
    """Global maximum of paper_1d on [low, high]: dense grid, then Newton on R' = 0."""
    grid = np.linspace(low, high, 1_000_001)
    values = problems.paper_1d(grid[:, None])
    assert isinstance(values, np.ndarray)
    i = int(np.argmax(values))
    t = np.array([grid[i]])
    if 0 < i < grid.size - 1:  # interior maximum: refine the stationary point
        for _ in range(30):
            d1, d2 = _r1_derivatives(t)
            t = t - d1 / d2
        assert abs(t[0] - grid[i]) <= grid[1] - grid[0]
    return float(t[0]), float(problems.paper_1d(t))


# ------------------------------------------------------------------ paper_1d


@pytest.mark.parametrize("t", [0.0, 0.1, 1.0, math.pi, 3.1778889961899437, 4.999, -2.5, 17.3])
def test_paper_1d_matches_formula(t: float) -> None:
    value = problems.paper_1d(np.array([t]))
    assert isinstance(value, float)
    assert value == pytest.approx(_r1_reference(t), rel=0, abs=1e-12)


def test_paper_1d_known_values() -> None:
    assert problems.paper_1d([0.0]) == pytest.approx(1.55, abs=1e-15)
    # sin(k * pi) terms do not vanish (frequencies are not integers), hand-check one point
    assert problems.paper_1d([1.0]) == pytest.approx(
        1.55
        + 0.3 * math.sin(2.7)
        + 0.4 * math.sin(4.5)
        + 0.2 * math.sin(8.7)
        + 0.14 * math.sin(20.0)
        + 0.08 * math.sin(30.0)
        + 0.08 * math.sin(50.0),
        abs=1e-12,
    )


def test_paper_1d_batch_matches_single() -> None:
    rng = np.random.default_rng(1)
    batch = rng.uniform(0.0, 10.0, size=(257, 1))
    values = problems.paper_1d(batch)
    assert isinstance(values, np.ndarray)
    assert values.shape == (257,)
    assert values.dtype == np.float64
    singles = np.array([problems.paper_1d(row) for row in batch])
    np.testing.assert_allclose(values, singles, rtol=0, atol=1e-13)


@given(st.lists(finite, min_size=1, max_size=50))
def test_paper_1d_range(ts: list[float]) -> None:
    values = problems.paper_1d(np.array(ts)[:, None])
    # 1.55 +- (sum of the amplitudes = 1.2)
    assert np.all(values >= 1.55 - 1.2 - 1e-12)
    assert np.all(values <= 1.55 + 1.2 + 1e-12)


def test_paper_1d_global_maxima_constants() -> None:
    theta, value = _grid_maximum(*problems.PAPER_1D_BOUNDS[0])
    assert theta == pytest.approx(problems.PAPER_1D_MAX_THETA, abs=1e-9)
    assert value == pytest.approx(problems.PAPER_1D_MAX_VALUE, abs=1e-12)
    theta, value = _grid_maximum(*problems.PAPER_1D_WIDE_BOUNDS[0])
    assert theta == pytest.approx(problems.PAPER_1D_WIDE_MAX_THETA, abs=1e-9)
    assert value == pytest.approx(problems.PAPER_1D_WIDE_MAX_VALUE, abs=1e-12)
    # the constants are consistent with the function itself
    assert problems.paper_1d([problems.PAPER_1D_MAX_THETA]) == pytest.approx(
        problems.PAPER_1D_MAX_VALUE, abs=1e-15
    )
    assert problems.paper_1d([problems.PAPER_1D_WIDE_MAX_THETA]) == pytest.approx(
        problems.PAPER_1D_WIDE_MAX_VALUE, abs=1e-15
    )
    # the wide box's optimum lies outside the default box and is higher
    assert problems.PAPER_1D_WIDE_MAX_THETA > problems.PAPER_1D_BOUNDS[0][1]
    assert problems.PAPER_1D_WIDE_MAX_VALUE > problems.PAPER_1D_MAX_VALUE


def _count_local_maxima(low: float, high: float) -> int:
    grid = np.linspace(low, high, 1_000_001)[:, None]
    v = problems.paper_1d(grid)
    assert isinstance(v, np.ndarray)
    return int(np.count_nonzero((v[1:-1] > v[:-2]) & (v[1:-1] > v[2:])))


def test_paper_1d_wide_box_has_many_more_local_optima() -> None:
    narrow = _count_local_maxima(*problems.PAPER_1D_BOUNDS[0])
    wide = _count_local_maxima(*problems.PAPER_1D_WIDE_BOUNDS[0])
    assert narrow == 30
    assert wide == 63


def test_paper_1d_bounds_constants() -> None:
    assert np.asarray(problems.PAPER_1D_BOUNDS, dtype=np.float64).tolist() == [[0.0, 5.0]]
    assert np.asarray(problems.PAPER_1D_WIDE_BOUNDS, dtype=np.float64).tolist() == [[0.0, 10.0]]


# ------------------------------------------------------------------ paper_2d


def test_paper_2d_known_values() -> None:
    assert problems.paper_2d([25.0, 0.0]) == 1000.0
    assert problems.paper_2d([-25.0, 49.0]) == 1000.0
    assert problems.paper_2d([0.0, 0.0]) == 375.0
    assert problems.paper_2d([50.0, -50.0]) == 375.0
    assert problems.paper_2d([-50.0, 3.0]) == 375.0
    assert problems.paper_2d([20.0, 7.0]) == 975.0
    assert problems.paper_2d([-31.0, 7.0]) == 964.0
    assert isinstance(problems.paper_2d([1.0, 2.0]), float)


@given(finite, finite)
def test_paper_2d_formula(t1: float, t2: float) -> None:
    expected = 1000.0 - min(abs(t1 + 25.0), abs(t1 - 25.0)) ** 2
    assert problems.paper_2d([t1, t2]) == pytest.approx(expected, rel=1e-12, abs=1e-9)
    assert problems.paper_2d([t1, t2]) <= problems.PAPER_2D_MAX_VALUE


@given(finite, finite, finite)
def test_paper_2d_symmetry_and_theta2_independence(t1: float, t2: float, t2b: float) -> None:
    assert problems.paper_2d([t1, t2]) == problems.paper_2d([t1, t2b])
    assert problems.paper_2d([t1, t2]) == problems.paper_2d([-t1, t2])


def test_paper_2d_maximum_on_both_lines() -> None:
    t2 = np.linspace(-50, 50, 101)
    for line in problems.PAPER_2D_OPTIMAL_THETA1:
        pts = np.column_stack([np.full_like(t2, line), t2])
        np.testing.assert_array_equal(problems.paper_2d(pts), 1000.0)
    # dense grid over the default box: max 1000 only at theta1 = +-25, min 375
    low, high = np.asarray(problems.PAPER_2D_BOUNDS)[0]
    t1 = np.linspace(low, high, 100_001)
    v = problems.paper_2d(np.column_stack([t1, np.zeros_like(t1)]))
    assert isinstance(v, np.ndarray)
    assert v.max() == problems.PAPER_2D_MAX_VALUE == 1000.0
    np.testing.assert_allclose(np.sort(t1[v == v.max()]), [-25.0, 25.0])
    assert v.min() == pytest.approx(375.0)


def test_paper_2d_batch_matches_single() -> None:
    rng = np.random.default_rng(2)
    batch = rng.uniform(-50, 50, size=(100, 2))
    values = problems.paper_2d(batch)
    assert isinstance(values, np.ndarray)
    assert values.shape == (100,)
    assert values.dtype == np.float64
    np.testing.assert_array_equal(values, [problems.paper_2d(row) for row in batch])


def test_paper_2d_bounds_constants() -> None:
    assert np.asarray(problems.PAPER_2D_BOUNDS, dtype=np.float64).tolist() == [
        [-50.0, 50.0],
        [-50.0, 50.0],
    ]
    assert problems.PAPER_2D_MAX_VALUE == 1000.0
    assert tuple(problems.PAPER_2D_OPTIMAL_THETA1) == (-25.0, 25.0)


# ------------------------------------------------------------------ shapes and input checks


@pytest.mark.parametrize(("fn", "dim"), [(problems.paper_1d, 1), (problems.paper_2d, 2)])
def test_accepts_lists_and_empty_batches(fn: object, dim: int) -> None:
    assert callable(fn)
    single = fn([0.5] * dim)
    assert isinstance(single, float)
    batch = fn([[0.5] * dim, [1.5] * dim])
    assert isinstance(batch, np.ndarray)
    assert batch.shape == (2,)
    assert batch[0] == single
    empty = fn(np.empty((0, dim)))
    assert isinstance(empty, np.ndarray)
    assert empty.shape == (0,)
    # integer input is promoted to float64
    ints = fn(np.ones((3, dim), dtype=np.int64))
    assert isinstance(ints, np.ndarray)
    assert ints.dtype == np.float64


@pytest.mark.parametrize(("fn", "dim"), [(problems.paper_1d, 1), (problems.paper_2d, 2)])
def test_input_is_not_modified(fn: object, dim: int) -> None:
    assert callable(fn)
    x = np.full((4, dim), 0.25)
    before = x.copy()
    fn(x)
    np.testing.assert_array_equal(x, before)


@pytest.mark.parametrize(
    ("fn", "bad", "shape"),
    [
        (problems.paper_1d, 1.0, "()"),
        (problems.paper_1d, [1.0, 2.0], "(2,)"),
        (problems.paper_1d, [[1.0, 2.0]], "(1, 2)"),
        (problems.paper_1d, np.zeros((2, 1, 1)), "(2, 1, 1)"),
        (problems.paper_1d, np.zeros(0), "(0,)"),
        (problems.paper_2d, 1.0, "()"),
        (problems.paper_2d, [1.0], "(1,)"),
        (problems.paper_2d, [1.0, 2.0, 3.0], "(3,)"),
        (problems.paper_2d, np.zeros((5, 3)), "(5, 3)"),
        (problems.paper_2d, np.zeros((5, 1)), "(5, 1)"),
        (problems.paper_2d, np.zeros((1, 2, 2)), "(1, 2, 2)"),
    ],
)
def test_wrong_shape_raises(fn: object, bad: object, shape: str) -> None:
    assert callable(fn)
    with pytest.raises(ValueError, match="theta") as info:
        fn(bad)
    assert shape in str(info.value)


@pytest.mark.parametrize("fn", [problems.paper_1d, problems.paper_2d])
@pytest.mark.parametrize("bad", ["abc", [["a", "b"]], None, {"x": 1}])
def test_non_numeric_raises(fn: object, bad: object) -> None:
    assert callable(fn)
    with pytest.raises(ValueError, match="theta") as info:
        fn(bad)
    assert repr(bad) in str(info.value) or str(bad) in str(info.value)


def test_himmelblau_peaks_at_its_four_optima() -> None:
    values = problems.himmelblau(problems.HIMMELBLAU_OPTIMA)
    np.testing.assert_allclose(values, problems.HIMMELBLAU_MAX_VALUE, atol=1e-8)
    assert isinstance(problems.himmelblau(np.array([3.0, 2.0])), float)
    assert problems.himmelblau(np.zeros(2)) == 200.0 - 121.0 - 49.0
    with pytest.raises(ValueError, match="theta"):
        problems.himmelblau(np.zeros(3))
