"""rlpf.optimize on a real Dask cluster: distributed.LocalCluster and Client.get_executor()."""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from typing import Any

import numpy as np
import pytest
from distributed import Client, LocalCluster

import rlpf
from rlpf.problems import PAPER_2D_BOUNDS, paper_2d


@pytest.fixture(scope="module")
def client() -> Any:
    # two worker processes, as on two machines; the trials are pickled to them
    with (
        LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
        ) as cluster,
        Client(cluster) as c,
    ):
        yield c


def test_ordered_run_on_dask_is_the_same_run_as_on_threads(client: Any) -> None:
    ex = client.get_executor()
    dask = rlpf.optimize(
        paper_2d, PAPER_2D_BOUNDS, 120, executor=ex, n_workers=2, ordered=True, seed=0, n_explore=40
    )
    with ThreadPoolExecutor(2) as pool:
        local = rlpf.optimize(
            paper_2d,
            PAPER_2D_BOUNDS,
            120,
            executor=pool,
            n_workers=2,
            ordered=True,
            seed=0,
            n_explore=40,
        )
    assert dask.nfev == 120
    assert dask.optimizer.to_bytes() == local.optimizer.to_bytes()


def test_as_completed_on_dask(client: Any) -> None:
    ex = client.get_executor()
    res = rlpf.optimize(
        paper_2d,
        PAPER_2D_BOUNDS,
        300,
        executor=ex,
        n_workers=4,
        seed=1,
        n_explore=100,
        target=999.0,
    )
    opt = res.optimizer
    assert res.success and res.best_reward >= 999.0
    assert opt.told == res.nfev <= 300
    # every told pair is <theta, f(theta)>, whichever worker ran it
    np.testing.assert_array_equal(opt.rewards, [paper_2d(t) for t in opt.thetas])
