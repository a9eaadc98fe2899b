"""Run a study's runs as Ray tasks: a local Ray on this machine or an existing cluster."""

from __future__ import annotations

import contextlib
import signal
from collections.abc import Callable, Sequence
from typing import Any

from deimos.signals import handling

__all__ = ["run_on_ray"]


def run_on_ray(specs: Sequence[Any], workers: int, address: str | None,
               attempt: Callable[[Any, Callable[[str], None]], str | None],
               report: Callable[[str], None]) -> list[str | None]:
    """Run ``attempt(spec, print)`` for every spec as a Ray task; return their results in order.

    With ``address`` None a local Ray starts with ``workers`` CPUs (one run per CPU);
    otherwise the study joins the cluster at ``address`` and each run asks for one CPU.
    """
    try:
        import ray
    except ImportError:
        raise ValueError("the ray backend needs Ray: pip install 'deimos-rl[ray]'") from None
    if not ray.is_initialized():
        # ray.init replaces SIGTERM's handler (Ray's own exits; its core worker's aborts with
        # a stack dump): the CLI's, which stops the study cleanly, is put back. Only one set
        # in Python is, so that a caller without one keeps Ray's.
        kept = signal.getsignal(signal.SIGTERM)
        with handling((signal.SIGTERM,), kept) if callable(kept) else contextlib.nullcontext():
            if address is None:
                ray.init(num_cpus=max(1, workers), include_dashboard=False, log_to_driver=True)
            else:
                ray.init(address=address, log_to_driver=True)
    remote = ray.remote(num_cpus=1, max_retries=0)(attempt)
    pending = {remote.remote(spec, print): i for i, spec in enumerate(specs)}
    results: list[str | None] = [None] * len(specs)
    while pending:
        ready, _ = ray.wait(list(pending), num_returns=1)
        i = pending.pop(ready[0])
        try:
            results[i] = ray.get(ready[0])
        except Exception as exc:  # the worker process itself died
            results[i] = f"ray task failed: {exc!r}"
        report(f"{specs[i].method} seed {specs[i].seed}: "
               f"{'done' if results[i] is None else 'FAILED'}")
    return results
