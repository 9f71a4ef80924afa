"""Every design-document section the code cites (``docs/<page>.md#<anchor>``) exists in the repo,
and so does every file and section that a Markdown link of the docs, README or CHANGELOG names."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CITATION = re.compile(r"docs/([\w.-]+\.md)(?:#([\w-]+))?")
EXPLICIT_ANCHOR = re.compile(r'<a id="([\w-]+)"></a>')
MARKDOWN_LINK = re.compile(r"\]\(([^)\s]+)\)")


def anchors(page: Path) -> set[str]:
    """Explicit ``<a id>`` anchors and GitHub-style heading slugs of a Markdown page."""
    text = page.read_text(encoding="utf-8")
    found = set(EXPLICIT_ANCHOR.findall(text))
    for line in text.splitlines():
        if line.startswith("#"):
            title = line.lstrip("#").strip().lower()
            found.add(re.sub(r"\s", "-", re.sub(r"[^\w\s-]", "", title)))
    return found


def broken_citations(root: Path) -> list[str]:
    """Citations in the code, tests, benchmarks and examples under ``root`` that do not resolve."""
    missing = []
    for folder in ("src", "tests", "benchmarks", "examples"):
        for path in sorted((root / folder).rglob("*.py")):
            if path.resolve() == Path(__file__).resolve():
                continue  # this file cites wrong pages on purpose
            for number, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
                for page, anchor in CITATION.findall(line):
                    where, target = f"{path.relative_to(root)}:{number}", root / "docs" / page
                    if not target.is_file():
                        missing.append(f"{where}: docs/{page} does not exist")
                    elif anchor and anchor not in anchors(target):
                        missing.append(f"{where}: docs/{page} has no section #{anchor}")
    return missing


def broken_links(root: Path) -> list[str]:
    """Relative Markdown links (``[text](page.md#anchor)``, ``(#anchor)``, ``(path)``) in
    ``root``'s docs, README.md and CHANGELOG.md whose file or section does not exist."""
    missing, sections = [], {}  # page -> its anchors, each page read once
    pages = [*sorted((root / "docs").glob("*.md")), root / "README.md", root / "CHANGELOG.md"]
    for page in (p for p in pages if p.is_file()):
        for number, line in enumerate(page.read_text(encoding="utf-8").splitlines(), 1):
            for link in MARKDOWN_LINK.findall(line):
                if re.match(r"[a-z]+:", link):
                    continue  # https:, mailto:
                path, _, anchor = link.partition("#")
                target = (page.parent / path) if path else page
                where = f"{page.relative_to(root)}:{number}"
                if not target.exists():
                    missing.append(f"{where}: {path} does not exist")
                elif target.suffix == ".md" and anchor:
                    if target.resolve() not in sections:
                        sections[target.resolve()] = anchors(target)
                    if anchor not in sections[target.resolve()]:
                        missing.append(f"{where}: {path or page.name} has no section #{anchor}")
    return missing


def test_cited_pages_and_sections_exist():
    missing = broken_citations(ROOT)
    assert not missing, "\n".join(missing)


def test_a_wrong_page_or_section_is_reported(tmp_path):
    (tmp_path / "docs").mkdir()
    (tmp_path / "docs" / "ground-truth.md").write_text('<a id="pickup"></a>\n## Pickup\n')
    (tmp_path / "src").mkdir()
    (tmp_path / "src" / "m.py").write_text(
        '"""See docs/ground-truth.md#pickup, docs/ground-truth.md#nosuch and docs/gone.md."""\n')
    assert broken_citations(tmp_path) == [
        "src/m.py:1: docs/ground-truth.md has no section #nosuch",
        "src/m.py:1: docs/gone.md does not exist"]


def test_anchor_reader_finds_explicit_anchors_and_heading_slugs(tmp_path):
    page = tmp_path / "page.md"
    page.write_text('<a id="shake-levels"></a>\n## Shake levels (quasi-static)\n')
    assert anchors(page) == {"shake-levels", "shake-levels-quasi-static"}


def test_markdown_links_resolve():
    missing = broken_links(ROOT)
    assert not missing, "\n".join(missing)


def test_a_broken_markdown_link_is_reported(tmp_path):
    (tmp_path / "docs").mkdir()
    (tmp_path / "docs" / "a.md").write_text(
        '<a id="here"></a>\nSee [b](b.md#gone), [a](#here), [c](c.md), [x](#nowhere) and '
        "[web](https://example.org/x.md#y).\n")
    (tmp_path / "docs" / "b.md").write_text("## Present\n")
    (tmp_path / "README.md").write_text("[docs](docs/a.md#here) [b](docs/b.md#present)\n")
    assert broken_links(tmp_path) == [
        "docs/a.md:2: b.md has no section #gone", "docs/a.md:2: c.md does not exist",
        "docs/a.md:2: a.md has no section #nowhere"]
