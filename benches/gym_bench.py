"""RLPF against CMA-ES and random search on Gymnasium classic control, at equal episode budgets.

    python benches/gym_bench.py [--seeds 10] [--jobs 2] [--envs CartPole-v1,...]
                                [--json gym_bench.json] [--markdown gym_bench.md] [--quick]
    python benches/gym_bench.py --throughput [--markdown gym_throughput.md]

``--throughput`` measures instead the episodes per second of
``EpisodeReturn`` one episode after another (``vector=False``), in lockstep
(``vector=True``) and on ``gymnasium.vector.SyncVectorEnv``
(``vector="gymnasium"``), for one θ at a time and for batches of 16 rows,
with each environment's policy and ``repeats`` and θ uniform in its box.

Each method searches the parameters θ of the same policy (:mod:`rlpf.rl`)
in the same box ``[−scale, scale]^d``, on the same reward: R(θ) is the mean
return of ``repeats`` episodes, fresh ones for every θ (``seeds="per_theta"``,
so R is noisy as in ordinary RL, yet a function of θ and the run's seed).
Every method gets the same budget of episodes; for each (env, method, seed):

- episodes to target: episodes spent up to and including the first trial
  whose mean return reaches the target (CartPole-v1 500, Pendulum-v1 −200,
  MountainCarContinuous-v0 90, Acrobot-v1 −100); unreached runs count as
  "not reached" (the median is reported only if at least half reach it);
- final return: the best trial's θ, re-evaluated on 10 held-out episodes
  (seeds never used in training), mean return.

Methods:

- rlpf: :class:`rlpf.RLPF`, the library defaults except the options listed
  per environment in ``ENVS`` (a short initial phase for the MLP);
- rlpf-diagonal, rlpf-particles, rlpf-paper: the same with
  ``covariance="diagonal"`` (sep-CMA-ES lineages), with the particle search,
  and with the paper's configuration (``SEARCH``);
- cmaes: ``cmaes.CMA`` (default population), mean at the centre of the box,
  σ0 = scale/3, the same bounds; minimises −R; a last partial generation is
  evaluated but not told;
- cmaes-sep: the same with ``cmaes.SepCMA``, the separable (diagonal) CMA-ES
  of Ros & Hansen 2008, the peer of rlpf-diagonal;
- cmaes-founder: ``cmaes.CMA`` started from the best of λ0 = 4 + ⌊3 ln d⌋
  uniform draws (which count) with σ0 a fifth of the width: what the start
  at the centre is worth to CMA-ES;
- random: θ uniform in the box.

The table of medians over seeds is printed, and written as Markdown and JSON,
each median with its 95% percentile-bootstrap interval (10,000 resamples of
the seeds): two methods whose intervals overlap widely are not told apart by
that many seeds.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass, field
from typing import Any

import cmaes
import numpy as np

import rlpf
import rlpf.rl

HELD_OUT_SEED = 1_000_000
HELD_OUT_EPISODES = 10
METHODS = (
    "rlpf",
    "rlpf-diagonal",
    "rlpf-particles",
    "rlpf-paper",
    "cmaes",
    "cmaes-sep",
    "cmaes-founder",
    "random",
)


@dataclass(frozen=True)
class EnvConfig:
    env: str
    target: float
    budget: int  # episodes per run
    repeats: int  # episodes per trial
    hidden: tuple[int, ...] = ()
    squash: str = "clip"
    scale: float = 1.0
    rlpf_options: dict[str, Any] = field(default_factory=dict)


# "rlpf" runs the library's defaults (the lineage search); "rlpf-diagonal" the
# lineages with a diagonal covariance (sep-CMA-ES); "rlpf-particles" the
# particle search with its defaults (the library's defaults before the lineages);
# "rlpf-paper" the paper's algorithm: the global noise schedule
# ε_n = ε0·λ^(n−L−1) (ε0 = 5% of the width, λ = 0.999) and no sharing.
# Pendulum-v1 needs a swing-up, which no linear policy does: an MLP with 8
# tanh units, and an initial phase of L = 50 for every rlpf method.
DEFAULTS: dict[str, Any] = {}
PAPER = {"noise_scale": "global", "sharing": False}
SEARCH = {
    "rlpf": {},
    "rlpf-diagonal": {"covariance": "diagonal"},
    "rlpf-particles": {"search": "particles"},
    "rlpf-paper": PAPER,
}
ENVS: dict[str, EnvConfig] = {
    c.env: c
    for c in [
        EnvConfig("CartPole-v1", 500.0, budget=600, repeats=3, rlpf_options=DEFAULTS),
        EnvConfig("Acrobot-v1", -100.0, budget=600, repeats=3, rlpf_options=DEFAULTS),
        EnvConfig("MountainCarContinuous-v0", 90.0, budget=600, repeats=3, rlpf_options=DEFAULTS),
        EnvConfig(
            "Pendulum-v1",
            -200.0,
            budget=3000,
            repeats=3,
            hidden=(8,),
            squash="tanh",
            scale=3.0,
            rlpf_options={"n_explore": 50},
        ),
    ]
}


def run_one(config: EnvConfig, method: str, seed: int) -> dict[str, Any]:
    """One run: returns per-trial mean returns and the held-out return of the best θ."""
    policy = rlpf.rl.Policy.for_env(config.env, hidden=config.hidden, squash=config.squash)
    reward = rlpf.rl.EpisodeReturn(
        config.env, policy, repeats=config.repeats, seed=seed, seeds="per_theta"
    )
    bounds = policy.bounds(config.scale)
    n_trials = config.budget // config.repeats
    returns: list[float] = []
    best_theta: np.ndarray | None = None
    best = -np.inf
    t0 = time.perf_counter()
    opt_time = 0.0

    def record(theta: np.ndarray, r: float) -> None:
        nonlocal best, best_theta
        returns.append(r)
        if r > best:
            best, best_theta = r, theta.copy()

    if method in SEARCH:
        options = {**config.rlpf_options, **SEARCH[method]}
        opt = rlpf.RLPF(bounds, seed=seed, **options)
        for _ in range(n_trials):
            t = time.perf_counter()
            theta = opt.ask()
            opt_time += time.perf_counter() - t
            r = reward(theta)
            t = time.perf_counter()
            opt.tell(theta, r)
            opt_time += time.perf_counter() - t
            record(theta, r)
    elif method in ("cmaes", "cmaes-sep", "cmaes-founder"):
        es_class = cmaes.SepCMA if method == "cmaes-sep" else cmaes.CMA
        mean, sigma = bounds.mean(axis=1), config.scale / 3.0
        if method == "cmaes-founder":
            rng = np.random.default_rng(seed)
            founders = rng.uniform(
                bounds[:, 0], bounds[:, 1], (4 + int(3 * np.log(len(bounds))), len(bounds))
            )
            for theta in founders:
                record(theta, reward(theta))
            mean = founders[int(np.argmax(returns))]
            sigma = 0.2 * float(bounds[0, 1] - bounds[0, 0])
        es = es_class(mean=mean, sigma=sigma, bounds=bounds, seed=seed)
        while len(returns) < n_trials:
            solutions = []
            for _ in range(es.population_size):
                if len(returns) >= n_trials:
                    break
                t = time.perf_counter()
                theta = es.ask()
                opt_time += time.perf_counter() - t
                r = reward(theta)
                record(theta, r)
                solutions.append((theta, -r))
            if len(solutions) == es.population_size:
                t = time.perf_counter()
                es.tell(solutions)
                opt_time += time.perf_counter() - t
    elif method == "random":
        rng = np.random.default_rng(seed)
        for _ in range(n_trials):
            theta = rng.uniform(bounds[:, 0], bounds[:, 1])
            record(theta, reward(theta))
    else:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    wall = time.perf_counter() - t0

    assert best_theta is not None
    held_out = rlpf.rl.EpisodeReturn(
        config.env, policy, repeats=HELD_OUT_EPISODES, seed=HELD_OUT_SEED
    )(best_theta)
    reached = next((i for i, r in enumerate(returns) if r >= config.target), None)
    return {
        "env": config.env,
        "method": method,
        "seed": seed,
        "episodes": n_trials * config.repeats,
        "final_return": held_out,
        "best_training_return": best,
        "episodes_to_target": None if reached is None else (reached + 1) * config.repeats,
        "wall_s": wall,
        "optimizer_s": opt_time,
    }


def _median_or_none(values: list[int | None]) -> float | None:
    """Median counting unreached runs as +inf; None when at least half never reach."""
    keyed = sorted(np.inf if v is None else float(v) for v in values)
    m = statistics.median(keyed)
    return None if not np.isfinite(m) else float(m)


# A percentile bootstrap of each median: how far it can move with other
# seeds, so that two methods' medians are compared with their spread.
BOOTSTRAP_RESAMPLES = 10_000


def median_ci(values: list[float | None], level: float = 0.95) -> tuple[float, float]:
    """The percentile-bootstrap interval of the median (a fixed resampling seed).

    ``None`` (an unreached target) counts as +inf, as in the median itself, so
    an interval whose end is inf says at least half the resampled runs never
    reach. The ends are order statistics of the resampled medians, never
    interpolated, so an infinite one stays infinite.
    """
    x = np.array([np.inf if v is None else float(v) for v in values])
    rng = np.random.default_rng(0)
    medians = np.sort(np.median(x[rng.integers(0, len(x), (BOOTSTRAP_RESAMPLES, len(x)))], axis=1))
    tail = (1.0 - level) / 2.0
    lo = medians[int(np.floor(tail * (BOOTSTRAP_RESAMPLES - 1)))]
    hi = medians[int(np.ceil((1.0 - tail) * (BOOTSTRAP_RESAMPLES - 1)))]
    return float(lo), float(hi)


def summarise(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    out = []
    for env in dict.fromkeys(r["env"] for r in rows):
        for method in METHODS:
            runs = [r for r in rows if r["env"] == env and r["method"] == method]
            if not runs:
                continue
            finals = [r["final_return"] for r in runs]
            hits = [r["episodes_to_target"] for r in runs]
            out.append(
                {
                    "env": env,
                    "method": method,
                    "seeds": len(runs),
                    "budget": runs[0]["episodes"],
                    "median_final_return": float(statistics.median(finals)),
                    "iqr_final_return": [float(q) for q in np.percentile(finals, [25, 75])],
                    "ci_final_return": list(median_ci(finals)),
                    "reached": sum(h is not None for h in hits),
                    "median_episodes_to_target": _median_or_none(hits),
                    # JSON has no inf: an end never reached is null.
                    "ci_episodes_to_target": [
                        float(v) if np.isfinite(v) else None for v in median_ci(hits)
                    ],
                    "median_wall_s": float(statistics.median(r["wall_s"] for r in runs)),
                    "median_optimizer_s": float(statistics.median(r["optimizer_s"] for r in runs)),
                }
            )
    return out


def markdown(summary: list[dict[str, Any]]) -> str:
    lines = [
        "| environment (target) | policy, d | episodes | method | median final return "
        "[IQR] (95% CI) | reached target | median episodes to target (95% CI) |",
        "|---|---|---|---|---|---|---|",
    ]
    for s in summary:
        cfg = ENVS[s["env"]]
        policy = rlpf.rl.Policy.for_env(cfg.env, hidden=cfg.hidden, squash=cfg.squash)
        kind = "linear" if not cfg.hidden else f"MLP {cfg.hidden}"
        lo, hi = s["iqr_final_return"]
        ci_lo, ci_hi = s["ci_final_return"]
        hit = s["median_episodes_to_target"]
        hit_lo, hit_hi = (_episodes(v) for v in s["ci_episodes_to_target"])
        lines.append(
            f"| {s['env']} ({cfg.target:g}) | {kind}, {policy.dim} | {s['budget']} | "
            f"{s['method']} | {s['median_final_return']:.1f} [{lo:.1f}, {hi:.1f}] "
            f"({ci_lo:.1f}, {ci_hi:.1f}) | {s['reached']}/{s['seeds']} | "
            f"{_episodes(hit)} ({hit_lo}, {hit_hi}) |"
        )
    return "\n".join(lines)


def _episodes(value: float | None) -> str:
    """A median number of episodes, or "not reached" (None or inf)."""
    return "not reached" if value is None or not np.isfinite(value) else f"{value:.0f}"


def _commit() -> str | None:
    try:
        import subprocess

        here = os.path.dirname(os.path.abspath(__file__))
        out = subprocess.run(
            ["git", "-C", here, "rev-parse", "--short", "HEAD"], capture_output=True, text=True
        )
        return out.stdout.strip() or None
    except OSError:
        return None


def throughput(configs: list[EnvConfig], rounds: int = 3, rows: int = 32) -> str:
    """Episodes per second of each vector mode, as a Markdown table (median of ``rounds``)."""
    lines = [
        "| environment | policy, d | θ per call | sequential | lockstep (`vector=True`) "
        '| `vector="gymnasium"` | lockstep / sequential |',
        "|---|---|---|---|---|---|---|",
    ]
    for c in configs:
        policy = rlpf.rl.Policy.for_env(c.env, hidden=c.hidden, squash=c.squash)
        thetas = np.random.default_rng(0).uniform(-c.scale, c.scale, (rows, policy.dim))
        kind = f"MLP {c.hidden}, {policy.dim}" if c.hidden else f"linear, {policy.dim}"
        for k in (1, 16):
            rates = {}
            for mode in (False, True, "gymnasium"):
                ret = rlpf.rl.EpisodeReturn(
                    c.env, policy, repeats=c.repeats, seeds="per_theta", vector=mode
                )
                ret(thetas[:k] if mode else thetas[0])  # make the environments first
                times = []
                for _ in range(rounds):
                    t0 = time.perf_counter()
                    if mode:
                        for i in range(0, rows, k):
                            ret(thetas[i : i + k])
                    else:
                        for t in thetas:
                            ret(t)
                    times.append(time.perf_counter() - t0)
                rates[mode] = rows * c.repeats / statistics.median(times)
                ret.close()
            lines.append(
                f"| {c.env} | {kind} | {k} | {rates[False]:.0f} | {rates[True]:.0f} "
                f"| {rates['gymnasium']:.0f} | {rates[True] / rates[False]:.2f}× |"
            )
            print(lines[-1], file=sys.stderr)
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--jobs", type=int, default=min(2, os.cpu_count() or 1))
    parser.add_argument("--envs", default=",".join(ENVS))
    parser.add_argument("--methods", default=",".join(METHODS))
    parser.add_argument("--quick", action="store_true", help="a tenth of each budget, 2 seeds")
    parser.add_argument("--json", default="gym_bench.json")
    parser.add_argument("--markdown", default=None, help="default gym_bench.md (gym_throughput.md)")
    parser.add_argument(
        "--throughput", action="store_true", help="episodes per second of the vector modes"
    )
    args = parser.parse_args(argv)

    configs = [ENVS[e] for e in args.envs.split(",")]
    if args.throughput:
        table = throughput(configs)
        with open(args.markdown or "gym_throughput.md", "w") as f:
            f.write(table)
        print(table)
        return 0
    args.markdown = args.markdown or "gym_bench.md"
    seeds = 2 if args.quick else args.seeds
    if args.quick:
        configs = [
            EnvConfig(**{**asdict(c), "budget": max(c.repeats * 10, c.budget // 10)})
            for c in configs
        ]
    methods = args.methods.split(",")
    jobs = [(c, m, s) for c in configs for m in methods for s in range(seeds)]
    # The other runs of an earlier full run are kept (same configs and seeds:
    # the same numbers), so one method or one environment can be rerun alone.
    kept: list[dict[str, Any]] = []
    if not args.quick and os.path.exists(args.json):
        with open(args.json) as f:
            earlier = json.load(f)["runs"]
        envs = {c.env for c in configs}
        kept = [r for r in earlier if not (r["method"] in methods and r["env"] in envs)]
    # the slowest first, so the pool does not end on one long run
    jobs.sort(key=lambda j: -j[0].budget)
    t0 = time.perf_counter()
    with ProcessPoolExecutor(args.jobs) as pool:
        futures = [pool.submit(run_one, *j) for j in jobs]
        rows = []
        for k, fut in enumerate(futures, 1):
            rows.append(fut.result())
            r = rows[-1]
            print(
                f"[{k}/{len(jobs)}] {r['env']} {r['method']} seed {r['seed']}: final "
                f"{r['final_return']:.1f}, to target {r['episodes_to_target']}, "
                f"{r['wall_s']:.1f}s",
                file=sys.stderr,
            )
    summary = summarise(kept + rows)
    table = markdown(summary)
    print(table)
    meta = {
        "rlpf": rlpf.__version__,
        "rlpf_commit": _commit(),
        "cmaes": cmaes.__version__,
        "python": platform.python_version(),
        "machine": platform.machine(),
        "jobs": args.jobs,
        "wall_s": time.perf_counter() - t0,
        "configs": [asdict(c) for c in configs],
    }
    with open(args.json, "w") as f:
        json.dump({"meta": meta, "summary": summary, "runs": kept + rows}, f, indent=1)
    with open(args.markdown, "w") as f:
        f.write(table + "\n")
    print(f"{meta['wall_s']:.0f} s; wrote {args.json} and {args.markdown}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
