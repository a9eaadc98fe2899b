"""How config fields read from the command line, where tyro's own parsing is not the right one.

The config dataclasses are the CLI (tyro builds the flags from their fields). A few fields are
written more naturally than their Python type suggests: budgets as ``3e6``, evaluation cells as
``medium:2,hard:0.5``, sampler hyper-parameters as ``threshold=0.6``. Each type here is the
field's Python type annotated with how tyro turns words into it; outside the CLI the fields are
plain values. The ``parse_*`` functions raise ``ValueError`` naming what does not parse; on the
command line that stops the CLI with the same one line.
"""

from __future__ import annotations

import ast
import math
from collections.abc import Callable, Sequence
from typing import Annotated, Any

from tyro.constructors import PrimitiveConstructorSpec

__all__ = ["Cells", "EnvSteps", "Names", "SamplerArgs", "ScalePairs", "Seeds", "SettingPairs",
           "parse_cells", "parse_env_steps", "parse_names", "parse_sampler_args", "parse_seeds",
           "parse_setting_pairs"]


def _fail(message: str) -> None:
    raise ValueError(message)


def _cli(parse: Callable[[Any], Any]) -> Callable[[list[str]], Any]:
    """``parse`` for tyro: its ValueError becomes the CLI's one-line error."""
    def from_words(words: list[str]) -> Any:
        try:
            return parse(words)
        except ValueError as exc:
            raise SystemExit(f"error: {exc}") from None
    return from_words


def parse_env_steps(text: str) -> int:
    """``"3e6"`` -> ``3000000``: a whole, finite count >= 1."""
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value >= 1):
        _fail(f"steps {text!r} must be a finite number >= 1, e.g. 3e6")
    return int(value)


def _items(parts: Sequence[str], what: str, text: str) -> list[str]:
    """``parts`` stripped, refusing an empty one (``"1,,2"``) by its position in ``text``."""
    items = [p.strip() for p in parts]
    empty = [i for i, p in enumerate(items) if not p]
    if empty and any(items):
        _fail(f"{what} {text!r}: item {empty[0] + 1} of {len(items)} is empty (a doubled or "
              "trailing comma)")
    return [p for p in items if p]


def parse_cells(text: str) -> tuple[tuple[str, float], ...]:
    """``"medium:2,hard:0.5"`` -> ``(("medium", 2.0), ("hard", 0.5))``; "" gives ()."""
    cells = []
    for item in _items(text.split(","), "cells", text):
        terrain, sep, period = item.partition(":")
        try:
            cells.append((terrain.strip(), float(period)))
        except ValueError:
            sep = ""
        if not sep or not terrain.strip():
            _fail(f"cell {item!r}: use terrain:T pairs, e.g. medium:2")
    return tuple(cells)


def _split_top_level(text: str) -> list[str]:
    """Split at the commas outside brackets: "a=1,b=(2, 3)" -> ["a=1", "b=(2, 3)"]."""
    parts, depth, start = [], 0, 0
    for i, ch in enumerate(text):
        depth += (ch in "([{") - (ch in ")]}")
        if ch == "," and depth == 0:
            parts.append(text[start:i])
            start = i + 1
    return [*parts, text[start:]]


def parse_setting_pairs(words: Sequence[str], what: str = "setting") -> dict[str, Any]:
    """``["threshold=0.6", "num_candidates=64,fallback=argmax"]`` -> a dict of Python values.

    Values are Python literals where they parse as one (numbers, tuples, True), else strings.
    """
    out: dict[str, Any] = {}
    for word in words:
        for item in _items(_split_top_level(word), f"{what}s", word):
            key, sep, value = item.partition("=")
            if not sep or not key.strip():
                _fail(f"{what} {item!r} is not k=v")
            try:
                out[key.strip()] = ast.literal_eval(value.strip())
            except (ValueError, SyntaxError):
                out[key.strip()] = value.strip()
    return out


def parse_sampler_args(words: Sequence[str]) -> dict[str, dict[str, Any]]:
    """``["deimos:threshold=0.6,num_candidates=64", "cl:step=0.2"]`` -> per-method dicts.

    A name is a sampler's, or a study's label of a variant (``deimos-tau0.3:threshold=0.3``).
    """
    out: dict[str, dict[str, Any]] = {}
    for word in words:
        name, sep, pairs = word.partition(":")
        if not sep or not name.strip():
            _fail(f"sampler argument {word!r}: use sampler:k=v,... (or label:k=v,... for a "
                  "study's variant), e.g. deimos:threshold=0.6")
        out.setdefault(name.strip(), {}).update(parse_setting_pairs([pairs],
                                                                    "sampler argument"))
    return out


def parse_names(words: Sequence[str]) -> tuple[str, ...]:
    """``["uniform,deimos", "cl"]`` -> ``("uniform", "deimos", "cl")``."""
    return tuple(n for w in words for n in _items(w.split(","), "names", w))


def parse_seeds(words: Sequence[str] | str) -> tuple[int, ...]:
    """``"0-29"``, ``"0,3,7"`` or ``"0-4,10"`` (or such words) -> distinct non-negative seeds."""
    text = words if isinstance(words, str) else ",".join(words)
    seeds: list[int] = []
    for part in _items(text.split(","), "seeds", text):
        lo, sep, hi = part.partition("-")
        try:
            first, last = (int(lo), int(hi)) if sep else (int(lo), int(lo))
        except ValueError:
            _fail(f"seeds {text!r}: {part!r} is not an int or a range a-b")
        if last < first:
            _fail(f"seeds {text!r}: the range {part!r} is reversed (write {last}-{first})")
        seeds += range(first, last + 1)
    if not seeds or any(s < 0 for s in seeds) or len(set(seeds)) != len(seeds):
        _fail(f"seeds {text!r} must name distinct non-negative ints")
    return tuple(seeds)


def _spec(nargs: int | str, metavar: str, parse: Callable[[list[str]], Any],
          kind: type, show: Callable[[Any], list[str]]) -> PrimitiveConstructorSpec:
    return PrimitiveConstructorSpec(nargs=nargs, metavar=metavar, instance_from_str=_cli(parse),
                                    is_instance=lambda x: isinstance(x, kind),
                                    str_from_instance=show)


EnvSteps = Annotated[int, _spec(1, "N", lambda w: parse_env_steps(w[0]), int,
                                lambda x: [str(x)])]
"""A budget of env-steps, ``3e6`` on the command line."""

Cells = Annotated[tuple[tuple[str, float], ...],
                  _spec(1, "TERRAIN:T,...", lambda w: parse_cells(w[0]), tuple,
                        lambda x: [",".join(f"{t}:{p:g}" for t, p in x)])]
"""Evaluation cells, ``medium:2,hard:0.5`` on the command line ("" or none: every cell)."""

SettingPairs = Annotated[dict[str, Any],
                         _spec("*", "K=V", lambda w: parse_setting_pairs(w), dict,
                               lambda x: [f"{k}={v!r}" for k, v in x.items()])]
"""Keyword settings, ``threshold=0.6 num_candidates=64`` on the command line."""

ScalePairs = Annotated[dict[str, float],
                       _spec("*", "K=V", lambda w: parse_setting_pairs(w, "scale"), dict,
                             lambda x: [f"{k}={v!r}" for k, v in x.items()])]
"""Named numbers, ``orientation=-2.5`` on the command line (checked where they are used)."""

SamplerArgs = Annotated[dict[str, dict[str, Any]],
                        _spec("*", "METHOD:K=V,...", parse_sampler_args, dict,
                              lambda x: [f"{n}:" + ",".join(f"{k}={v!r}" for k, v in kw.items())
                                         for n, kw in x.items()])]
"""Hyper-parameters per sampler (or a study's labelled variant), ``deimos:threshold=0.6
cl:step=0.2`` on the command line."""

Names = Annotated[tuple[str, ...], _spec("+", "NAME[,NAME...]", parse_names, tuple,
                                          lambda x: [",".join(x)])]
"""Names, comma- or space-separated on the command line."""

Seeds = Annotated[tuple[int, ...], _spec("+", "SEEDS", parse_seeds, tuple,
                                         lambda x: [",".join(map(str, x))])]
"""Seeds: a range ``0-29``, a list ``0,3,7`` or both on the command line."""
