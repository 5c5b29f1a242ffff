"""The README's Python example runs and prints what it says."""

from __future__ import annotations

import contextlib
import io
import re
from pathlib import Path

README = Path(__file__).resolve().parents[1] / "README.md"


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
