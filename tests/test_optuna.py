"""rlpf.optuna.RLPFSampler against real Optuna: search spaces, directions, FAIL and PRUNED
trials, two processes on one SQLite study, pickling, Optuna's matplotlib plots."""

from __future__ import annotations

import json
import math
import pickle
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import optuna
import pytest

from rlpf.optuna import RLPFSampler

optuna.logging.set_verbosity(optuna.logging.WARNING)
ACTS = ["relu", "tanh", "sigmoid", "gelu"]


def objective(trial: Any) -> float:
    """Minimal (0) at lr = 1e-3, layers = 4, act = "tanh", x = 0.3, s = 0.7."""
    lr = trial.suggest_float("lr", 1e-5, 1e-1, log=True)
    layers = trial.suggest_int("layers", 1, 16)
    act = trial.suggest_categorical("act", ACTS)
    x = trial.suggest_float("x", -1.0, 1.0)
    s = trial.suggest_float("s", 0.0, 1.0, step=0.1)
    even = trial.suggest_int("even", 0, 20, step=2)
    return (
        (math.log10(lr) + 3) ** 2
        + (layers - 4) ** 2 / 4
        + (act != "tanh")
        + (x - 0.3) ** 2
        + (s - 0.7) ** 2
        + (even - 12) ** 2 / 16
    )


def _relative_thetas(study: Any) -> list[Any]:
    return [t.system_attrs.get("rlpf:theta") for t in study.trials]


@pytest.mark.parametrize("seed", range(3))
def test_mixed_search_space(seed: int) -> None:
    sampler = RLPFSampler(seed=seed)
    study = optuna.create_study(sampler=sampler)
    study.optimize(objective, n_trials=400)
    # every trial after the first is sampled relatively, at a point of the box kept in the trial
    thetas = _relative_thetas(study)
    assert thetas[0] is None and all(t is not None for t in thetas[1:])
    assert sampler.told_trials == list(range(400))
    best = study.best_params
    assert best["layers"] == 4 and best["act"] == "tanh" and best["even"] == 12
    # over seeds 0-7: 0.011-0.42, where random search on the same budget reached 0.47-1.34
    assert study.best_value < 0.5
    rand = optuna.create_study(sampler=optuna.samplers.RandomSampler(seed=seed))
    rand.optimize(objective, n_trials=400)
    assert study.best_value < rand.best_value


def test_told_exactly_where_asked() -> None:
    sampler = RLPFSampler(seed=0)
    study = optuna.create_study(sampler=sampler)
    study.optimize(objective, n_trials=30)
    opt = sampler.optimizer
    space = sampler.space
    assert opt is not None and space is not None
    assert space.names == ["act", "even", "layers", "lr", "s", "x"]
    for row, number in enumerate(sampler.told_trials):
        trial = study.trials[number]
        np.testing.assert_equal(opt.rewards[row], trial.value)
        if number > 0:
            np.testing.assert_array_equal(
                opt.thetas[row], json.loads(trial.system_attrs["rlpf:theta"])
            )
        else:  # sampled independently: told at the centre of its cells
            assert opt.thetas[row][0] == ACTS.index(trial.params["act"]) + 0.5
            assert opt.thetas[row][1] == trial.params["even"] // 2


def test_direction() -> None:
    """A maximised -f and a minimised f ask the same points and tell the same optimiser."""
    low, high = RLPFSampler(seed=1), RLPFSampler(seed=1)
    down = optuna.create_study(sampler=low, direction="minimize")
    down.optimize(objective, n_trials=60)
    up = optuna.create_study(sampler=high, direction="maximize")
    up.optimize(lambda t: -objective(t), n_trials=60)
    assert [t.params for t in down.trials] == [t.params for t in up.trials]
    assert up.best_value == -down.best_value
    assert high.optimizer is not None and high.optimizer.maximize
    assert low.optimizer is not None and not low.optimizer.maximize


@pytest.mark.parametrize("pruned", ["worst", "last", "skip"])
def test_failed_and_pruned_trials(pruned: str) -> None:
    def flaky(trial: Any) -> float:
        value = objective(trial)
        if trial.number % 5 == 3:
            raise RuntimeError("the simulator crashed")
        if trial.number % 5 == 4:
            trial.report(value + 100.0, step=1)
            raise optuna.TrialPruned()
        return value

    sampler = RLPFSampler(seed=2, pruned=pruned)
    study = optuna.create_study(sampler=sampler)
    study.optimize(flaky, n_trials=50, catch=(RuntimeError,))
    states = {t.number: t.state for t in study.trials}
    assert sum(s == optuna.trial.TrialState.FAIL for s in states.values()) == 10
    told = sampler.told_trials
    opt = sampler.optimizer
    assert opt is not None
    assert not any(states[n] == optuna.trial.TrialState.FAIL for n in told)
    pruned_rows = [i for i, n in enumerate(told) if states[n] == optuna.trial.TrialState.PRUNED]
    complete = [n for n, s in states.items() if s == optuna.trial.TrialState.COMPLETE]
    assert [n for n in told if states[n] == optuna.trial.TrialState.COMPLETE] == complete
    if pruned == "skip":
        assert pruned_rows == []
    else:
        assert len(pruned_rows) == 10
        for i in pruned_rows:
            if pruned == "worst":
                assert opt.rewards[i] == opt.rewards[:i].max()  # the worst cost before it
            else:
                assert opt.rewards[i] == study.trials[told[i]].intermediate_values[1]


WORKER = """
import json, sys, optuna
sys.path.insert(0, {tests!r})
from test_optuna import objective
from rlpf.optuna import RLPFSampler
optuna.logging.set_verbosity(optuna.logging.WARNING)
sampler = RLPFSampler(seed=0)
study = optuna.load_study(study_name="shared", storage={url!r}, sampler=sampler)
mine = []
study.optimize(objective, n_trials=30, callbacks=[lambda s, t: mine.append(t.number)])
opt = sampler.optimizer
print(json.dumps({{"mine": mine, "told": sampler.told_trials, "thetas": opt.thetas.tolist(),
                   "rewards": opt.rewards.tolist()}}))
"""


def test_two_processes_on_one_sqlite_study(tmp_path: Path) -> None:
    url = f"sqlite:///{tmp_path / 'study.db'}"
    optuna.create_study(study_name="shared", storage=url)
    script = WORKER.format(tests=str(Path(__file__).parent), url=url)
    procs = [
        subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True)
        for _ in range(2)
    ]
    outs = [json.loads(p.communicate(timeout=300)[0]) for p in procs]
    assert all(p.returncode == 0 for p in procs)
    study = optuna.load_study(study_name="shared", storage=url)
    trials = {t.number: t for t in study.trials}
    assert len(trials) == 60
    assert sorted(outs[0]["mine"] + outs[1]["mine"]) == list(range(60))
    for out in outs:
        told = out["told"]
        assert len(told) == len(set(told))  # each trial told once
        assert set(out["mine"]) <= set(told)
        others = set(told) - set(out["mine"])
        assert len(others) >= 10, "a worker must learn from the other's trials"
        for number, theta, reward in zip(told, out["thetas"], out["rewards"]):
            assert reward == trials[number].value
            attr = trials[number].system_attrs.get("rlpf:theta")
            if attr is not None:  # the exact point, whichever process asked it
                assert json.loads(attr) == theta
    # the same seed, yet the workers asked different points
    points = [t.system_attrs["rlpf:theta"] for t in study.trials if "rlpf:theta" in t.system_attrs]
    assert len(points) == len(set(points)) >= 50


def test_sampler_pickles_mid_study() -> None:
    sampler = RLPFSampler(seed=3)
    study = optuna.create_study(sampler=sampler)
    study.optimize(objective, n_trials=20)
    clone = pickle.loads(pickle.dumps(sampler))
    assert clone.optimizer is not None and sampler.optimizer is not None
    assert clone.optimizer.to_bytes() == sampler.optimizer.to_bytes()
    assert clone.told_trials == sampler.told_trials


def test_bad_options(raises_named: Any) -> None:
    with raises_named("pruned", "sometimes"):
        RLPFSampler(pruned="sometimes")
    with raises_named("eps0"):
        RLPFSampler(eps0=0.1)
    with raises_named("x0") as info:
        RLPFSampler(x0=[0.5])
    assert "study.enqueue_trial" in str(info.value)
    with raises_named("seed", -1):
        RLPFSampler(seed=-1)
    with raises_named("decay", 0.0):
        RLPFSampler(decay=0.0)
    with pytest.raises(ValueError, match="multi-objective"):
        optuna.create_study(sampler=RLPFSampler(), directions=["minimize", "minimize"]).optimize(
            lambda t: (t.suggest_float("x", 0, 1), 1.0), n_trials=3
        )


@pytest.mark.filterwarnings("ignore::optuna.exceptions.ExperimentalWarning")
def test_optuna_matplotlib_plots(tmp_path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    from optuna.visualization import matplotlib as ovm

    study = optuna.create_study(sampler=RLPFSampler(seed=4))
    study.optimize(objective, n_trials=60)
    for name, draw in [
        ("history", ovm.plot_optimization_history),
        ("slice", lambda s: ovm.plot_slice(s, params=["lr", "layers", "act"])),
        ("importances", ovm.plot_param_importances),
    ]:
        ax = draw(study)
        fig = np.ravel(np.asarray(ax, dtype=object))[0].figure
        path = tmp_path / f"{name}.png"
        fig.savefig(path)
        assert path.stat().st_size > 10_000
        matplotlib.pyplot.close(fig)


def test_enqueued_trials_are_told_at_the_centre_of_their_cells() -> None:
    sampler = RLPFSampler(seed=5)
    study = optuna.create_study(sampler=sampler)
    study.optimize(objective, n_trials=5)
    fixed = {"lr": 1e-3, "layers": 4, "act": "tanh", "x": 0.3, "s": 0.7, "even": 12}
    study.enqueue_trial(fixed)
    study.optimize(objective, n_trials=3)
    enqueued = study.trials[5]
    assert enqueued.params == fixed and "rlpf:theta" not in enqueued.system_attrs
    opt, space = sampler.optimizer, sampler.space
    assert opt is not None and space is not None
    row = sampler.told_trials.index(5)
    theta = opt.thetas[row]
    assert space.decode(theta)["act"] == "tanh" and theta[0] == 1.5  # the middle of option 1
    assert theta[1] == 6.0 and theta[2] == 4.0  # even = 12 is step 6; layers = 4
    assert opt.rewards[row] == enqueued.value


def test_a_shrinking_search_space_rebuilds_and_tells_every_trial_again() -> None:
    def changing(trial: Any) -> float:
        x = trial.suggest_float("x", -1.0, 1.0)
        if trial.number < 10:
            return (x - 0.3) ** 2 + trial.suggest_float("y", 0.0, 1.0)
        return (x - 0.3) ** 2

    sampler = RLPFSampler(seed=6)
    study = optuna.create_study(sampler=sampler)
    study.optimize(changing, n_trials=10)
    opt = sampler.optimizer
    assert opt is not None and opt.dim == 2
    study.optimize(changing, n_trials=30)
    opt = sampler.optimizer
    assert opt is not None and opt.dim == 1  # only x is in every trial now
    assert sampler.told_trials == list(range(40))  # the old trials told again, on x alone
    np.testing.assert_array_equal(opt.thetas[:, 0], [t.params["x"] for t in study.trials])
    assert abs(study.best_params["x"] - 0.3) < 0.05
