"""The README and docs/*.md: every relative link points at an existing file and heading."""

import re
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
PAGES = [REPO / "README.md", *sorted((REPO / "docs").glob("*.md"))]
LINK = re.compile(r"\]\(([^)\s]+)\)")


def without_fences(text: str) -> str:
    """Return the Markdown text without fenced code blocks."""
    return re.sub(r"^```.*?^```", "", text, flags=re.M | re.S)


def prose(text: str) -> str:
    """Return the Markdown text without code blocks and inline code spans."""
    return re.sub(r"`[^`\n]*`", "", without_fences(text))


def anchors(path: Path) -> set[str]:
    """Return the heading anchors GitHub generates for a Markdown file."""
    seen: dict[str, int] = {}
    for heading in re.findall(r"^#{1,6} (.*)$", without_fences(path.read_text()), flags=re.M):
        slug = re.sub(r"[^\w\- ]", "", heading.strip().lower()).replace(" ", "-")
        seen[slug] = seen.get(slug, -1) + 1
        if seen[slug]:
            seen[f"{slug}-{seen[slug]}"] = 0
    return set(seen)


def relative_links(path: Path) -> list[str]:
    """Return the link targets of a Markdown file that are not URLs."""
    return [t for t in LINK.findall(prose(path.read_text()))
            if not re.match(r"[a-z]+:", t)]


def test_the_slug_rule():
    page = REPO / "docs" / "vehicle.md"
    assert "truth-simulator-roll_predictorplant" in anchors(page)


@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.relative_to(REPO).as_posix())
def test_relative_links_resolve(page):
    links = relative_links(page)
    broken = []
    for target in links:
        file, _, fragment = target.partition("#")
        resolved = (page.parent / file).resolve() if file else page
        if not resolved.exists():
            broken.append(target)
        elif fragment and resolved.suffix == ".md" and fragment not in anchors(resolved):
            broken.append(target)
    assert not broken, f"{page.name}: broken links {broken}"


def test_readme_links_every_docs_page():
    linked = {(REPO / t.partition("#")[0]).resolve()
              for t in relative_links(REPO / "README.md")}
    unlinked = [p.name for p in PAGES[1:] if p.resolve() not in linked]
    assert not unlinked, f"README's further reading lacks {unlinked}"


def test_readme_is_short_and_starts_with_the_two_commands():
    lines = (REPO / "README.md").read_text().splitlines()
    assert len(lines) <= 250
    head = "\n".join(lines[:40])
    assert "make demo" in head and "make test" in head
