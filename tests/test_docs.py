"""The docs say what is true: every relative link of README.md and docs/*.md leads to a
file that exists (and a ``#heading`` of it to one of its headings), the configuration
reference is the file omplgrasp.config.doc makes, and the README's example runs."""

from __future__ import annotations

import os
import re
from pathlib import Path

import pytest

from omplgrasp.config import doc

ROOT = Path(__file__).resolve().parents[1]
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]

_FENCE = re.compile(r"^```.*?^```", re.S | re.M)
_CODE = re.compile(r"`[^`\n]*`")
_LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)(?:\s+\"[^\"]*\")?\)")


def _prose(text: str) -> str:
    """``text`` without its fenced code blocks and inline code (their brackets are no links)."""
    return _CODE.sub("", _FENCE.sub("", text))


def anchors(text: str) -> set[str]:
    """The anchors GitHub gives the headings of a Markdown text: lower case, punctuation
    but ``-`` and ``_`` dropped, spaces made hyphens, repeats numbered ``-1``, ``-2``, ..."""
    seen: dict[str, int] = {}
    out = set()
    for line in _FENCE.sub("", text).splitlines():
        m = re.match(r"#{1,6}\s+(.*?)\s*#*\s*$", line)
        if not m:
            continue
        slug = re.sub(r"[^\w\- ]", "", m.group(1).lower()).replace(" ", "-")
        n = seen.get(slug, 0)
        seen[slug] = n + 1
        out.add(slug if n == 0 else f"{slug}-{n}")
    return out


def broken_links(path: Path) -> list[str]:
    """The relative links of the Markdown file ``path`` that lead nowhere."""
    text = path.read_text(encoding="utf-8")
    bad = []
    for target in _LINK.findall(_prose(text)):
        if re.match(r"[a-z][a-z0-9+.-]*:", target):  # https:, mailto:, ...
            continue
        file, _, anchor = target.partition("#")
        dest = (path.parent / file).resolve() if file else path
        if not dest.exists():
            bad.append(f"{target}: no file {dest}")
        elif anchor and dest.suffix == ".md" and anchor not in anchors(dest.read_text(encoding="utf-8")):
            bad.append(f"{target}: no heading #{anchor} in {dest.name}")
    return bad


def test_the_docs_are_there():
    names = {p.name for p in DOCS}
    assert {"README.md", "CONFIGURATION.md", "RESULT.md", "ROBOT_FRAME.md", "CLI.md"} <= names
    assert {"BENCHMARKING.md", "BENCHMARKS.md", "LIMITS.md", "DEVELOPMENT.md", "METHOD.md"} <= names


@pytest.mark.parametrize("path", DOCS, ids=lambda p: p.name)
def test_every_relative_link_leads_to_a_file_and_heading(path):
    assert broken_links(path) == []


def test_the_readme_links_every_guide():
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    for path in DOCS[1:]:
        assert f"](docs/{path.name}" in readme, f"the README does not lead to docs/{path.name}"


def test_the_link_checker_finds_broken_links(tmp_path):
    (tmp_path / "other.md").write_text("# A title\n\n## The `x` key (twice)\n\n## The `x` key (twice)\n")
    page = tmp_path / "page.md"
    page.write_text(
        "# Page\n\n[ok](other.md) [ok](other.md#a-title) [ok](other.md#the-x-key-twice-1) [ok](#page)\n"
        "[gone](missing.md) [bad anchor](other.md#nothing) ![img](img.png) [web](https://example.org)\n"
        "`[not a link](nowhere.md)`\n\n```\n[not a link](nowhere.md)\n```\n"
    )
    assert broken_links(page) == [
        f"missing.md: no file {tmp_path / 'missing.md'}",
        "other.md#nothing: no heading #nothing in other.md",
        f"img.png: no file {tmp_path / 'img.png'}",
    ]


def test_the_configuration_reference_is_the_generated_one():
    committed = (ROOT / "docs" / "CONFIGURATION.md").read_text(encoding="utf-8")
    assert committed == doc.reference(), (
        "docs/CONFIGURATION.md is stale: python -m omplgrasp.config.doc docs/CONFIGURATION.md"
    )


def test_the_generator_writes_the_reference(tmp_path):
    out = tmp_path / "CONFIGURATION.md"
    assert doc.main([str(out)]) == 0
    text = out.read_text(encoding="utf-8")
    assert text == doc.reference()
    assert doc.keys_table() in text
    assert "| `potential` | str | combined |" in text


def test_the_readme_example_runs(capsys):
    """The README's Python example, run from the project folder as a newcomer runs it."""
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    blocks = re.findall(r"^```python\n(.*?)^```", readme, re.S | re.M)
    assert len(blocks) == 1, "the README has one library example"
    cwd = os.getcwd()
    os.chdir(ROOT)
    try:
        exec(compile(blocks[0], "README.md", "exec"), {"__name__": "readme"})
    finally:
        os.chdir(cwd)
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].split()[0] == "exact_solution" and int(lines[0].split()[1]) >= 1
