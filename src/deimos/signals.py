"""Signal handlers set for the span of a ``with`` block, then put back as they were.

The CLI turns SIGTERM into an interrupt while a verb runs; a study ignores Ctrl-C while its
workers start (they inherit it) and while it stops them. Python lets only the main thread set
handlers; elsewhere the block runs with the handlers as they are.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Callable, Iterator
from typing import Any

__all__ = ["handling"]

Handler = Callable[[int, Any], Any] | int | signal.Handlers


@contextlib.contextmanager
def handling(signals: tuple[signal.Signals, ...], handler: Handler) -> Iterator[None]:
    """While inside, each of ``signals`` goes to ``handler`` (``signal.SIG_IGN``: ignored)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    before = {s: signal.signal(s, handler) for s in signals}
    try:
        yield
    finally:
        for s, old in before.items():  # None: a handler set outside Python; the default then
            signal.signal(s, signal.SIG_DFL if old is None else old)
