"""Every relative link and image of the README and the docs pages resolves to a file (and an
anchor of it, where one is named)."""

from __future__ import annotations

from pathlib import Path

import pytest
from markdown_text import anchors, links

ROOT = Path(__file__).parents[2]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md")), ROOT / "results" / "README.md",
         ROOT / "tools" / "README.md"]


def broken(page: Path) -> list[str]:
    """The relative link targets of ``page`` that name no file, or no heading of it."""
    out = []
    for target in links(page.read_text()):
        if not target or "://" in target or target.startswith("mailto:"):
            continue
        path, _, anchor = target.partition("#")
        file = (page.parent / path).resolve() if path else page
        if not file.exists():
            out.append(target)
        elif anchor and file.suffix == ".md" and anchor not in anchors(file.read_text()):
            out.append(target)
    return out


@pytest.mark.parametrize("page", PAGES, ids=lambda p: str(p.relative_to(ROOT)))
def test_links_resolve(page: Path) -> None:
    assert broken(page) == []


def test_a_broken_link_or_anchor_is_found(tmp_path: Path) -> None:
    (tmp_path / "a.md").write_text("# A page\n\n## Its part\n")
    page = tmp_path / "b.md"
    page.write_text("[ok](a.md) [ok](a.md#its-part) [no](c.md) [no](a.md#other) [ok](#top)\n"
                    "[web](https://example.org/x.md) `[code](d.md)`\n# Top\n")
    assert broken(page) == ["c.md", "a.md#other"]
