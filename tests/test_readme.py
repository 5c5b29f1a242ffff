"""The README's Python example runs and prints what it says."""

from __future__ import annotations

import contextlib
import io
import re
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

README = Path(__file__).resolve().parents[1] / "README.md"
CACHE = README.parent / ".mypy_cache"


def _python_blocks() -> list[str]:
    return re.findall(r"```python\n(.*?)```", README.read_text(encoding="utf-8"), re.S)


def test_readme_example_finds_an_optimal_policy() -> None:
    blocks = _python_blocks()
    assert blocks, "the README has no Python example"
    namespace: dict[str, object] = {}
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(blocks[0], str(README), "exec"), namespace)
    theta, reward = namespace["opt"].best  # type: ignore[attr-defined]
    assert reward > 999.0
    assert abs(abs(theta[0]) - 25.0) < 1.0
    assert len(namespace["opt"]) == 2000  # type: ignore[arg-type]
    assert out.getvalue().strip()


def test_readme_commands_match_ci() -> None:
    ci = (README.parent / ".ci" / "run").read_text(encoding="utf-8")
    commands = re.findall(r"```sh\n#[^\n]*\n(.*?)\n```", README.read_text(encoding="utf-8"), re.S)
    assert len(commands) == 2
    assert commands[1] in ci, "CI must run the README's test command"


def test_readme_modes_example_finds_the_four_optima() -> None:
    block = next(b for b in _python_blocks() if "opt.modes(" in b)
    namespace: dict[str, object] = {}
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(block, str(README), "exec"), namespace)
    printed = out.getvalue().strip().splitlines()
    # The example shows its own output in comments: the run prints exactly that.
    shown = [line[2:] for line in block.splitlines() if line.startswith("# [")]
    assert printed == shown


def test_readme_first_example_type_checks(tmp_path: Path) -> None:
    """``theta, reward = opt.best`` passes mypy --strict with the stub as shipped."""
    script = tmp_path / "first.py"
    script.write_text(_python_blocks()[0], encoding="utf-8")
    done = subprocess.run(
        [sys.executable, "-m", "mypy", "--strict", "--cache-dir", str(CACHE), str(script)],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert done.returncode == 0, done.stdout + done.stderr


def test_readme_wheel_commands_are_what_ci_runs() -> None:
    text = README.read_text(encoding="utf-8")
    section = text[text.index("## A wheel, for machines without Rust") :]
    block = re.search(r"```sh\n(.*?)\n```", section, re.S)
    assert block is not None
    build, install = (line.split("  #")[0].strip() for line in block.group(1).splitlines())
    ci = (README.parent / ".ci" / "run").read_text(encoding="utf-8")
    assert build.split("&&")[-1].strip() in ci  # maturin build --release --out dist
    assert "cp39-abi3" in install and "dist/rlpf-*-cp39-abi3-*.whl" in ci


def run_block(marker: str) -> tuple[dict[str, Any], list[str]]:
    """Run the README's Python block that contains ``marker``, as a script; return its globals
    and printed lines."""
    block = next(b for b in _python_blocks() if marker in b)
    namespace: dict[str, Any] = {"__name__": "__main__"}
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(block, str(README), "exec"), namespace)
    return namespace, out.getvalue().strip().splitlines()


def test_readme_stop_rules(monkeypatch: pytest.MonkeyPatch) -> None:
    ns, printed = run_block("callbacks=[watch]")
    res = ns["res"]
    assert printed[0] == "True target=0.0001 reached after 181 trials"
    assert res.success and res.fun < 1e-4 and res.nfev == 181


def test_readme_search_space(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    ns, printed = run_block("from rlpf.space import")
    assert printed == ["4 tanh 0.001 0.2"]
    restored = ns["Optimizer"].load("search.rlpf")
    assert restored.to_bytes() == ns["opt"].to_bytes()


def test_readme_dask(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    ns, printed = run_block("LocalCluster")
    assert ns["res"].nfev == 400 and ns["res"].best_reward > 999.0


def test_readme_optuna() -> None:
    ns, printed = run_block("RLPFSampler(seed=0), direction")
    assert printed == ["4 tanh"]


def test_readme_plots(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    ns, _ = run_block("rlpf.plot.save_all")
    assert sorted(p.name for p in (tmp_path / "plots").iterdir()) == [
        "explorations.png",
        "particles.png",
        "rewards.png",
        "scales.png",
    ]
    assert len(ns["ax"].texts) == 4  # four modes ranked


def test_readme_vector_episodes() -> None:
    ns, printed = run_block("vectorized=True, seed=0)")
    assert printed == ["96 99.0"]
    assert ns["ret"].vector is True


def test_readme_lineage_search() -> None:
    ns, printed = run_block('search="lineages"')
    assert printed == ["True True"]
    assert ns["opt"].best[1] < 1e-8
