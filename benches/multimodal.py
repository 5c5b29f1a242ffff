"""Multimodal benchmark: how many of the global optima each method finds.

Functions with several known global optima, from the CEC 2013 niching
benchmark (X. Li, A. Engelbrecht, M. Epitropakis, "Benchmark functions for CEC
2013 special session and competition on niching methods for multimodal
function optimization", 2013) at its official budgets and niche radii: F1–F7
and F10, the ones in one and two dimensions without composition; plus a 3D
product of its Equal Maxima function.
For each function, at a fixed budget of evaluations, the *peak ratio* is the
fraction of global optima found within an accuracy ε of the optimal value,
counted as in the CEC 2013 code (``how_many_goptima``): the evaluated points
within ε are taken best first, and a point more than the niche radius r from
every point already taken marks a new optimum.

Methods, each over the same budget and seeds, every evaluated point counted:

- RLPF with its defaults (the lineage search), asking 20 trials at a time;
- RLPF's own answer, ``opt.modes()``, counted the same way;
- RLPF's particle search (``search="particles"``: the local noise scale and
  sharing);
- RLPF as in the paper: the global schedule and no sharing
  (``noise_scale="global", sharing=False``);
- GRS, global random sampling;
- CMA-ES with restarts and increasing population (IPOP; Auger & Hansen 2005),
  pycma's ``cma.fmin2(..., restarts=9, incpopsize=2)``.

Run:  python benches/multimodal.py [--seeds 20] [--jobs 2] [--quick] [--json out.json]
      [--problems Shubert,Vincent] [--rlpf-only]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass

import numpy as np

import rlpf
from rlpf.problems import himmelblau

ACCURACIES = (1e-1, 1e-2, 1e-3, 1e-4, 1e-5)


@dataclass(frozen=True)
class Problem:
    name: str
    f: Callable[[np.ndarray], np.ndarray]  # (n, d) -> (n,), maximised
    bounds: list[tuple[float, float]]
    optimum: float
    n_optima: int
    radius: float
    budget: int


def five_uneven_peak_trap(x: np.ndarray) -> np.ndarray:
    """CEC 2013 F1 on [0, 30]: piecewise linear, two global optima of value 200 (x = 0, 30)."""
    t = x[:, 0]
    pieces = [
        (t < 2.5, 80.0 * (2.5 - t)),
        (t < 5.0, 64.0 * (t - 2.5)),
        (t < 7.5, 64.0 * (7.5 - t)),
        (t < 12.5, 28.0 * (t - 7.5)),
        (t < 17.5, 28.0 * (17.5 - t)),
        (t < 22.5, 32.0 * (t - 17.5)),
        (t < 27.5, 32.0 * (27.5 - t)),
    ]
    return np.select([c for c, _ in pieces], [v for _, v in pieces], 80.0 * (t - 27.5))


def equal_maxima(x: np.ndarray) -> np.ndarray:
    """CEC 2013 F2: sin^6(5πx) on [0, 1], five optima of value 1."""
    return np.prod(np.sin(5.0 * np.pi * x) ** 6, axis=1)


def uneven_decreasing_maxima(x: np.ndarray) -> np.ndarray:
    """CEC 2013 F3 on [0, 1]: five peaks of decreasing height, one global of value 1."""
    t = x[:, 0]
    envelope = np.exp(-2.0 * np.log(2.0) * ((t - 0.08) / 0.854) ** 2)
    return envelope * np.sin(5.0 * np.pi * (t**0.75 - 0.05)) ** 6


def six_hump_camel(x: np.ndarray) -> np.ndarray:
    """CEC 2013 F5: the negated six-hump camel back, two optima of value 1.031628453489877
    (the competition's code; its report's formula has a stray factor 4)."""
    a, b = x[:, 0], x[:, 1]
    return -((4.0 - 2.1 * a**2 + a**4 / 3.0) * a**2 + a * b + (4.0 * b**2 - 4.0) * b**2)


def shubert(x: np.ndarray) -> np.ndarray:
    """CEC 2013 F6: −∏ Σ_j j·cos((j+1)x_i + j) on [−10, 10]², 18 optima of value 186.7309."""
    j = np.arange(1, 6, dtype=np.float64)
    terms = j * np.cos((j + 1.0) * x[:, :, None] + j)
    return -np.prod(terms.sum(axis=2), axis=1)


def vincent(x: np.ndarray) -> np.ndarray:
    """CEC 2013 F7: mean of sin(10·ln x_i) on [0.25, 10]², 36 optima of value 1."""
    return np.mean(np.sin(10.0 * np.log(x)), axis=1)


def modified_rastrigin(x: np.ndarray) -> np.ndarray:
    """CEC 2013 F10: −Σ (10 + 9·cos(2π k_i x_i)), k = (3, 4), on [0, 1]², 12 optima of value −2."""
    k = np.array([3.0, 4.0])
    return -np.sum(10.0 + 9.0 * np.cos(2.0 * np.pi * k * x), axis=1)


# The CEC 2013 functions with their official budgets (MaxFEs) and niche radii.
PROBLEMS = [
    Problem(
        "Five-uneven-peak trap 1D (F1)",
        five_uneven_peak_trap,
        [(0.0, 30.0)],
        200.0,
        2,
        0.01,
        50_000,
    ),
    Problem("Equal Maxima 1D (F2)", equal_maxima, [(0.0, 1.0)], 1.0, 5, 0.01, 50_000),
    Problem(
        "Uneven decreasing maxima 1D (F3)",
        uneven_decreasing_maxima,
        [(0.0, 1.0)],
        1.0,
        1,
        0.01,
        50_000,
    ),
    Problem("Himmelblau 2D (F4)", himmelblau, [(-6.0, 6.0)] * 2, 200.0, 4, 0.01, 50_000),
    Problem(
        "Six-hump camel 2D (F5)",
        six_hump_camel,
        [(-1.9, 1.9), (-1.1, 1.1)],
        1.031628453489877,
        2,
        0.5,
        50_000,
    ),
    Problem("Shubert 2D (F6)", shubert, [(-10.0, 10.0)] * 2, 186.7309088310239, 18, 0.5, 200_000),
    Problem("Vincent 2D (F7)", vincent, [(0.25, 10.0)] * 2, 1.0, 36, 0.2, 200_000),
    Problem(
        "Modified Rastrigin 2D (F10)", modified_rastrigin, [(0.0, 1.0)] * 2, -2.0, 12, 0.01, 200_000
    ),
    Problem("Equal Maxima 3D, [0, 0.4]³", equal_maxima, [(0.0, 0.4)] * 3, 1.0, 8, 0.01, 30_000),
]


def optima_found(thetas: np.ndarray, values: np.ndarray, p: Problem, accuracy: float) -> int:
    """CEC 2013 ``how_many_goptima``: seeds within ``accuracy``, ``p.radius`` apart."""
    good = values >= p.optimum - accuracy
    order = np.argsort(-values[good], kind="stable")
    seeds: list[np.ndarray] = []
    for theta in thetas[good][order]:
        if all(np.linalg.norm(theta - s) > p.radius for s in seeds):
            seeds.append(theta)
            if len(seeds) == p.n_optima:
                break
    return len(seeds)


def run_rlpf(p: Problem, seed: int, **options) -> tuple[np.ndarray, np.ndarray, rlpf.RLPF]:
    opt = rlpf.RLPF(p.bounds, seed=seed, **options)
    for _ in range(p.budget // 20):
        thetas = opt.ask(20)
        opt.tell(thetas, p.f(thetas))
    return opt.thetas, opt.rewards, opt


def run_grs(p: Problem, seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    lo, hi = np.array(p.bounds).T
    thetas = rng.uniform(lo, hi, size=(p.budget, len(p.bounds)))
    return thetas, p.f(thetas)


def run_ipop(p: Problem, seed: int) -> tuple[np.ndarray, np.ndarray]:
    import cma

    lo, hi = np.array(p.bounds).T
    seen_t: list[np.ndarray] = []
    seen_v: list[float] = []

    d = len(lo)

    # Search the unit cube, mapped onto the box, so one σ0 fits every dimension.
    # pycma does not run in 1D, so a 1D problem gets a second, ignored coordinate.
    def cost(u: np.ndarray) -> float:
        x = lo + (hi - lo) * np.clip(np.asarray(u, dtype=np.float64)[:d], 0.0, 1.0)
        if len(seen_v) >= p.budget:
            return math.inf  # never asked: the budget stops the run first
        v = float(p.f(x[None, :])[0])
        seen_t.append(x)
        seen_v.append(v)
        return -v

    rng = np.random.default_rng(seed)
    options = {
        "bounds": [0.0, 1.0],
        "maxfevals": p.budget,
        "seed": seed + 1,
        "verbose": -9,
    }
    remaining = p.budget
    while remaining > 0:
        # One IPOP run; if it ends early (all restarts spent), a new one starts elsewhere.
        x0 = rng.uniform(0.0, 1.0, size=max(d, 2))
        options["maxfevals"] = remaining
        cma.fmin2(cost, list(x0), 0.3, options, restarts=9, incpopsize=2, bipop=False)
        remaining = p.budget - len(seen_v)
        options["seed"] = int(options["seed"]) + 1000
    return np.array(seen_t), np.array(seen_v)


VARIANTS = {
    "RLPF, search='particles'": {"search": "particles"},
    "RLPF, paper schedule": {"noise_scale": "global", "sharing": False},
}


def one_seed(
    p: Problem, s: int, rlpf_only: bool = False
) -> tuple[dict[str, list[float]], dict[str, float]]:
    """Every method (or RLPF's defaults alone) on problem ``p`` with seed ``s``: peak ratios
    per accuracy, and seconds."""
    runs: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    spent: dict[str, float] = {}
    start = time.perf_counter()
    t, v, opt = run_rlpf(p, s)
    spent["RLPF"] = time.perf_counter() - start
    start = time.perf_counter()
    modes = opt.modes()
    runs["RLPF modes()"] = (np.array([m.theta for m in modes]), np.array([m.reward for m in modes]))
    spent["RLPF modes()"] = time.perf_counter() - start
    runs["RLPF"] = (t, v)
    for name, options in {} if rlpf_only else VARIANTS.items():
        start = time.perf_counter()
        tv, vv, _ = run_rlpf(p, s, **options)
        spent[name] = time.perf_counter() - start
        runs[name] = (tv, vv)
    for name, run in () if rlpf_only else (("GRS", run_grs), ("CMA-ES IPOP", run_ipop)):
        start = time.perf_counter()
        runs[name] = run(p, s)
        spent[name] = time.perf_counter() - start
    found = {
        m: [optima_found(tt, vv, p, eps) / p.n_optima for eps in ACCURACIES]
        for m, (tt, vv) in runs.items()
    }
    return found, spent


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--quick", action="store_true", help="3 seeds, a tenth of each budget")
    parser.add_argument("--json", help="write the results here")
    parser.add_argument("--jobs", type=int, default=min(2, os.cpu_count() or 1))
    parser.add_argument(
        "--problems", help="comma-separated prefixes of the problem names (default: all)"
    )
    parser.add_argument(
        "--rlpf-only", action="store_true", help="RLPF's defaults and modes() alone"
    )
    args = parser.parse_args(argv)
    seeds = 3 if args.quick else args.seeds
    problems = PROBLEMS
    if args.quick:
        problems = [
            Problem(p.name, p.f, p.bounds, p.optimum, p.n_optima, p.radius, p.budget // 10)
            for p in PROBLEMS
        ]
    if args.problems:
        prefixes = args.problems.split(",")
        problems = [p for p in problems if any(p.name.startswith(x) for x in prefixes)]
    methods = ["RLPF", "RLPF modes()"]
    if not args.rlpf_only:
        methods += [*VARIANTS, "GRS", "CMA-ES IPOP"]
    results: dict[str, dict[str, list[float]]] = {}
    for p in problems:
        ratios = {m: np.zeros((seeds, len(ACCURACIES))) for m in methods}
        seconds = dict.fromkeys(methods, 0.0)
        with ProcessPoolExecutor(args.jobs) as pool:
            runs = pool.map(one_seed, [p] * seeds, range(seeds), [args.rlpf_only] * seeds)
            for s, (found, spent) in enumerate(runs):
                for m in methods:
                    ratios[m][s] = found[m]
                    seconds[m] += spent[m]
        results[p.name] = {m: ratios[m].mean(axis=0).tolist() for m in methods}
        print(f"\n{p.name}: {p.n_optima} optima, {p.budget} evaluations, {seeds} seeds")
        print("| method | " + " | ".join(f"ε={e:g}" for e in ACCURACIES) + " | seconds/run |")
        print("|---|" + "---|" * (len(ACCURACIES) + 1))
        for m in methods:
            cells = " | ".join(f"{x:.2f}" for x in results[p.name][m])
            print(f"| {m} | {cells} | {seconds[m] / seeds:.2f} |", flush=True)
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(
                {"seeds": seeds, "accuracies": ACCURACIES, "peak_ratio": results}, fh, indent=1
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
