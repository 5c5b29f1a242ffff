"""Ray Tune with OptunaSearch(sampler=RLPFSampler()): the README's Tuner on a local Ray."""

from __future__ import annotations

import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import optuna
import pytest
import ray

from rlpf.optuna import RLPFSampler

sys.path.insert(0, str(Path(__file__).parent))
from test_readme import run_block  # noqa: E402


@pytest.fixture(scope="module")
def ray_local() -> Iterator[Any]:
    started = not ray.is_initialized()
    if started:
        ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield ray
    if started:
        ray.shutdown()


def test_tuner_with_optuna_search_and_rlpf_sampler(
    ray_local: Any, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    ns, printed = run_block("OptunaSearch(")  # its trainable goes to the workers by value
    results = ns["results"]
    assert len(results) == 16 and not results.errors
    losses = sorted((results[i].metrics or {})["loss"] for i in range(len(results)))
    study: Any = ns["search"]._ot_study  # the Optuna study OptunaSearch asks and tells
    trials = study.get_trials(states=(optuna.trial.TrialState.COMPLETE,))
    assert sorted(t.value for t in trials) == losses
    # the first two run together before any result is known (independent samples); every
    # later trial was sampled by RLPF, and every completed trial was told to it
    used = study.sampler
    assert isinstance(used, RLPFSampler)
    assert sum("rlpf:theta" in t.system_attrs for t in trials) >= 14
    told = set(used.told_trials)
    assert len(told) >= 15 and told <= {t.number for t in trials}
    assert used.optimizer is not None and len(used.optimizer) == len(told)
    best = min(trials, key=lambda t: t.value)
    assert printed[-1] == str(results.get_best_result(metric="loss", mode="min").config)
    assert best.value == losses[0]
