"""Ray Tune with OptunaSearch(sampler=RLPFSampler()): a real Tuner on a local Ray."""

from __future__ import annotations

import math
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import optuna
import pytest
import ray
from ray import tune
from ray.tune.search.optuna import OptunaSearch

from rlpf.optuna import RLPFSampler

ACTS = ["relu", "tanh", "sigmoid"]


def trainable(config: dict[str, Any]) -> dict[str, float]:
    """Minimal (0) at lr = 1e-3, layers = 4, act = "tanh"."""
    loss = (
        (math.log10(config["lr"]) + 3) ** 2
        + (config["layers"] - 4) ** 2 / 4
        + (config["act"] != "tanh")
    )
    return {"loss": loss}


@pytest.fixture(scope="module")
def ray_local() -> Iterator[Any]:
    # Ray's workers cannot import this test module: send its functions by value.
    ray.cloudpickle.register_pickle_by_value(sys.modules[__name__])
    started = not ray.is_initialized()
    if started:
        ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield ray
    if started:
        ray.shutdown()


def test_tuner_with_optuna_search_and_rlpf_sampler(ray_local: Any, tmp_path: Path) -> None:
    sampler = RLPFSampler(seed=0, n_explore=4)
    search = OptunaSearch(metric="loss", mode="min", sampler=sampler)
    tuner = tune.Tuner(
        trainable,
        param_space={
            "lr": tune.loguniform(1e-5, 1e-1),
            "layers": tune.randint(1, 17),  # 1..16
            "act": tune.choice(ACTS),
        },
        tune_config=tune.TuneConfig(search_alg=search, num_samples=16, max_concurrent_trials=2),
        run_config=tune.RunConfig(storage_path=str(tmp_path), verbose=0),
    )
    results = tuner.fit()
    assert len(results) == 16 and not results.errors
    losses = sorted((results[i].metrics or {})["loss"] for i in range(len(results)))
    study: Any = search._ot_study  # the Optuna study OptunaSearch asks and tells
    trials = study.get_trials(states=(optuna.trial.TrialState.COMPLETE,))
    assert len(trials) == 16
    assert sorted(t.value for t in trials) == losses
    # the first two run together before any result is known (independent samples); every
    # later trial was sampled by RLPF, and every completed trial was told to it
    used = study.sampler
    assert isinstance(used, RLPFSampler)
    assert sum("rlpf:theta" in t.system_attrs for t in trials) >= 14
    told = set(used.told_trials)
    assert len(told) >= 15 and told <= {t.number for t in trials}
    assert used.optimizer is not None and len(used.optimizer) == len(told)
