"""Batch calls release the GIL: other Python threads run while they work."""

from __future__ import annotations

import threading
import time

import numpy as np

import rlpf


def test_batch_ask_releases_the_gil() -> None:
    opt = rlpf.RLPF([[-1.0, 1.0]] * 4, seed=0, n_explore=0)
    opt.tell(np.zeros((8, 4)), np.arange(8.0))
    window: dict[str, float] = {}

    def worker() -> None:
        window["before"] = time.perf_counter()
        opt.ask(2_000_000)
        window["after"] = time.perf_counter()

    thread = threading.Thread(target=worker)
    stamps: list[float] = []
    thread.start()
    while thread.is_alive():
        stamps.append(time.perf_counter())
    thread.join()
    before, after = window["before"], window["after"]
    margin = 0.1 * (after - before)
    # Had the call held the GIL, this thread could not have run inside its middle.
    inside = [t for t in stamps if before + margin < t < after - margin]
    assert inside, f"no progress during a {after - before:.3f} s batch ask"
