"""The README and docs/: the README stays short, its index lists every docs page, and every
relative link (and #anchor) in them resolves. Their code blocks run in test_doc_snippets.py."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from doc_blocks import BLOCK, PAGES, REPO

README = REPO / "README.md"
DOCS = REPO / "docs"
MAX_README_LINES = 300

HEADING = re.compile(r"^#{1,6} +(.+?) *#*$", re.MULTILINE)
LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)\)")


def _prose(path: Path) -> str:
    """The file without its fenced code blocks (a `# comment` in bash is no heading)."""
    return BLOCK.sub("", path.read_text(encoding="utf-8"))


def github_slug(heading: str) -> str:
    """The anchor GitHub gives a heading: lower case, punctuation dropped, spaces to '-'."""
    return re.sub(r"[^\w\- ]", "", heading.strip().lower()).replace(" ", "-")


def anchors(path: Path) -> set[str]:
    """Every heading anchor of a page, duplicates numbered as GitHub numbers them."""
    seen: dict[str, int] = {}
    result = set()
    for heading in HEADING.findall(_prose(path)):
        slug = github_slug(heading)
        count = seen.get(slug, 0)
        seen[slug] = count + 1
        result.add(slug if count == 0 else f"{slug}-{count}")
    return result


def relative_links(path: Path) -> list[str]:
    return [t for t in LINK.findall(_prose(path)) if not re.match(r"[a-z]+:", t)]


def test_github_slug_matches_githubs_rules() -> None:
    assert github_slug("Training: `swarmnav-train`") == "training-swarmnav-train"
    slug = github_slug("`configs/basic_masked.yaml`: the crowding term")
    assert slug == "configsbasic_maskedyaml-the-crowding-term"
    assert github_slug("Node.js client") == "nodejs-client"
    assert github_slug("Results: the paper's tables") == "results-the-papers-tables"


def test_readme_is_short() -> None:
    lines = README.read_text(encoding="utf-8").count("\n")
    assert lines <= MAX_README_LINES, f"README.md has {lines} lines, at most {MAX_README_LINES}"


def test_readme_index_lists_every_docs_page() -> None:
    text = _prose(README)
    index = text[text.index("## Documentation") :]
    listed = {Path(t.split("#")[0]).name for t in LINK.findall(index)}
    missing = sorted(p.name for p in DOCS.glob("*.md") if p.name not in listed)
    assert not missing, f"README.md's Documentation index misses {missing}"


@pytest.mark.parametrize("page", PAGES, ids=lambda p: str(p.relative_to(REPO)))
def test_every_relative_link_resolves(page: Path) -> None:
    broken = []
    for target in relative_links(page):
        file_part, _, anchor = target.partition("#")
        linked = (page.parent / file_part).resolve() if file_part else page
        if not linked.exists():
            broken.append(f"{target}: no file {linked}")
        elif anchor and linked.suffix == ".md" and anchor not in anchors(linked):
            broken.append(f"{target}: no heading #{anchor} in {linked.relative_to(REPO)}")
    assert not broken, f"{page.relative_to(REPO)}: " + "; ".join(broken)


def test_the_link_check_catches_a_broken_anchor(tmp_path: Path) -> None:
    page = tmp_path / "page.md"
    page.write_text("# Title\n\n## A section\n\n[ok](#a-section) [bad](#no-such)\n", encoding="utf-8")
    assert anchors(page) == {"title", "a-section"}
    assert relative_links(page) == ["#a-section", "#no-such"]
