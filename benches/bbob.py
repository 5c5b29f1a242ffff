"""BBOB benchmark: runtime ECDFs of rlpf and reference optimisers on COCO's ``bbob`` suite.

The community's standard black-box benchmark (COCO, Hansen et al., "COCO: a
platform for comparing continuous optimizers in a black-box setting",
Optimization Methods and Software 36, 2021), run through its own Python
module ``cocoex`` (PyPI: ``coco-experiment``):

- suite ``bbob``, functions f1–f24, dimensions 2, 3, 5, 10, 20, instances 1–3,
  the box [−5, 5]^d for every method, a budget of ``budget_multiplier·d``
  evaluations (1000·d by default);
- 51 targets Δf = f − f_opt ∈ {10^2, 10^1.8, …, 10^−8}, COCO's ``bbob`` default;
- the runtime of a (function, instance, target) triple is the number of
  evaluations until the best Δf so far first reaches the target; the runtime
  ECDF at x evaluations is the fraction of triples with runtime <= x. With one
  run per instance this is what ``cocopp`` draws left of the budget (its
  simulated restarts only add runtimes beyond it); no restart is simulated here.

A run stops at the budget or at the final target 10^−8, whichever comes first.
Every method sees the same problems, budgets and seeds (one seed per function,
dimension and instance, shared by the methods).

Methods are entries of ``METHODS``: a name -> function(problem, budget, seed)
that evaluates ``problem(x)`` until ``problem.done`` (``EXTRA_METHODS`` holds
option sweeps, run only when named). Adding a method is adding one entry. Each
method's raw results are kept in their own file, and a run replaces only the
rows it reran: ``--methods rlpf`` after a change of the library reruns rlpf
alone, and the report and figures cover every method of ``METHODS`` or named
by ``--methods`` that has rows on disk (``--report-only`` rebuilds them
without running). Keep sweeps in their own ``--out`` so the main figures stay
readable.

Run:  python benches/bbob.py [--methods rlpf,cmaes-ipop] [--dims 2,5] [--functions 1-24]
                             [--instances 1-3] [--budget-multiplier 1000] [--jobs 1]
                             [--seed 0] [--quick] [--report-only] [--no-figures]
                             [--coco-data] [--cocopp] [--out DIR]

Output (``--out``, default benches/results/bbob/):

- ``raw/<method>_<budget multiplier>.json``: per function, dimension and
  instance, the evaluations at which each target was first hit (null if never),
  the best Δf, the evaluations used and the CPU seconds taken;
- ``figures_<budget multiplier>/ecdf_<d>D.png`` (all functions) and
  ``ecdf_<d>D_<group>.png`` per function group;
- ``report_<budget multiplier>.md``: per dimension the ECDF fraction and area
  at the budget per method and group, the fraction of targets hit per
  function, the evaluations to reach 10^−8 on the sphere, and the ratio of
  rlpf to CMA-ES IPOP per dimension and group.

With ``--coco-data`` every evaluation is also logged by COCO's own ``bbob``
observer under ``<out>/exdata/<method>/``, which ``python -m cocopp`` reads.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import tempfile
import time
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

import numpy as np

import rlpf

try:
    import cocoex
except ImportError:  # pragma: no cover - the bench and test extras install it
    sys.exit("benches/bbob.py needs COCO's Python module: pip install coco-experiment")

HERE = Path(__file__).resolve().parent
DEFAULT_OUT = HERE / "results" / "bbob"

# COCO's bbob targets: Δf = 10^2, 10^1.8, ..., 10^-8 (51 values, 0.2 apart in log10).
TARGETS = 10.0 ** np.linspace(2.0, -8.0, 51)
FINAL_TARGET = TARGETS[-1]
LOWER, UPPER = -5.0, 5.0

GROUPS: dict[str, tuple[str, range]] = {
    "separable": ("separable f1–f5", range(1, 6)),
    "lowcond": ("low or moderate conditioning f6–f9", range(6, 10)),
    "highcond": ("high conditioning, unimodal f10–f14", range(10, 15)),
    "multi": ("multimodal, adequate global structure f15–f19", range(15, 20)),
    "multi-weak": ("multimodal, weak global structure f20–f24", range(20, 25)),
}
FUNCTION_NAMES = {
    1: "sphere",
    2: "ellipsoid separable",
    3: "Rastrigin separable",
    4: "Büche-Rastrigin",
    5: "linear slope",
    6: "attractive sector",
    7: "step ellipsoid",
    8: "Rosenbrock",
    9: "Rosenbrock rotated",
    10: "ellipsoid",
    11: "discus",
    12: "bent cigar",
    13: "sharp ridge",
    14: "different powers",
    15: "Rastrigin",
    16: "Weierstrass",
    17: "Schaffer F7",
    18: "Schaffer F7 ill-cond.",
    19: "Griewank-Rosenbrock",
    20: "Schwefel",
    21: "Gallagher 101 peaks",
    22: "Gallagher 21 peaks",
    23: "Katsuura",
    24: "Lunacek bi-Rastrigin",
}


# ---------------------------------------------------------------- the problem a method sees


class BudgetExhausted(Exception):
    """Raised by an evaluation asked for after the run is done."""


class Problem:
    """A bbob problem as a method sees it: f(x), the box, and a budget.

    ``problem(x)`` returns f(x) for one point of shape (d,); ``problem.done`` turns
    True once the budget is used or Δf <= 10^−8 has been reached, and every later
    call raises :class:`BudgetExhausted`. The harness records each improvement of
    the best f, so methods need no bookkeeping of their own.
    """

    def __init__(self, coco_problem: Any, f_opt: float, budget: int) -> None:
        self._p = coco_problem
        self.dimension: int = coco_problem.dimension
        self.lower_bounds = np.full(self.dimension, LOWER)
        self.upper_bounds = np.full(self.dimension, UPPER)
        self.bounds = np.column_stack([self.lower_bounds, self.upper_bounds])
        self.budget = budget
        self.f_opt = f_opt
        self.evaluations = 0
        self.best_f = math.inf
        self.improvements: list[tuple[int, float]] = []  # (evaluation, new best Δf)

    @property
    def remaining(self) -> int:
        return self.budget - self.evaluations

    @property
    def done(self) -> bool:
        return self.evaluations >= self.budget or self.best_f - self.f_opt <= FINAL_TARGET

    def __call__(self, x: np.ndarray) -> float:
        if self.done:
            raise BudgetExhausted
        f = float(self._p(np.asarray(x, dtype=np.float64)))
        self.evaluations += 1
        if f < self.best_f:
            self.best_f = f
            self.improvements.append((self.evaluations, f - self.f_opt))
        return f

    def first_hits(self) -> list[int | None]:
        """For each target, the evaluation at which the best Δf first reached it, or None."""
        hits: list[int | None] = []
        k = 0
        for target in TARGETS:
            while k < len(self.improvements) and self.improvements[k][1] > target:
                k += 1
            hits.append(self.improvements[k][0] if k < len(self.improvements) else None)
        return hits


def f_opt_of(coco_problem: Any) -> float:
    """f at the problem's optimum, as COCO defines it.

    ``cocoex`` does not expose f_opt directly; it writes the optimum x_opt on
    request, and f(x_opt) is f_opt for every bbob function (checked against the
    Fopt that COCO's own logger writes, for f1–f24, d = 2…20, instances 1–3).
    This one evaluation happens before the run and is not counted.
    """
    cwd = os.getcwd()
    with tempfile.TemporaryDirectory() as tmp:
        os.chdir(tmp)
        try:
            coco_problem._best_parameter("print")
            x_opt = np.loadtxt("._bbob_problem_best_parameter.txt", ndmin=1)
        finally:
            os.chdir(cwd)
    return float(coco_problem(x_opt))


# ---------------------------------------------------------------- methods


def _ask_tell(opt: Any, problem: Problem, batch: int) -> None:
    """Drive an rlpf-style ask/tell optimiser (costs, maximize=False) in batches."""
    while not problem.done:
        k = min(batch, problem.remaining)
        thetas = opt.ask(k)
        costs = np.empty(k)
        for j, x in enumerate(thetas):
            costs[j] = problem(x)
            if problem.done:  # the final target is hit: tell what was evaluated
                thetas, costs = thetas[: j + 1], costs[: j + 1]
                break
        opt.tell(thetas, costs)


def rlpf_defaults(problem: Problem, budget: int, seed: int) -> None:
    """The library's defaults, asked and told in batches of 10."""
    opt = rlpf.RLPF(problem.bounds, seed=seed, maximize=False)
    _ask_tell(opt, problem, 10)


# The paper's Algorithm 1: the global noise schedule ε_n = ε0·λ^(n−L−1)
# (ε0 = 5% of the width, λ = 0.999 with the global scale) and no sharing,
# as in benches/gym_bench.py.
PAPER: dict[str, Any] = {"noise_scale": "global", "sharing": False}


def rlpf_paper(problem: Problem, budget: int, seed: int) -> None:
    """The paper's configuration, in batches of 10 (``RLPF.paper`` when the library has it)."""
    if hasattr(rlpf.RLPF, "paper"):
        opt = rlpf.RLPF.paper(problem.bounds, seed=seed, maximize=False)
    else:
        opt = rlpf.RLPF(problem.bounds, seed=seed, maximize=False, **PAPER)
    _ask_tell(opt, problem, 10)


def rlpf_with(batch: int = 10, **options: Any) -> Callable[[Problem, int, int], None]:
    """A method: rlpf with these options (``EXTRA_METHODS["x"] = rlpf_with(beta=100)``),
    asked and told in batches of ``batch``."""

    def run(problem: Problem, budget: int, seed: int) -> None:
        opt = rlpf.RLPF(problem.bounds, seed=seed, maximize=False, **options)
        _ask_tell(opt, problem, batch)

    run.__doc__ = f"rlpf with {options}, in batches of {batch}."
    return run


def random_search(problem: Problem, budget: int, seed: int) -> None:
    """Uniform random search in the box."""
    rng = np.random.default_rng(seed)
    while not problem.done:
        problem(rng.uniform(LOWER, UPPER, problem.dimension))


SIGMA0 = 2.0  # COCO practice for [-5, 5]^d: a fifth of the width


def _cmaes_run(
    problem: Problem,
    rng: np.random.Generator,
    popsize: int,
    sigma0: float,
    seed: int,
    centre: bool = False,
) -> int:
    """One run of ``cmaes.CMA`` from a uniform start in [-4, 4]^d (from the origin, the
    centre of the box, if ``centre``) until it stops.

    Returns the evaluations it used.
    """
    import cmaes

    start = problem.evaluations
    d = problem.dimension
    mean = np.zeros(d) if centre else rng.uniform(-4.0, 4.0, d)
    es = cmaes.CMA(
        mean=mean, sigma=sigma0, bounds=problem.bounds, seed=seed, population_size=popsize
    )
    while not problem.done and not es.should_stop():
        if problem.remaining < es.population_size:
            # Not enough budget for a whole generation: spend it on samples and stop.
            while not problem.done:
                problem(es.ask())
            break
        solutions = []
        for _ in range(es.population_size):
            x = es.ask()
            solutions.append((x, problem(x)))
            if problem.done:
                break
        if problem.done:
            break
        es.tell(solutions)
    return problem.evaluations - start


def _default_popsize(d: int) -> int:
    return 4 + int(3 * math.log(d))


def cmaes_ipop(problem: Problem, budget: int, seed: int, centre: bool = False) -> None:
    """``cmaes.CMA`` with IPOP restarts (Auger & Hansen 2005): population doubled at each
    restart on ``should_stop()``, σ0 = 2, each start uniform in [-4, 4]^d (the first at
    the origin, as rlpf's first run, if ``centre``)."""
    rng = np.random.default_rng(seed)
    popsize = _default_popsize(problem.dimension)
    run = 0
    while not problem.done:
        _cmaes_run(problem, rng, popsize, SIGMA0, seed + 7919 * run, centre and run == 0)
        popsize *= 2
        run += 1


def cmaes_ipop_centre(problem: Problem, budget: int, seed: int) -> None:
    """``cmaes-ipop`` with its first run from the origin, COCO's ``initial_solution`` and the
    centre of the box, where rlpf's first run starts: what that start alone is worth."""
    cmaes_ipop(problem, budget, seed, centre=True)


def cmaes_bipop(problem: Problem, budget: int, seed: int) -> None:
    """``cmaes.CMA`` with BIPOP restarts (Hansen 2009, "Benchmarking a BI-population CMA-ES
    on the BBOB-2009 function testbed").

    After a first run with the default population λ_def, two regimes take turns:
    the large one doubles its population at each of its restarts (σ0 = 2, as IPOP);
    the small one draws λ_s = ⌊λ_def·(λ_large/(2λ_def))^(U²)⌋ and σ0 = 2·10^(−2U),
    U ~ U(0, 1), and runs whenever it has spent fewer evaluations than the large one.
    """
    rng = np.random.default_rng(seed)
    d = problem.dimension
    lam_def = _default_popsize(d)
    run = 0
    _cmaes_run(problem, rng, lam_def, SIGMA0, seed)
    large_restarts = 0
    spent = {"large": 0, "small": 0}
    while not problem.done:
        run += 1
        lam_large = lam_def * 2 ** (large_restarts + 1)
        if large_restarts > 0 and spent["small"] < spent["large"]:
            u = rng.uniform()
            lam = int(lam_def * (0.5 * lam_large / lam_def) ** (u * u))
            spent["small"] += _cmaes_run(
                problem, rng, lam, SIGMA0 * 10 ** (-2 * u), seed + 7919 * run
            )
        else:
            spent["large"] += _cmaes_run(problem, rng, lam_large, SIGMA0, seed + 7919 * run)
            large_restarts += 1


def pycma_ipop(problem: Problem, budget: int, seed: int) -> None:
    """pycma's own IPOP: ``cma.fmin2(..., restarts=..., incpopsize=2)``, σ0 = 2, bounds [-5, 5],
    each start uniform in [-4, 4]^d (a cross-check of ``cmaes-ipop``)."""
    import warnings

    import cma

    rng = np.random.default_rng(seed)
    d = problem.dimension

    def x0() -> np.ndarray:
        return rng.uniform(-4.0, 4.0, d)

    options = {
        "bounds": [LOWER, UPPER],
        "seed": seed + 1,
        "verbose": -9,
        "maxfevals": budget,
        "verb_log": 0,
        "verb_disp": 0,
    }
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            while not problem.done:
                cma.fmin2(problem, x0, SIGMA0, options, restarts=100, incpopsize=2)
        except BudgetExhausted:
            pass


# name -> function(problem, budget, seed); the figures draw them in this order.
METHODS: dict[str, Callable[[Problem, int, int], None]] = {
    "rlpf": rlpf_defaults,
    "rlpf-1": rlpf_with(batch=1),
    "rlpf-particles": rlpf_with(search="particles"),
    "rlpf-paper": rlpf_paper,
    "cmaes-ipop": cmaes_ipop,
    "cmaes-bipop": cmaes_bipop,
    "pycma-ipop": pycma_ipop,
    "random": random_search,
}
# Sweeps of the options and cross-checks, run only when named with --methods.
EXTRA_METHODS: dict[str, Callable[[Problem, int, int], None]] = {
    "rlpf-nosharing": rlpf_with(search="particles", sharing=False),
    "rlpf-beta5": rlpf_with(search="particles", beta=5.0),
    "rlpf-beta100": rlpf_with(search="particles", beta=100.0),
    "rlpf-beta300": rlpf_with(search="particles", beta=300.0),
    "rlpf-nosharing-beta100": rlpf_with(search="particles", sharing=False, beta=100.0),
    "rlpf-nosharing-beta300": rlpf_with(search="particles", sharing=False, beta=300.0),
    "rlpf-global": rlpf_with(search="particles", noise_scale="global"),
    "rlpf-sir": rlpf_with(search="particles", variant="sir"),
    "rlpf-p0": rlpf_with(search="particles", p_explore=0.0),
    "rlpf-eps0.1": rlpf_with(search="particles", eps0=0.1),
    "rlpf-eps2": rlpf_with(search="particles", eps0=2.0),
    "rlpf-shift": rlpf_with(search="particles", transform="shift"),
    "rlpf-diagonal": rlpf_with(covariance="diagonal"),
    "cmaes-ipop-centre": cmaes_ipop_centre,
}
ALL_METHODS = {**METHODS, **EXTRA_METHODS}
# Line styles of the standard methods (others cycle through matplotlib's colours).
STYLES: dict[str, dict[str, Any]] = {
    "rlpf": {"color": "C0", "ls": "-", "lw": 2.5},
    "rlpf-1": {"color": "C0", "ls": ":", "lw": 2.2},
    "rlpf-particles": {"color": "C4", "ls": "-", "lw": 1.8},
    "rlpf-paper": {"color": "C4", "ls": "--", "lw": 1.8},
    "cmaes-ipop": {"color": "C3", "ls": "-", "lw": 2.5},
    "cmaes-bipop": {"color": "C1", "ls": "--", "lw": 1.8},
    "pycma-ipop": {"color": "C2", "ls": ":", "lw": 2.2},
    "random": {"color": "0.45", "ls": "-", "lw": 1.5},
}
LABELS = {
    "rlpf": "rlpf defaults",
    "rlpf-1": "rlpf defaults, one trial per ask",
    "rlpf-particles": "rlpf search='particles'",
    "rlpf-paper": "rlpf paper",
    "cmaes-ipop": "CMA-ES IPOP (cmaes)",
    "cmaes-bipop": "CMA-ES BIPOP (cmaes)",
    "pycma-ipop": "CMA-ES IPOP (pycma)",
    "random": "random search",
    "rlpf-diagonal": "rlpf covariance='diagonal'",
    "cmaes-ipop-centre": "CMA-ES IPOP (cmaes), first run from the centre",
}


# ---------------------------------------------------------------- running


def seed_of(base: int, function: int, dim: int, instance: int) -> int:
    """The seed of one problem, the same for every method."""
    return base * 1_000_000 + function * 10_000 + dim * 100 + instance


_OBSERVERS: dict[str, Any] = {}


def _observer(method: str, coco_data: Path) -> Any:
    """One COCO ``bbob`` observer per method and process, writing to ``coco_data/<method>``.

    COCO writes to ``exdata/<result_folder>`` of the working directory at the
    time of each write, and adds a suffix to a folder that exists: the folder is
    emptied first, and runs observed with ``coco_data.name == "exdata"`` happen
    with ``coco_data.parent`` as the working directory (see :func:`run_one`).
    """
    if method not in _OBSERVERS:
        import shutil

        coco_data.mkdir(parents=True, exist_ok=True)
        shutil.rmtree(coco_data / method, ignore_errors=True)
        _OBSERVERS[method] = cocoex.Observer(
            "bbob", f"result_folder: {method} algorithm_name: {method}"
        )
    return _OBSERVERS[method]


def run_one(
    method: str,
    function: int,
    dim: int,
    instance: int,
    multiplier: float,
    base_seed: int,
    coco_data: Path | None = None,
) -> dict[str, Any]:
    """One run of one method on one problem; returns its raw record."""
    suite = cocoex.Suite(
        "bbob", f"instances: {instance}", f"dimensions: {dim} function_indices: {function}"
    )
    coco_problem = suite[0]
    f_opt = f_opt_of(coco_problem)
    cwd = os.getcwd()
    if coco_data is not None:
        os.chdir(coco_data.parent)
        coco_problem.observe_with(_observer(method, coco_data))
    budget = int(multiplier * dim)
    problem = Problem(coco_problem, f_opt, budget)
    seed = seed_of(base_seed, function, dim, instance)
    t0 = time.process_time()
    try:
        ALL_METHODS[method](problem, budget, seed)
    except BudgetExhausted:
        pass
    finally:
        seconds = time.process_time() - t0
        coco_problem.free()  # flushes COCO's logs
        os.chdir(cwd)
    return {
        "method": method,
        "function": function,
        "dim": dim,
        "instance": instance,
        "seed": seed,
        "budget": budget,
        "evaluations": problem.evaluations,
        "best_delta_f": problem.best_f - f_opt,
        "first_hits": problem.first_hits(),
        "cpu_seconds": round(seconds, 4),
    }


def _run_task(args: tuple[Any, ...]) -> dict[str, Any]:
    return run_one(*args)


def raw_path(out: Path, method: str, multiplier: float) -> Path:
    return out / "raw" / f"{method}_{multiplier:g}.json"


def load_raw(out: Path, method: str, multiplier: float) -> dict[tuple[int, int, int], dict]:
    path = raw_path(out, method, multiplier)
    if not path.exists():
        return {}
    rows = json.loads(path.read_text())["runs"]
    return {(r["function"], r["dim"], r["instance"]): r for r in rows}


def save_raw(out: Path, method: str, multiplier: float, rows: dict) -> None:
    path = raw_path(out, method, multiplier)
    path.parent.mkdir(parents=True, exist_ok=True)
    runs = [rows[k] for k in sorted(rows)]
    doc = {
        "method": method,
        "budget_multiplier": multiplier,
        "targets": [float(t) for t in TARGETS],
        "runs": runs,
    }
    # One run a line: small diffs between reruns, still valid JSON.
    body = ",\n".join(json.dumps(r, separators=(",", ":")) for r in runs)
    head = json.dumps({k: v for k, v in doc.items() if k != "runs"})[:-1]
    path.write_text(f'{head}, "runs": [\n{body}\n]}}\n')


def run_all(
    methods: list[str],
    functions: list[int],
    dims: list[int],
    instances: list[int],
    multiplier: float,
    base_seed: int,
    jobs: int,
    out: Path,
    coco_data: bool,
) -> dict[str, dict[int, float]]:
    """Run every method on every problem, saving each method's rows as it finishes a dimension."""
    timing: dict[str, dict[int, float]] = {m: {} for m in methods}
    # Dimension by dimension, so a run cut short still holds every method at the small d.
    for dim in dims:
        for method in methods:
            rows = load_raw(out, method, multiplier)
            tasks = [
                (
                    method,
                    f,
                    dim,
                    i,
                    multiplier,
                    base_seed,
                    out.resolve() / "exdata" if coco_data else None,
                )
                for f in functions
                for i in instances
            ]
            t0 = time.perf_counter()
            if jobs > 1:
                from multiprocessing import Pool

                with Pool(jobs) as pool:
                    results = pool.map(_run_task, tasks)
            else:
                results = [_run_task(t) for t in tasks]
            wall = time.perf_counter() - t0
            cpu = sum(r["cpu_seconds"] for r in results)
            timing[method][dim] = cpu
            for r in results:
                rows[(r["function"], r["dim"], r["instance"])] = r
            save_raw(out, method, multiplier, rows)
            print(
                f"{method:>14} d={dim:<2} {len(results)} runs"
                f"  cpu {cpu:7.1f} s  wall {wall:7.1f} s",
                flush=True,
            )
    return timing


# ---------------------------------------------------------------- ECDF and report


def runtimes(rows: Iterable[dict]) -> np.ndarray:
    """Runtimes of every (function, instance, target) triple; inf where the target was missed."""
    values = []
    for r in rows:
        for hit in r["first_hits"]:
            values.append(math.inf if hit is None else float(hit))
    return np.array(values)


def ecdf(rt: np.ndarray, evals: np.ndarray) -> np.ndarray:
    """Fraction of triples with runtime <= each entry of ``evals``."""
    if rt.size == 0:
        return np.zeros_like(evals, dtype=float)
    srt = np.sort(rt)
    return np.searchsorted(srt, evals, side="right") / rt.size


def ecdf_area(rt: np.ndarray, dim: int, multiplier: float) -> float:
    """The ECDF's mean over x = log10(evaluations/d) in [0, log10(multiplier)], in [0, 1].

    Earlier hits weigh more: a triple solved at the first evaluation counts 1,
    one solved at the budget counts 0, an unsolved one 0.
    """
    if rt.size == 0:
        return 0.0
    span = math.log10(multiplier)
    solved = rt[rt <= multiplier * dim]
    x = np.log10(np.maximum(solved / dim, 1.0))
    return float(np.sum((span - x) / span) / rt.size)


def select(rows: dict, dim: int, functions: Iterable[int], instances: list[int]) -> list[dict]:
    fs = set(functions)
    return [r for (f, d, i), r in rows.items() if d == dim and f in fs and i in instances]


def label(method: str) -> str:
    return LABELS.get(method, method)


def plot_ecdf(
    data: dict[str, list[dict]], dim: int, multiplier: float, title: str, path: Path
) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(9.0, 4.8), dpi=110)
    xmin, xmax = math.log10(1.0 / dim), math.log10(multiplier)
    styles = ["-", "--", "-.", ":"]
    k_other = 0
    for method, rows in data.items():
        if method in STYLES:
            style = STYLES[method]
        else:
            style = {"color": f"C{(4 + k_other) % 10}", "ls": styles[(k_other // 6) % 4], "lw": 1.8}
            k_other += 1
        rt = runtimes(rows)
        # The exact step function: one step at each distinct runtime within the budget.
        steps = np.unique(rt[rt <= multiplier * dim])
        x = np.concatenate([[xmin], np.log10(steps / dim), [xmax]])
        y = ecdf(rt, np.concatenate([[1.0 / 2], steps, [multiplier * dim]]))
        ax.step(x, y, where="post", **style, label=f"{label(method)} ({y[-1]:.2f})")
    ax.set_xlim(xmin, xmax)
    ax.set_ylim(0.0, 1.0)
    ax.set_xlabel("log10(# f-evaluations / dimension)")
    ax.set_ylabel("fraction of (function, instance, target) pairs")
    n_f = len({r["function"] for rows in data.values() for r in rows})
    n_i = len({r["instance"] for rows in data.values() for r in rows})
    ax.set_title(
        f"bbob {title}, {dim}-D, budget {multiplier:g}·d\n"
        f"{n_f} functions × {n_i} instances × 51 targets 1e2…1e-8",
        fontsize=10,
    )
    ax.grid(True, alpha=0.3)
    ax.legend(
        loc="upper left",
        bbox_to_anchor=(1.02, 1.0),
        fontsize=9,
        title="method (fraction at budget)",
        title_fontsize=9,
        frameon=False,
    )
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def _fmt(v: float | None, digits: int = 2) -> str:
    return "—" if v is None or (isinstance(v, float) and math.isnan(v)) else f"{v:.{digits}f}"


def report(
    out: Path,
    methods: list[str],
    dims: list[int],
    instances: list[int],
    multiplier: float,
    figures: bool = True,
) -> str:
    """Figures and the markdown report from every raw file of ``methods`` on disk."""
    all_rows = {m: load_raw(out, m, multiplier) for m in methods}
    fig_dir = out / f"figures_{multiplier:g}"
    if figures:
        fig_dir.mkdir(parents=True, exist_ok=True)
    methods = [m for m in methods if all_rows[m]]
    lines = [
        f"# bbob runtime ECDFs, budget {multiplier:g}·d",
        "",
        "Generated by `python benches/bbob.py`; fraction = share of (function, instance, "
        "target) triples solved within the budget (51 targets 1e2…1e-8), area = the ECDF's "
        f"mean over log10(evaluations/d) in [0, {math.log10(multiplier):g}].",
        "",
    ]
    summary: dict[tuple[str, int, str], tuple[float, float]] = {}
    for dim in dims:
        present = [m for m in methods if select(all_rows[m], dim, range(1, 25), instances)]
        if not present:
            continue
        fs_all = sorted(
            {
                r["function"]
                for m in present
                for r in select(all_rows[m], dim, range(1, 25), instances)
            }
        )
        groups = [("all", (f"f{fs_all[0]}–f{fs_all[-1]}", range(1, 25)))] + list(GROUPS.items())
        lines += [f"## d = {dim}", ""]
        lines += [
            "ECDF fraction at the budget (area in brackets), per function group:",
            "",
            "| method | " + " | ".join(f"{g} f{fr[0]}–f{fr[-1]}" for g, (_, fr) in groups) + " |",
            "|---|" + "---:|" * len(groups),
        ]
        for m in present:
            cells = []
            for g, (_, fr) in groups:
                rows = select(all_rows[m], dim, fr, instances)
                if not rows:
                    cells.append("—")
                    continue
                rt = runtimes(rows)
                frac = float(ecdf(rt, np.array([multiplier * dim]))[0])
                area = ecdf_area(rt, dim, multiplier)
                summary[(m, dim, g)] = (frac, area)
                cells.append(f"{frac:.3f} ({area:.3f})")
            lines.append(f"| {label(m)} | " + " | ".join(cells) + " |")
        lines.append("")
        if figures:
            data = {m: select(all_rows[m], dim, range(1, 25), instances) for m in present}
            plot_ecdf(
                data, dim, multiplier, f"f{fs_all[0]}–f{fs_all[-1]}", fig_dir / f"ecdf_{dim}D.png"
            )
            lines += [f"![ECDF {dim}-D]({fig_dir.name}/ecdf_{dim}D.png)", ""]
            for g, (title, fr) in GROUPS.items():
                data = {m: select(all_rows[m], dim, fr, instances) for m in present}
                if any(data.values()):
                    plot_ecdf(data, dim, multiplier, title, fig_dir / f"ecdf_{dim}D_{g}.png")
        # Per function: the fraction of targets hit (mean over instances).
        lines += [
            f"Fraction of the 51 targets hit within {multiplier:g}·d, per function "
            "(mean over instances):",
            "",
        ]
        lines += [
            "| function | " + " | ".join(label(m) for m in present) + " |",
            "|---|" + "---:|" * len(present),
        ]
        for f in fs_all:
            cells = []
            for m in present:
                rows = select(all_rows[m], dim, [f], instances)
                cells.append(_fmt(float(np.mean(np.isfinite(runtimes(rows)))) if rows else None))
            lines.append(f"| f{f} {FUNCTION_NAMES[f]} | " + " | ".join(cells) + " |")
        lines.append("")
    # Sphere to 1e-8.
    lines += [
        "## Sphere (f1) to Δf = 1e-8: evaluations per instance",
        "",
        "| method | " + " | ".join(f"d = {d}" for d in dims) + " |",
        "|---|" + "---:|" * len(dims),
    ]
    for m in methods:
        cells = []
        for d in dims:
            rows = sorted(select(all_rows[m], d, [1], instances), key=lambda r: r["instance"])
            if not rows:
                cells.append("—")
                continue
            cells.append(
                " / ".join(
                    "—" if r["first_hits"][-1] is None else str(r["first_hits"][-1]) for r in rows
                )
            )
        lines.append(f"| {label(m)} | " + " | ".join(cells) + " |")
    lines += ["", "— = not reached within the budget.", ""]
    # Ratios against CMA-ES IPOP.
    ref = "cmaes-ipop"
    if ref in methods:
        group_names = ["all"] + list(GROUPS)
        for m in [m for m in methods if m.startswith("rlpf")]:
            lines += [
                f"## Ratio {label(m)} / {label(ref)} (ECDF fraction at {multiplier:g}·d)",
                "",
                "| d | "
                + " | ".join(
                    f"{g} f{GROUPS[g][1][0]}–f{GROUPS[g][1][-1]}" if g in GROUPS else g
                    for g in group_names
                )
                + " |",
                "|---|" + "---:|" * len(group_names),
            ]
            for d in dims:
                cells = []
                for g in group_names:
                    a, b = summary.get((m, d, g)), summary.get((ref, d, g))
                    cells.append(
                        "—" if a is None or b is None or b[0] == 0 else f"{a[0] / b[0]:.2f}"
                    )
                if any(c != "—" for c in cells):
                    lines.append(f"| {d} | " + " | ".join(cells) + " |")
            lines.append("")
    # Headline and CPU time.
    lines += [
        "## Headline: ECDF fraction at the budget, all functions",
        "",
        "| d | " + " | ".join(label(m) for m in methods) + " |",
        "|---|" + "---:|" * len(methods),
    ]
    for d in dims:
        cells = [_fmt(summary.get((m, d, "all"), (None,))[0], 3) for m in methods]
        if any(c != "—" for c in cells):
            lines.append(f"| {d} | " + " | ".join(cells) + " |")
    lines += [
        "",
        "## CPU seconds per method and dimension (sum over runs)",
        "",
        "| method | " + " | ".join(f"d = {d}" for d in dims) + " |",
        "|---|" + "---:|" * len(dims),
    ]
    for m in methods:
        cells = []
        for d in dims:
            rows = select(all_rows[m], d, range(1, 25), instances)
            cells.append(f"{sum(r['cpu_seconds'] for r in rows):.1f}" if rows else "—")
        lines.append(f"| {label(m)} | " + " | ".join(cells) + " |")
    lines.append("")
    text = "\n".join(lines)
    (out / f"report_{multiplier:g}.md").write_text(text)
    return text


def run_cocopp(out: Path, methods: list[str]) -> Path | None:
    """COCO's own runtime-ECDF figures (``cocopp``, PNG) from the data ``--coco-data`` logged.

    cocopp looks up its online archive of reference algorithms first; offline it
    warns and goes on. Only the runtime distributions are drawn (``--rld-only``).
    """
    import warnings

    import cocopp

    folders = [str(out / "exdata" / m) for m in methods if (out / "exdata" / m).is_dir()]
    if not folders:
        print("no COCO data: run with --coco-data first", file=sys.stderr)
        return None
    target = out / "cocopp"
    cocopp.genericsettings.figure_file_formats = ["png"]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        cocopp.main(["-o", str(target), "--rld-only", "--no-rld-single-fcts", *folders])
    return target


# ---------------------------------------------------------------- command line


def int_list(text: str) -> list[int]:
    """'1-5,8,10-12' -> [1, 2, 3, 4, 5, 8, 10, 11, 12]."""
    values: list[int] = []
    for part in text.split(","):
        if "-" in part:
            lo, hi = part.split("-")
            values += range(int(lo), int(hi) + 1)
        elif part:
            values.append(int(part))
    return values


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument(
        "--methods",
        default=",".join(METHODS),
        help=f"comma-separated, of: {', '.join(ALL_METHODS)}",
    )
    ap.add_argument("--dims", default="2,3,5,10,20")
    ap.add_argument("--functions", default="1-24")
    ap.add_argument("--instances", default="1-3")
    ap.add_argument(
        "--budget-multiplier",
        type=float,
        default=1000.0,
        help="budget = multiplier·d evaluations (default 1000)",
    )
    ap.add_argument("--seed", type=int, default=0, help="base of every problem's seed")
    ap.add_argument("--jobs", type=int, default=1, help="worker processes (default 1)")
    ap.add_argument(
        "--quick",
        action="store_true",
        help="d = 2, 5, instance 1, budget 100·d: a smoke run of a few seconds",
    )
    ap.add_argument(
        "--report-only",
        action="store_true",
        help="rebuild figures and report from the raw files, run nothing",
    )
    ap.add_argument("--no-figures", action="store_true", help="tables only (for sweeps)")
    ap.add_argument(
        "--coco-data",
        action="store_true",
        help="also log with COCO's bbob observer, for cocopp (under OUT/exdata)",
    )
    ap.add_argument(
        "--cocopp",
        action="store_true",
        help="draw COCO's own ECDF figures from OUT/exdata with cocopp (OUT/cocopp)",
    )
    ap.add_argument("--out", type=Path, default=DEFAULT_OUT)
    args = ap.parse_args(argv)
    if args.coco_data and args.jobs > 1:
        ap.error("--coco-data logs from one process: use --jobs 1")
    if args.quick:
        args.dims, args.instances, args.budget_multiplier = "2,5", "1", 100.0
        if args.out == DEFAULT_OUT:  # keep smoke runs out of the committed results
            args.out = DEFAULT_OUT / "quick"
    methods = [m for m in args.methods.split(",") if m]
    unknown = [m for m in methods if m not in ALL_METHODS]
    if unknown:
        ap.error(f"unknown method(s) {unknown}; known: {list(ALL_METHODS)}")
    dims, functions, instances = (
        int_list(args.dims),
        int_list(args.functions),
        int_list(args.instances),
    )
    args.out.mkdir(parents=True, exist_ok=True)
    if not args.report_only:
        t0 = time.perf_counter()
        run_all(
            methods,
            functions,
            dims,
            instances,
            args.budget_multiplier,
            args.seed,
            args.jobs,
            args.out,
            args.coco_data,
        )
        print(f"total wall time {time.perf_counter() - t0:.1f} s", flush=True)
    shown = [m for m in ALL_METHODS if m in METHODS or m in methods]
    text = report(
        args.out, shown, dims, instances, args.budget_multiplier, figures=not args.no_figures
    )
    print(text)
    if args.cocopp:
        run_cocopp(args.out, methods)
    return 0


if __name__ == "__main__":
    sys.exit(main())
