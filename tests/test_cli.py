"""The ``rlpf`` command as a user meets it: a mistake is one line and exit status 2."""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import rlpf
from rlpf.__main__ import parser


def run(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "rlpf", *args],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
        cwd=cwd,
    )


def assert_one_line_error(done: subprocess.CompletedProcess[str], *words: str) -> str:
    assert done.returncode == 2, done.stderr
    assert "Traceback" not in done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1, done.stderr
    assert done.stdout == ""
    assert "error:" in lines[0]
    for word in words:
        assert word in lines[0]
    return lines[0]


@pytest.mark.parametrize(
    ("args", "words"),
    [
        (["demo", "--trials", "0"], ["--trials", "'0'", ">= 1"]),
        (["demo", "--trials", "-5"], ["--trials", "'-5'", ">= 1"]),
        (["demo", "--trials", "many"], ["--trials", "'many'"]),
        (["demo", "--seed", "-1"], ["--seed", "'-1'", ">= 0"]),
        (["demo", "--seed", str(2**64)], ["--seed", str(2**64), "2**64"]),
        (["demo", "--seed", "1.5"], ["--seed", "'1.5'"]),
        (["reproduce", "--runs", "1"], ["--runs", "'1'", ">= 2"]),
        (["reproduce", "--seed", "-1"], ["--seed", "'-1'"]),
        (["reproduce", "--seed", str(2**64 - 1), "--runs", "2"], ["--seed", str(2**64 - 2)]),
        (["reproduce", "--out", ""], ["--out", "''"]),
        ([], ["required"]),
        (["frobnicate"], ["'frobnicate'"]),
        (["demo", "--bogus"], ["--bogus"]),
    ],
)
def test_a_mistake_is_one_line_and_exit_status_2(args: list[str], words: list[str]) -> None:
    assert_one_line_error(run(*args), *words)


def test_out_pointing_at_a_file(tmp_path: Path) -> None:
    (tmp_path / "taken").write_text("not a directory")
    assert_one_line_error(run("reproduce", "--out", "taken", cwd=tmp_path), "'taken'", "a file")
    assert_one_line_error(
        run("reproduce", "--out", "taken/below", cwd=tmp_path), "'taken/below'", "cannot create"
    )
    assert (tmp_path / "taken").read_text() == "not a directory"


@pytest.mark.skipif(not Path("/proc/self").is_dir(), reason="needs Linux's /proc")
def test_out_that_cannot_be_created() -> None:
    line = assert_one_line_error(run("reproduce", "--out", "/proc/forbidden"), "/proc/forbidden")
    assert "cannot create" in line


@pytest.mark.skipif(
    not hasattr(os, "geteuid") or os.geteuid() == 0, reason="root writes into read-only folders"
)
def test_out_that_refuses_files(tmp_path: Path) -> None:
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o500)
    try:
        assert_one_line_error(run("reproduce", "--out", str(locked)), "cannot write into")
    finally:
        locked.chmod(0o700)


def test_ctrl_c_exits_130_with_one_line() -> None:
    proc = subprocess.Popen(
        [sys.executable, "-m", "rlpf", "demo", "--trials", str(10**8), "--no-progress"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        time.sleep(3.0)  # past the imports, inside the trials
        assert proc.poll() is None, proc.communicate()
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    finally:
        proc.kill()
    assert proc.returncode == 130, err
    assert "Traceback" not in err
    assert err.strip().splitlines() == ["rlpf demo: interrupted"]


def test_version() -> None:
    done = run("--version")
    assert done.returncode == 0
    assert done.stdout.strip() == f"rlpf {rlpf.__version__}"


def test_help_is_plain_text_and_every_option_has_one() -> None:
    top = parser()
    subs = next(a for a in top._actions if isinstance(a, argparse._SubParsersAction))
    assert set(subs.choices) == {"reproduce", "demo", "plot"}
    for command in (top, *subs.choices.values()):
        text = command.format_help()
        assert "``" not in text and ":func:" not in text
        for action in command._actions:
            name = action.option_strings or action.dest
            assert action.help, f"{command.prog}: {name} has no help"
    done = run("--help")
    assert done.returncode == 0 and "``" not in done.stdout
    assert "reproduce" in done.stdout and "demo" in done.stdout


def test_demo_runs_with_a_few_trials() -> None:
    done = run("demo", "--trials", "50", "--seed", "3", "--no-progress")
    assert done.returncode == 0, done.stderr
    assert "50 trials, seed 3" in done.stdout and "best policy theta" in done.stdout
