"""MkDocs hooks: the guide pages pull their sections from README.md; the results ship along."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

from mkdocs.structure.files import File, Files

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _source import ROOT, expand_readme  # noqa: E402

# The README links into benches/results/ (the reproduction's report and figures); the
# site carries that folder at the same place, so the links hold in both.
_RESULTS = ROOT / "benches" / "results"


def on_files(files: Files, config: Any) -> Files:
    # The changelog is a page; the licences and the citation file are linked from the home page.
    for name in ("CHANGELOG.md", "LICENSE-MIT", "LICENSE-APACHE", "CITATION.cff"):
        files.append(File.generated(config, name, abs_src_path=str(ROOT / name)))
    for path in sorted(_RESULTS.rglob("*")):
        if path.is_file() and path.suffix in {".png", ".md"}:
            rel = path.relative_to(ROOT).as_posix()
            files.append(File.generated(config, rel, abs_src_path=str(path)))
    return files


def on_page_markdown(markdown: str, **kwargs: Any) -> str:
    return expand_readme(markdown)
