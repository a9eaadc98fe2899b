"""Reading Markdown for the docs tests: its prose, the numbers in it, its links and headings."""

from __future__ import annotations

import re

FENCE = re.compile(r"^(```|~~~).*?^\1[^\n]*$", re.M | re.S)
COMMENT = re.compile(r"<!--.*?-->", re.S)
INLINE_CODE = re.compile(r"(`+)(?!`).+?(?<!`)\1", re.S)
LINK = re.compile(r"!?\[([^\]]*)\]\(([^)\s]*)(?:\s+\"[^\"]*\")?\)")
"""``[text](target)`` and ``![alt](target)``; the text may run over lines."""
DATE = re.compile(r"\b\d{4}-\d{2}-\d{2}\b")
HASH = re.compile(r"\b(?=[0-9a-f]*[a-f])(?=[0-9a-f]*\d)[0-9a-f]{7,40}\b")
RANGE_DASH = re.compile(r"(?<=\d)-(?=\d)")
NUMBER = re.compile(r"(?<![\w.])([+\-−]?)(\d+(?:\.\d+)?)(?!\w)")


def without_code(text: str) -> str:
    """``text`` without fenced code blocks, HTML comments and inline code."""
    return INLINE_CODE.sub(" ", COMMENT.sub(" ", FENCE.sub(" ", text)))


def prose(text: str) -> str:
    """The prose of a Markdown text: no code, comments or links (their text and target)."""
    return LINK.sub(" ", without_code(text))


def numbers(text: str) -> list[str]:
    """The numbers of ``text`` as written, a minus sign as ``-``: ``["-2.82", "0.5", "409.9"]``.

    Dates (``2026-12-21``) and commit hashes are not numbers; a hyphen between digits is a range
    dash (``2-9``), not a sign; a plus sign is dropped (``+3.23`` is ``3.23``); digits that touch a
    letter or an underscore (``tau0.3``, ``seed0``, ``13e6``) are part of a word.
    """
    text = RANGE_DASH.sub("–", HASH.sub(" ", DATE.sub(" ", text)))
    return [("-" if sign in "-−" and sign else "") + digits
            for sign, digits in NUMBER.findall(text)]


def checked(values: list[str]) -> list[str]:
    """The numbers a docs page must take from a generated table: decimals, integers from 10."""
    return [v for v in values if "." in v or int(v.lstrip("-")) >= 10]


def links(text: str) -> list[str]:
    """Every link and image target of ``text`` outside code."""
    return [target for _, target in LINK.findall(without_code(text))]


def anchors(text: str) -> set[str]:
    """The anchors GitHub gives ``text``'s headings: lower case, punctuation dropped, spaces -."""
    headings = re.findall(r"^#{1,6}\s+(.+?)\s*#*\s*$", FENCE.sub(" ", text), re.M)
    return {re.sub(r"[^\w\- ]", "", h.lower()).replace(" ", "-") for h in headings}
