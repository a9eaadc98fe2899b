"""No source module grows past 400 lines: one concept per module (issue 32's limit)."""

from __future__ import annotations

from pathlib import Path

SRC = Path(__file__).parents[1] / "src" / "deimos"
LIMIT = 400


def test_no_module_is_over_the_limit() -> None:
    sizes = {p.relative_to(SRC).as_posix(): len(p.read_text().splitlines())
             for p in SRC.rglob("*.py")}
    assert len(sizes) > 50  # the package was found
    over = {name: n for name, n in sizes.items() if n > LIMIT}
    assert not over, f"modules over {LIMIT} lines (split them by concept): {over}"
