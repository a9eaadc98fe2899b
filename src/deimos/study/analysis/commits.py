"""Which commit of the code trained each run of a study, per method.

Each run's ``config.json`` records ``code.git_commit`` and ``code.git_dirty``
(:mod:`deimos.provenance`). Two methods whose runs come from different commits differ in code as
well as in method, so every comparison between them says so: :func:`compared_commits` gives the
words, :func:`commit_table` the report's table.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Any

from deimos.study.analysis.load import Run
from deimos.study.definition import primary_first

__all__ = ["DIRTY", "SHORT", "UNKNOWN", "by_commit", "commit_table", "compared_commits",
           "method_commits", "run_commit", "short"]

SHORT = 7
"""Hex digits of a commit shown (git's short form)."""
UNKNOWN = "unknown"
"""A run whose ``config.json`` records no commit (or cannot be read)."""
DIRTY = " (dirty)"
"""Marks a commit whose tree had uncommitted edits when the run started: other code."""


def run_commit(config: Any) -> str:
    """The run's full commit, with :data:`DIRTY` where the tree had edits.

    :data:`UNKNOWN` where the config records none or could not be read.
    """
    code = config.get("code") if isinstance(config, dict) else None
    commit = code.get("git_commit") if isinstance(code, dict) else None
    if not isinstance(commit, str) or not commit:
        return UNKNOWN
    return commit + (DIRTY if code.get("git_dirty") else "")


def short(commit: str) -> str:
    """A :func:`run_commit` as shown: ``813c5b8``, ``813c5b8 (dirty)``, ``unknown``."""
    if commit == UNKNOWN:
        return commit
    return commit.removesuffix(DIRTY)[:SHORT] + (DIRTY if commit.endswith(DIRTY) else "")


def method_commits(configs: Mapping[Run, Any], runs: Iterable[Run] | None = None,
                   ) -> dict[str, tuple[str, ...]]:
    """Method -> the sorted commits of its runs (of ``runs`` only, where given)."""
    keep = None if runs is None else set(runs)
    found: dict[str, set[str]] = {}
    for run, config in configs.items():
        if keep is None or run in keep:
            found.setdefault(run[0], set()).add(run_commit(config))
    return {m: tuple(sorted(c)) for m, c in sorted(found.items())}


def by_commit(commits: Mapping[str, tuple[str, ...]], methods: Iterable[str],
              ) -> dict[str, list[str]]:
    """Commit -> the ``methods`` (in their order) with runs from it."""
    out: dict[str, list[str]] = {}
    for method in methods:
        for commit in commits.get(method, ()):
            out.setdefault(commit, []).append(method)
    return out


def compared_commits(commits: Mapping[str, tuple[str, ...]], methods: Iterable[str],
                     ) -> dict[str, list[str]] | None:
    """:func:`by_commit` where ``methods``' runs differ in code.

    That is, where they come from several commits, or from one and from runs that record none;
    None where they share one (or none records one).
    """
    found = by_commit(commits, methods)
    return None if len(found) <= 1 else found


def commit_table(configs: Mapping[Run, Any], finished: Iterable[Run],
                 planned: Mapping[str, int] | None = None) -> list[dict]:
    """``table_commits``: per method, its runs, finished runs, planned runs and commits."""
    done = set(finished)
    commits = method_commits(configs)
    methods = primary_first({m for m, _ in configs} | set(planned or {}))
    rows = []
    for method in methods:
        runs = sorted(s for m, s in configs if m == method)
        rows.append({"method": method, "runs": len(runs),
                     "finished": sum((method, s) in done for s in runs),
                     "planned": (planned or {}).get(method, ""),
                     "seeds": " ".join(str(s) for s in runs),
                     "commits": "; ".join(short(c) for c in commits.get(method, ()))})
    return rows
