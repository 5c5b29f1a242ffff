"""Where the documentation site's text comes from, shared by the site build and the tests.

The site holds no prose of its own about the library: its guide pages are sections of
README.md, pulled in by ``<!-- readme: Heading -->`` lines, and its API reference is the
docstrings (those of the compiled module read from the built extension, since the stub
carries only types). The docstrings are written in reST; :func:`rst_to_markdown` turns the
few reST forms they use into Markdown, so that the site shows code blocks as code.
"""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
README = ROOT / "README.md"

_INCLUDE = re.compile(r"^<!-- readme: (?P<heading>.+?) -->$", re.M)
_HEADING = re.compile(r"^(?P<hashes>#{1,6}) (?P<title>.+)$")
_FENCE = re.compile(r"^```(?P<lang>\w*)\n(?P<body>.*?)^```$", re.S | re.M)


def readme_section(heading: str, readme: str | None = None) -> str:
    """The README's section titled ``heading``: its heading line down to the next of its level.

    The title (level 1) stands for the introduction, down to the first section.
    """
    text = README.read_text(encoding="utf-8") if readme is None else readme
    lines = text.splitlines(keepends=True)
    start = level = None
    in_fence = False
    for i, line in enumerate(lines):
        if line.startswith("```"):
            in_fence = not in_fence
        match = None if in_fence else _HEADING.match(line.rstrip("\n"))
        if match is None:
            continue
        depth = len(match["hashes"])
        if start is None and match["title"] == heading:
            start, level = i, depth
        elif start is not None and level is not None and depth <= max(level, 2):
            return "".join(lines[start:i]).rstrip() + "\n"
    if start is None:
        raise KeyError(f"README.md has no section {heading!r}")
    return "".join(lines[start:]).rstrip() + "\n"


def expand_readme(markdown: str) -> str:
    """``markdown`` with every ``<!-- readme: Heading -->`` line replaced by that section."""
    return _INCLUDE.sub(lambda m: readme_section(m["heading"]), markdown)


_ROLE = re.compile(r":(?:class|func|meth|mod|attr|data|exc|obj):`(?P<short>~?)(?P<target>[^`]+)`")
# A paragraph's last line ending in "::", a blank line, then lines indented deeper.
_LITERAL = re.compile(
    r"^(?P<indent>[ \t]*)(?P<text>.*?)::\n\n(?P<block>(?:(?P=indent)[ \t]+.*\n|\n)+)", re.M
)
_MATH = re.compile(
    r"^(?P<indent>[ \t]*)\.\. math::\n\n(?P<block>(?:(?P=indent)[ \t]+.*\n|\n)+)", re.M
)


def _fenced(indent: str, block: str, lang: str) -> str:
    """An indented reST block as a fenced Markdown block at ``indent``."""
    body = block.rstrip("\n").splitlines()
    width = min(len(x) - len(x.lstrip()) for x in body if x.strip())
    lines = [f"{indent}{x[width:]}" if x.strip() else "" for x in body]
    return f"{indent}```{lang}\n" + "\n".join(lines) + f"\n{indent}```\n\n"


def rst_to_markdown(doc: str) -> str:
    """The reST forms of rlpf's docstrings as Markdown.

    ``:class:`x``` and its kin become ``x`` in code; a paragraph ending in ``::`` and
    its indented block become the paragraph (ending in ``:``) and a fenced code block,
    ``python`` unless it holds doctest prompts; ``.. math::`` blocks become ``text``
    code blocks.
    """
    doc = _ROLE.sub(_code_of_role, doc)

    def literal(m: re.Match[str]) -> str:
        lang = "pycon" if m["block"].lstrip().startswith(">>>") else "python"
        text = m["text"].rstrip()
        lead = f"{m['indent']}{text}:\n\n" if text else ""
        return lead + _fenced(m["indent"], m["block"], lang)

    doc = _MATH.sub(lambda m: _fenced(m["indent"], m["block"], "text"), doc)
    return _LITERAL.sub(literal, doc)


def _code_of_role(m: re.Match[str]) -> str:
    """``:class:`a.b``` is ``a.b`` in code; ``:class:`~a.b``` is ``b``, as Sphinx shows them."""
    target = m["target"]
    return f"`{target.rsplit('.', 1)[-1] if m['short'] else target}`"


def python_blocks(markdown: str) -> list[str]:
    """The bodies of the fenced ``python`` blocks of ``markdown``, in order."""
    return [m["body"] for m in _FENCE.finditer(markdown) if m["lang"] == "python"]
