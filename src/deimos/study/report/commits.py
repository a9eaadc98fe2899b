"""The claims' words on code: which commit trained the runs a line compares.

A verdict that compares methods trained by different commits compares code too; the line says
so (:func:`compares`), and the block states the commits once (:func:`commits_line`).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping

from deimos.study.analysis.claims import Judgement
from deimos.study.analysis.commits import DIRTY, UNKNOWN, by_commit, compared_commits, short
from deimos.study.definition import primary_first
from deimos.study.report import templates as t

__all__ = ["commits_line", "compares"]


def _name(commit: str) -> str:
    if commit == UNKNOWN:
        return t.NO_COMMIT
    name = t.COMMIT.format(commit=short(commit).removesuffix(DIRTY))
    return name + (t.DIRTY_COMMIT if commit.endswith(DIRTY) else "")


def _groups(found: dict[str, list[str]]) -> str:
    return t.COMMITS_AND.join(t.COMMITS_GROUP.format(commit=_name(c), methods=", ".join(
        f"`{m}`" for m in ms)) for c, ms in found.items())


def compares(j: Judgement, methods: Iterable[str]) -> str:
    """``"; it compares commits ..."`` where ``methods``' runs differ in commit, else ``""``."""
    found = compared_commits(j.commits, primary_first(list(methods)))
    return "" if found is None else t.COMPARES_COMMITS.format(groups=_groups(found))


def commits_line(commits: Mapping[str, tuple[str, ...]]) -> str:
    """Which commit trained the runs (method -> commits): one, or each with its methods."""
    found = by_commit(commits, primary_first(commits))
    if list(found) == [UNKNOWN]:
        return t.COMMITS_NONE
    if len(found) == 1:
        return t.COMMITS_ONE.format(commit=_name(next(iter(found))))
    return t.COMMITS_MANY.format(groups=_groups(found))
