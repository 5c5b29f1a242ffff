"""rlpf.space: floats, log scales, integers and choices over the core's box."""

from __future__ import annotations

import math
import pickle
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import rlpf
from rlpf.space import Choice, Float, Int, Optimizer, Space

ACTS = ["relu", "tanh", "sigmoid", "gelu", "elu"]


def mixed_space() -> dict[str, Any]:
    return {
        "lr": Float(1e-5, 1e-1, log=True),
        "model": {"layers": Int(1, 16), "act": Choice(ACTS), "width": Int(8, 512, log=True)},
        "x": Float(-1.0, 1.0),
        "name": "constant",
    }


def mixed_reward(p: dict[str, Any]) -> float:
    """Maximal (0) at lr = 1e-3, layers = 4, act = "sigmoid", width = 64, x = 0.3."""
    m = p["model"]
    return -(
        (math.log10(p["lr"]) + 3) ** 2
        + (m["layers"] - 4) ** 2 / 4
        + (0.0 if m["act"] == "sigmoid" else 1.0)
        + (math.log2(m["width"]) - 6) ** 2 / 4
        + (p["x"] - 0.3) ** 2
    )


def test_encoding() -> None:
    space = Space(mixed_space())
    assert space.names == ["lr", "model.layers", "model.act", "model.width", "x"]
    np.testing.assert_allclose(
        space.bounds,
        [
            [math.log(1e-5), math.log(1e-1)],
            [0.5, 16.5],
            [0.0, 5.0],
            [math.log(7.5), math.log(512.5)],
            [-1.0, 1.0],
        ],
    )
    # integers and choices: whole cells; floats: the core's 5% of the width
    eps0 = space.eps0
    assert eps0[1] == 1.0 and eps0[2] == 1.0
    assert eps0[4] == pytest.approx(0.1)
    assert Int(0, 99).eps0() == 5.0  # 5% of 100 values: five whole steps
    params = {"lr": 1e-3, "model": {"layers": 4, "act": "gelu", "width": 64}, "x": 0.3}
    theta = space.encode(params)
    decoded = space.decode(theta)
    assert decoded["lr"] == pytest.approx(1e-3, rel=1e-15)  # exp(ln(v)) within an ulp or two
    assert decoded == {**params, "lr": decoded["lr"], "name": "constant"}
    # every point of a cell decodes to its integer or option
    assert [Int(1, 16).decode(x) for x in (0.5, 1.49, 1.5, 16.5)] == [1, 1, 2, 16]
    assert [Choice(ACTS).decode(x) for x in (0.0, 0.99, 1.0, 5.0)] == [
        "relu",
        "relu",
        "tanh",
        "elu",
    ]
    assert Float(1e-5, 1e-1, log=True).decode(math.log(1e-1)) <= 1e-1


def test_choice_options_are_the_objects_given() -> None:
    marker = object()
    opt = Optimizer({"f": Choice([abs, marker]), "x": Float(0.0, 1.0)}, seed=0)
    seen = {id(p["f"]) for p in opt.ask(50)}
    assert seen == {id(abs), id(marker)}


def test_asks_are_in_the_space() -> None:
    opt = Optimizer(mixed_space(), seed=0)
    for p in opt.ask(500) + [opt.ask() for _ in range(20)]:
        m = p["model"]
        assert 1e-5 <= p["lr"] <= 1e-1 and -1 <= p["x"] <= 1
        assert type(m["layers"]) is int and 1 <= m["layers"] <= 16
        assert type(m["width"]) is int and 8 <= m["width"] <= 512
        assert m["act"] in ACTS
        assert p["name"] == "constant"
        assert list(p) == ["lr", "model", "x", "name"]


def test_x0_is_a_dict_of_parameters(raises_named: Any) -> None:
    start = {"lr": 1e-3, "model": {"layers": 4, "act": "tanh", "width": 64}, "x": 0.3}
    opt = Optimizer(mixed_space(), seed=0, x0=start)
    first = opt.ask()
    # lr is searched as ln(lr): exp(ln(1e-3)) is 1e-3 to rounding.
    assert math.isclose(first.pop("lr"), 1e-3, rel_tol=1e-12)
    assert first == {"model": start["model"], "x": 0.3, "name": "constant"}
    with raises_named("x0") as info:
        Optimizer(mixed_space(), seed=0, x0={**start, "model": {"layers": 4, "act": "tanh"}})
    assert "lack 'model.width'" in str(info.value)


@pytest.mark.parametrize("seed", range(5))
def test_mixed_problem_finds_the_known_optimum(seed: int) -> None:
    opt = Optimizer(mixed_space(), seed=seed)
    for _ in range(300):  # 3000 trials; over 16 seeds the worst best reward was -0.0034
        batch = opt.ask(10)
        opt.tell(batch, [mixed_reward(p) for p in batch])
    best = opt.best
    assert best is not None
    params, reward = best
    assert params["model"]["layers"] == 4
    assert params["model"]["act"] == "sigmoid"
    assert params["model"]["width"] in (60, 61, 62, 63, 64, 65, 66, 67, 68)
    assert abs(math.log10(params["lr"]) + 3) < 0.1
    assert abs(params["x"] - 0.3) < 0.1
    assert reward > -0.02


@pytest.mark.parametrize("seed", range(3))
def test_integer_children_concentrate_on_the_optimal_integer(seed: int) -> None:
    opt = Optimizer({"k": Int(0, 40), "x": Float(0.0, 1.0)}, seed=seed)
    for _ in range(200):
        batch = opt.ask(10)
        opt.tell(batch, [-abs(p["k"] - 17) - (p["x"] - 0.5) ** 2 for p in batch])
    best = opt.best
    assert best is not None
    assert best[0]["k"] == 17 and abs(best[0]["x"] - 0.5) < 1e-3
    late = np.array([p["k"] for p in opt.params[-500:]])
    # uniform would give 1/41 at k = 17; sharing keeps some children in the neighbouring cells
    assert np.mean(late == 17) > 0.25
    assert np.mean(np.abs(late - 17) <= 2) > 0.8
    assert np.mean(np.abs(late - 17) <= 4) > 0.95


def test_told_dicts_use_the_asked_theta() -> None:
    opt = Optimizer(mixed_space(), seed=4)
    asked = opt.rlpf.to_bytes()
    params = opt.ask()
    copy_of = pickle.loads(pickle.dumps(params))  # equal, not the same object
    opt.tell(copy_of, mixed_reward(params))
    replay = rlpf.RLPF.from_bytes(asked)
    theta = replay.ask()
    np.testing.assert_array_equal(opt.rlpf.thetas[-1], theta)
    # a dict never asked is told at the centre of its cells
    new = {"lr": 1e-3, "model": {"layers": 2, "act": "elu", "width": 100}, "x": 0.0}
    opt.tell(new, mixed_reward(new))
    np.testing.assert_array_equal(opt.rlpf.thetas[-1], opt.space.encode(new))
    assert opt.rlpf.thetas[-1][1] == 2.0 and opt.rlpf.thetas[-1][2] == 4.5


def test_batch_tell_is_atomic(raises_named: Any) -> None:
    opt = Optimizer(mixed_space(), seed=5)
    batch = opt.ask(4)
    before = opt.to_bytes()
    with raises_named("reward", "nan"):
        opt.tell(batch, [0.0, 1.0, float("nan"), 2.0])
    with raises_named("reward"):
        opt.tell(batch, [0.0, 1.0])
    bad = [*batch[:3], {"lr": 1.0}]
    with raises_named("lr|model"):
        opt.tell(bad, [0.0, 1.0, 2.0, 3.0])
    assert opt.to_bytes() == before
    opt.tell(batch, [0.0, 1.0, 2.0, 3.0])
    assert len(opt) == 4


@pytest.mark.parametrize(
    ("make", "name"),
    [
        (lambda: Float(1.0, 0.0), "low"),
        (lambda: Float(0.0, 1.0, log=True), "low"),
        (lambda: Float(0.0, float("inf")), "high"),
        (lambda: Int(3, 3), "low"),
        (lambda: Int(0, 2.5), "high"),  # type: ignore[arg-type]
        (lambda: Int(0, 10, log=True), "low"),
        (lambda: Choice([]), "option"),
        (lambda: Choice("abc"), "option"),
        (lambda: Space({}), "space"),
        (lambda: Optimizer(mixed_space(), eps0=0.1), "eps0"),
        (lambda: Space(mixed_space()).encode({"lr": 1e-3}), "model"),
        (lambda: Int(1, 3).encode(4), "4"),
        (lambda: Choice(ACTS).encode("swish"), "swish"),
    ],
)
def test_bad_definitions_name_the_argument(make: Any, name: str, raises_named: Any) -> None:
    with raises_named(name):
        make()


def _run(opt: Optimizer, rounds: int) -> list[dict[str, Any]]:
    out = []
    for _ in range(rounds):
        batch = opt.ask(5)
        opt.tell(batch[:4], [mixed_reward(p) for p in batch[:4]])  # one ask left open
        out += batch
    return out


def test_exact_save_and_restore(tmp_path: Path) -> None:
    opt = Optimizer(mixed_space(), seed=6)
    _run(opt, 10)
    pending = opt.ask()  # asked, not yet told
    blob = opt.to_bytes()
    path = tmp_path / "run.rlpf-space"
    opt.save(path)
    copies = [Optimizer.from_bytes(blob), pickle.loads(pickle.dumps(opt)), Optimizer.load(path)]
    opt.tell(pending, mixed_reward(pending))
    expected = _run(opt, 5)
    for other in copies:
        other.tell(pending, mixed_reward(pending))  # told with the θ asked before the save
        np.testing.assert_array_equal(other.rlpf.thetas[-1], opt.rlpf.thetas[-21])
        assert _run(other, 5) == expected
        assert other.to_bytes() == opt.to_bytes()


def test_modes_are_decoded() -> None:
    # two equal optima, in two different options
    def reward(p: dict[str, Any]) -> float:
        if p["act"] == "relu":
            return -((p["x"] - 0.5) ** 2)
        if p["act"] == "sigmoid":
            return -((p["x"] + 0.5) ** 2)
        return -1.0

    opt = Optimizer({"act": Choice(["relu", "tanh", "sigmoid"]), "x": Float(-1.0, 1.0)}, seed=7)
    for _ in range(100):
        batch = opt.ask(10)
        opt.tell(batch, [reward(p) for p in batch])
    modes = opt.modes(min_reward=-1e-3)
    found = {(m.params["act"], round(m.params["x"], 1)) for m in modes}
    assert found == {("relu", 0.5), ("sigmoid", -0.5)}
    for m in modes:
        assert m.params == opt.space.decode(m.theta)
        assert m.reward == pytest.approx(reward(m.params))
