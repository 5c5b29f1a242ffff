"""Every Python code block of the documentation site runs, as a user would run it.

The site's pages are README sections and docstrings (see ``docs/_source.py``): the blocks
are collected the way the site build renders them, each is written to its own file and
run in a fresh interpreter with the ``spawn`` start method (worker processes then import
the file, as on macOS, Windows and Linux from Python 3.14). A block may use only the
names it defines, plus the few the text around it says are the reader's own
(``bounds``, a trial function); those get small stand-ins.
"""

from __future__ import annotations

import ast
import builtins
import doctest
import importlib
import inspect
import re
import subprocess
import sys
import types
from pathlib import Path
from typing import Any

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "docs"))
from _source import DOCS, expand_readme, python_blocks, rst_to_markdown  # noqa: E402

# The reader's own objects that examples name without defining: stand-ins, at the top of
# the file so that spawned workers can import them.
_TRIAL = "def {}(theta):\n    return -float(sum((t - 0.3) ** 2 for t in theta))"
STAND_INS = {
    "bounds": "bounds = [(-1.0, 1.0), (-1.0, 1.0)]",
    "f": _TRIAL.format("f"),
    "run_robot": _TRIAL.format("run_robot"),
    "run_on_robot": _TRIAL.format("run_on_robot"),
}


def _api_modules() -> list[str]:
    names = []
    for page in sorted((DOCS / "api").glob("*.md")):
        names += re.findall(r"^::: ([\w.]+)$", page.read_text(encoding="utf-8"), re.M)
    return names


def _docstrings(module: types.ModuleType) -> list[tuple[str, str]]:
    """(qualified name, docstring) of the module and of every public object defined in it."""
    seen: set[int] = set()
    found: list[tuple[str, str]] = []

    def visit(name: str, obj: Any, depth: int) -> None:
        if id(obj) in seen or depth > 2:
            return
        seen.add(id(obj))
        doc = inspect.getdoc(obj) if not isinstance(obj, (int, float, str)) else None
        if doc:
            found.append((name, doc))
        if isinstance(obj, types.ModuleType):
            # What the page shows: the module's __all__, or what it defines itself.
            exported = getattr(obj, "__all__", None)
            for key, value in vars(obj).items():
                own = getattr(value, "__module__", None) == obj.__name__
                if (key in exported) if exported is not None else (own and key[0] != "_"):
                    visit(f"{name}.{key}", value, depth + 1)
        elif isinstance(obj, type):
            for key, value in vars(obj).items():
                if not key.startswith("_"):
                    visit(f"{name}.{key}", value, depth + 1)

    visit(module.__name__, module, 0)
    return found


def _pages() -> dict[str, str]:
    """Every page of the site as Markdown: the Markdown pages, then the docstrings."""
    pages = {
        str(p.relative_to(DOCS)): expand_readme(p.read_text(encoding="utf-8"))
        for p in sorted(DOCS.rglob("*.md"))
    }
    for name in _api_modules():
        for qualname, doc in _docstrings(importlib.import_module(name)):
            pages[qualname] = rst_to_markdown(doc + "\n")
    return pages


def _blocks() -> list[tuple[str, str]]:
    blocks = []
    for page, markdown in _pages().items():
        for i, block in enumerate(python_blocks(markdown)):
            blocks.append((f"{page}#{i + 1}", block))
    return blocks


BLOCKS = _blocks()


def _free_names(code: str) -> set[str]:
    """Names ``code`` reads but never binds (nor imports, nor gets from builtins)."""
    tree = ast.parse(code)
    bound: set[str] = set()
    used: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Name):
            (used if isinstance(node.ctx, ast.Load) else bound).add(node.id)
        elif isinstance(node, (ast.FunctionDef, ast.ClassDef)):
            bound.add(node.name)
        elif isinstance(node, ast.arg):
            bound.add(node.arg)
        elif isinstance(node, (ast.Import, ast.ImportFrom)):
            bound.update((a.asname or a.name).split(".")[0] for a in node.names)
        elif isinstance(node, ast.ExceptHandler) and node.name:
            bound.add(node.name)
    return used - bound - set(dir(builtins)) - {"__name__"}


def test_the_site_has_python_blocks_from_readme_and_docstrings() -> None:
    pages = {name.split("#")[0] for name, _ in BLOCKS}
    assert "guide.md" in pages  # the README's examples
    assert any(p.startswith("rlpf.") for p in pages), pages  # the docstrings' examples
    guarded = [code for _, code in BLOCKS if "ProcessPoolExecutor(" in code]
    assert guarded and all('if __name__ == "__main__":' in code for code in guarded)


@pytest.mark.parametrize(("where", "code"), BLOCKS, ids=[w for w, _ in BLOCKS])
def test_python_block_runs(where: str, code: str, tmp_path: Path) -> None:
    free = _free_names(code)
    unknown = free - set(STAND_INS)
    assert not unknown, f"{where} uses names it never defines: {sorted(unknown)}"
    preamble = "".join(STAND_INS[name] + "\n" for name in sorted(free))
    script = tmp_path / "example.py"
    script.write_text(preamble + "\n" + code, encoding="utf-8")
    runner = (
        "import multiprocessing, runpy\n"
        "multiprocessing.set_start_method('spawn')\n"
        "runpy.run_path('example.py', run_name='__main__')\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", runner],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=600,
        check=False,
    )
    assert done.returncode == 0, f"{where}:\n{code}\n{done.stderr[-3000:]}"


@pytest.mark.parametrize("name", _api_modules())
def test_docstring_examples_run(name: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    module = importlib.import_module(name)
    finder = doctest.DocTestFinder(exclude_empty=True)
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    tests = [t for t in finder.find(module) if t.examples]
    for test in tests:
        runner.run(test)
    assert runner.failures == 0, f"{runner.failures} doctest failures in {name}"


def test_the_online_example_resumes_after_ctrl_c(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The README's "later" call finishes an interrupted run, and is skipped after a whole one."""
    import rlpf

    block = next(
        code for where, code in BLOCKS if where.startswith("guide.md") and "RLPF.load(" in code
    )
    monkeypatch.chdir(tmp_path)
    for interrupt_at in (300, None):
        calls = {"n": 0}

        def run_on_robot(
            theta: Any, interrupt_at: int | None = interrupt_at, calls: dict[str, int] = calls
        ) -> float:
            calls["n"] += 1
            if calls["n"] == interrupt_at:
                raise KeyboardInterrupt
            return -float(sum((t - 0.3) ** 2 for t in theta))

        namespace: dict[str, Any] = {"bounds": [(-1.0, 1.0)] * 3, "run_on_robot": run_on_robot}
        exec(compile(block, "README.md", "exec"), namespace)
        assert rlpf.RLPF.load("run.rlpf").told == 1000
        # Interrupted: the 299 trials told before Ctrl-C are kept, 701 more run later.
        assert calls["n"] == (1000 if interrupt_at is None else 1000 + 1)
        (tmp_path / "run.rlpf").unlink()
