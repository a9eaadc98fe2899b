"""Atomic file writes: a reader (or a resumed run) sees the old file or the new one, never part.

The new content goes to ``<name>.tmp`` beside the target, then :func:`os.replace` swaps it in,
which is atomic on POSIX and Windows when both are on one file system.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path

__all__ = ["write_atomic", "write_text_atomic"]


def write_atomic(path: str | Path, write: Callable[[Path], object]) -> Path:
    """Call ``write(tmp)`` to produce the file, then move it onto ``path``; return ``path``.

    ``write`` must create ``tmp`` itself (any writer that takes a path: ``torch.save``,
    ``Figure.savefig`` with an explicit ``format``, ``Path.write_text``). If it raises, the
    target is left as it was and the partial temporary file is removed.
    """
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    try:
        write(tmp)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    return path


def write_text_atomic(path: str | Path, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically; return ``path``."""
    return write_atomic(path, lambda p: p.write_text(text, encoding="utf-8"))
