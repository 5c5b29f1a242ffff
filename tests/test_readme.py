"""The README's Python example runs and prints what it says."""

from __future__ import annotations

import contextlib
import io
import re
import subprocess
import sys
from pathlib import Path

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
