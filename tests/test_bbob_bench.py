"""The BBOB harness (benches/bbob.py) on a tiny run: its files, its ECDF, its target bookkeeping."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest


@pytest.fixture(scope="module")
def bbob(load_bench):
    return load_bench("bbob.py", "bbob_bench")


@pytest.fixture(scope="module")
def tiny_run(bbob, tmp_path_factory):
    out = tmp_path_factory.mktemp("bbob")
    methods = "rlpf,rlpf-paper,cmaes-ipop,cmaes-bipop,random"
    argv = [
        "--methods",
        methods,
        "--dims",
        "2",
        "--functions",
        "1,15",
        "--instances",
        "1",
        "--budget-multiplier",
        "100",
        "--out",
        str(out),
    ]
    assert bbob.main(argv) == 0
    return out, methods.split(",")


def test_targets_are_cocos_bbob_default(bbob):
    assert len(bbob.TARGETS) == 51
    assert bbob.TARGETS[0] == pytest.approx(1e2)
    assert bbob.TARGETS[-1] == pytest.approx(1e-8)
    np.testing.assert_allclose(np.diff(np.log10(bbob.TARGETS)), -0.2)


def test_output_files(tiny_run):
    out, methods = tiny_run
    for method in methods:
        doc = json.loads((out / "raw" / f"{method}_100.json").read_text())
        assert doc["method"] == method and len(doc["targets"]) == 51
        assert {(r["function"], r["dim"], r["instance"]) for r in doc["runs"]} == {
            (1, 2, 1),
            (15, 2, 1),
        }
        for r in doc["runs"]:
            assert 1 <= r["evaluations"] <= r["budget"] == 200
            assert len(r["first_hits"]) == 51
            hits = [h for h in r["first_hits"] if h is not None]
            # Harder targets are hit later, never before the easier ones.
            assert hits == sorted(hits) and all(1 <= h <= r["evaluations"] for h in hits)
            assert r["first_hits"][: len(hits)] == hits
            assert r["best_delta_f"] >= 0.0
    for name in ["ecdf_2D.png"] + [f"ecdf_2D_{g}.png" for g in ("separable", "multi")]:
        assert (out / "figures_100" / name).stat().st_size > 10_000
    report = (out / "report_100.md").read_text()
    assert "## d = 2" in report and "Sphere (f1)" in report and "Ratio rlpf defaults" in report


def test_ecdf_is_monotone_in_unit_interval(bbob, tiny_run):
    out, methods = tiny_run
    evals = np.logspace(-1, 3, 200)
    for method in methods:
        rows = list(bbob.load_raw(out, method, 100.0).values())
        y = bbob.ecdf(bbob.runtimes(rows), evals)
        assert np.all(np.diff(y) >= 0.0)
        assert 0.0 <= y[0] and y[-1] <= 1.0
        area = bbob.ecdf_area(bbob.runtimes(rows), 2, 100.0)
        assert 0.0 <= area <= y[-1] <= 1.0


def test_random_search_hits_the_easiest_target_on_the_sphere(bbob):
    row = bbob.run_one("random", 1, 2, 1, 100.0, 0)
    assert row["budget"] == 200
    assert row["first_hits"][0] is not None  # Δf <= 1e2
    assert not math.isinf(row["best_delta_f"])


def test_a_method_stops_at_the_final_target(bbob):
    # CMA-ES reaches 1e-8 on the 2-D sphere well within 1000·d and stops there.
    row = bbob.run_one("cmaes-ipop", 1, 2, 1, 1000.0, 0)
    assert row["first_hits"][-1] is not None
    assert row["evaluations"] == row["first_hits"][-1] < row["budget"]
    assert row["best_delta_f"] <= 1e-8
