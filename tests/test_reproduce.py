"""``rlpf reproduce --quick`` end to end: figures, Markdown and JSON reports, honest verdicts."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from rlpf.__main__ import main
from rlpf.experiments.reproduce import FULL, QUICK

FIGURES = ["figure1.png", "figure2.png", "figure3.png", "figure4.png"]
PNG = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, str]:
    """One ``python -m rlpf reproduce --quick`` into a fresh directory, as a newcomer runs it."""
    out = tmp_path_factory.mktemp("reproduce") / "out"
    done = subprocess.run(
        [sys.executable, "-m", "rlpf", "reproduce", "--quick", "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert done.returncode == 0, done.stderr
    return out, done.stdout + done.stderr


def test_writes_the_four_figures_and_both_reports(quick_run: tuple[Path, str]) -> None:
    out, _ = quick_run
    for name in FIGURES:
        data = (out / name).read_bytes()
        assert data.startswith(PNG) and len(data) > 10_000
    assert (out / "report.md").is_file() and (out / "report.json").is_file()


def test_markdown_has_the_table_the_open_choices_and_the_sweep(quick_run: tuple[Path, str]) -> None:
    out, _ = quick_run
    md = (out / "report.md").read_text(encoding="utf-8")
    assert "| experiment | metric | paper | rlpf (mean ± std) | criterion | claim holds |" in md
    for experiment in ("Figure 1", "Figure 2, θ ∈ [0, 5]", "Figure 2, θ ∈ [0, 10]", "Figure 3"):
        assert f"| {experiment}" in md
    assert "| Figure 4, PoWER" in md and "| GRS on eq. (2)" in md
    assert "## Choices the paper leaves open" in md
    for topic in ("1-D domain", "2-D bounds", "ε0, λ, g and P_explore", "`eps0=", "`decay="):
        assert topic in md
    assert "## Sensitivity" in md and "| defaults |" in md and "| PoWER σ0 |" in md
    for name in FIGURES:
        assert f"]({name})" in md


def test_json_holds_every_number_and_computed_verdicts(quick_run: tuple[Path, str]) -> None:
    out, _ = quick_run
    data = json.loads((out / "report.json").read_text(encoding="utf-8"))
    assert data["config"]["quick"] is True and data["config"]["runs"] == QUICK.runs
    claims = data["claims"]
    assert claims and all(c["holds"] in (True, False, None) for c in claims)
    assert {"experiment", "metric", "paper", "measured", "criterion", "holds"} <= set(claims[0])
    # Counts are over at least 20 seeds, even in quick mode.
    for key in ("figure3", "figure4", "grs"):
        assert data[key]["alternatives"]["n"] >= 20
        assert len(data[key]["above_threshold"]["values"]) >= 20
    assert len(data["figure4"]["initial_policies"]) == 25
    assert set(data["figure2"]) == {"[0, 5]", "[0, 10]"}
    assert data["sensitivity"]["rlpf"][0]["name"] == "defaults"
    # The verdict of the 2-D count follows its number.
    row = next(c for c in claims if c["experiment"] == "Figure 3, RLPF" and "above" in c["metric"])
    assert row["holds"] == (data["figure3"]["above_threshold"]["mean"] >= 900)


def test_prints_a_summary(quick_run: tuple[Path, str]) -> None:
    _, output = quick_run
    assert "checked claims of the paper hold" in output
    assert "report.md" in output


def test_full_run_uses_the_papers_sizes() -> None:
    assert FULL.runs == 50  # Figure 2: 50 runs
    assert FULL.sweep_seeds >= 20
    assert FULL.with_runs(30).runs == 30 and FULL.with_runs(5).sweep_seeds == 5


@pytest.mark.parametrize("args", [["--runs", "1"], ["--runs", "x"], ["--seed", "-1"]])
def test_bad_arguments_are_refused(args: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as info:
        main(["reproduce", *args])
    assert info.value.code == 2
    assert "must be an integer" in capsys.readouterr().err


def test_demo_is_still_there(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["demo", "--trials", "500"]) == 0
    assert "best policy theta" in capsys.readouterr().out
