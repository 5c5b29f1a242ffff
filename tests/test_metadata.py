"""What ships besides the code: licences, metadata, changelog, citation, the toolchain floor."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import rlpf

ROOT = Path(__file__).resolve().parents[1]
PAPER = "Direct Policy Search Reinforcement Learning based on Particle Filtering"

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    tomllib = pytest.importorskip("tomli")


def _pyproject() -> dict:
    return tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))


def test_licence_files_ship_and_match_the_expression() -> None:
    project = _pyproject()["project"]
    assert project["license"] == "MIT OR Apache-2.0"
    assert project["license-files"] == ["LICENSE-MIT", "LICENSE-APACHE"]
    mit = (ROOT / "LICENSE-MIT").read_text(encoding="utf-8")
    apache = (ROOT / "LICENSE-APACHE").read_text(encoding="utf-8")
    assert "Permission is hereby granted, free of charge" in mit and "The rlpf developers" in mit
    assert "Apache License" in apache and "Version 2.0, January 2004" in apache
    assert "END OF TERMS AND CONDITIONS" in apache
    cargo = tomllib.loads((ROOT / "Cargo.toml").read_text(encoding="utf-8"))
    assert cargo["workspace"]["package"]["license"] == project["license"]


def test_changelog_has_an_unreleased_section() -> None:
    text = (ROOT / "CHANGELOG.md").read_text(encoding="utf-8")
    assert "keepachangelog.com" in text
    unreleased = text.split("## [Unreleased]", 1)[1].split("\n## [", 1)[0]
    for heading in ("### Added", "### Changed", "### Fixed"):
        assert heading in unreleased


def test_citation_names_the_paper_and_this_version() -> None:
    yaml = pytest.importorskip("yaml")
    cff = yaml.safe_load((ROOT / "CITATION.cff").read_text(encoding="utf-8"))
    assert cff["cff-version"] == "1.2.0" and cff["type"] == "software"
    assert cff["version"] == rlpf.__version__
    paper = cff["preferred-citation"]
    assert paper["title"] == PAPER
    assert [a["family-names"] for a in paper["authors"]] == ["Kormushev", "Caldwell"]
    assert paper["year"] == 2012


def _version(text: str) -> tuple[int, ...]:
    return tuple(int(x) for x in re.findall(r"\d+", text)[:3])


@pytest.mark.skipif(shutil.which("cargo") is None, reason="needs cargo")
def test_rust_version_covers_the_locked_dependencies() -> None:
    """``rust-version`` is no lower than what any locked dependency declares."""
    done = subprocess.run(
        ["cargo", "metadata", "--format-version", "1", "--locked", "--offline"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    if done.returncode != 0:
        pytest.skip(f"cargo metadata needs the registry: {done.stderr.strip()[:200]}")
    meta = json.loads(done.stdout)
    used = {node["id"] for node in meta["resolve"]["nodes"]}
    needed = max(
        (_version(p["rust_version"]), p["name"])
        for p in meta["packages"]
        if p["id"] in used and p.get("rust_version")
    )
    cargo = tomllib.loads((ROOT / "Cargo.toml").read_text(encoding="utf-8"))
    declared = _version(cargo["workspace"]["package"]["rust-version"])
    assert declared >= needed[0], f"{needed[1]} needs Rust {needed[0]}, rust-version is {declared}"
