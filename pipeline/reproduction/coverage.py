"""Every number of a document accounted for: in a claim that is judged, or in a list of numbers that are not claims.

A document's numbers are read from its text (:func:`numbers`: every decimal in it, ``\\pm18`` included, but not
the digits of a name such as ``exp01`` or ``CartPole-v1``). A :class:`Cover` is a quote of the document (verbatim, or a
regular expression) with either the ids of the entries that judge what it says, or the reason its
numbers are not claims (a setting, a citation's page, a list marker). :func:`problems` lists every number no cover
holds, every quote the document does not contain, every id no entry has and every entry no cover names: the
coverage test asks for none, so a claim cannot be dropped from the judged entries, nor a number skipped, silently.

The two documents are committed as ``docs/reproduction/sources/`` (the text the covers quote).

    >>> [n.text for n in numbers("random gets $22\\\\pm18$ in exp02 on CartPole-v1, 0.5 * theta")]
    ['22', '18', '0.5']
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

SOURCES = Path(__file__).resolve().parents[2] / "docs" / "reproduction" / "sources"
_NUMBER = re.compile(r"(?:(?<=\\pm)|(?<![A-Za-z_\d.]))\d+(?:,\d{3}(?!\d))*(?:\.\d+)?(?:e-?\d+)?")


@dataclass(frozen=True)
class Number:
    text: str
    start: int
    end: int
    line: int


@dataclass(frozen=True)
class Cover:
    """``quote``: a passage of the document's text, verbatim (``pattern``: a regular expression instead; each match
    covers the numbers inside it); ``ids``: the entries that judge it; ``reason``: why its numbers are not claims
    (given instead of ``ids``)."""

    quote: str
    ids: tuple[str, ...] = ()
    reason: str = ""
    pattern: bool = False


def source(document: str) -> str:
    """The committed text of ``document`` (``lecture`` or ``coursework``)."""
    return (SOURCES / f"{document}.txt").read_text(encoding="utf-8")


def numbers(text: str) -> list[Number]:
    return [Number(m.group(), m.start(), m.end(), text.count("\n", 0, m.start()) + 1) for m in _NUMBER.finditer(text)]


def _spans(text: str, cover: Cover) -> list[tuple[int, int]]:
    quote = cover.quote if cover.pattern else re.escape(cover.quote)
    return [(m.start(), m.end()) for m in re.finditer(quote, text, flags=re.MULTILINE)]


def problems(text: str, covers: list[Cover], entry_ids: set[str]) -> list[str]:
    """What keeps the covers from accounting for every number of ``text`` and every entry (empty when they do)."""
    out, spans = [], []
    for c in covers:
        found = _spans(text, c)
        if not found:
            out.append(f"quote not in the document: {c.quote!r}")
        if bool(c.ids) == bool(c.reason):
            out.append(f"give ids or a reason, not both or neither: {c.quote!r}")
        out += [f"no entry {i!r} (quote {c.quote!r})" for i in c.ids if i not in entry_ids]
        spans += found
    for n in numbers(text):
        if not any(a <= n.start and n.end <= b for a, b in spans):
            line = text.splitlines()[n.line - 1].strip()
            out.append(f"line {n.line}: {n.text} is in no cover: {line[:100]!r}")
    named = {i for c in covers for i in c.ids}
    out += [f"entry {i!r} is named by no cover" for i in sorted(entry_ids - named)]
    return out
