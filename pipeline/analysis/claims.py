"""A document's claims judged by measurement: one entry per claim, its verdict from a rule that can fail.

An entry is plain JSON: ``{"id", "where", "claim", "document", "measured", "interval", "rule", "verdict",
"why"}``. ``rule`` names how the verdict follows from the numbers, and :func:`verdict` recomputes it from the entry
alone, so a reader (or a test) can check every verdict, and flipping a number flips it:

- ``within``: the document's number lies inside ``interval`` (the range our seeds give, or a confidence interval:
  ``why`` says which).
- ``sign``: ``measured`` has the sign the document states (``document`` is ``+1`` or ``-1``).
- ``at_least`` / ``at_most``: ``measured`` is at least / at most ``document``.
- ``in_range``: ``measured`` lies inside ``interval``, the range the document states ("15-30").
- ``untestable``: the claim cannot be measured here (``why`` says why); ``measured`` may still be reported.

    >>> e = claim("t1", "Fig 1", "ten steps", 10.0, 9.5, rule="within", interval=[8.0, 9.9], why="range of 3 seeds")
    >>> e["verdict"]
    'not reproduced'
    >>> verdict({**e, "interval": [8.0, 10.5]})
    'reproduced'
"""

from __future__ import annotations

import math
from collections.abc import Sequence

RULES = ("within", "in_range", "sign", "at_least", "at_most", "untestable")
VERDICTS = ("reproduced", "not reproduced", "not testable")


def _number(x) -> float | None:
    return None if x is None or (isinstance(x, float) and math.isnan(x)) else float(x)


def verdict(entry: dict) -> str:
    """The verdict that ``entry``'s rule gives for its numbers."""
    rule, doc, got = entry["rule"], _number(entry.get("document")), _number(entry.get("measured"))
    if rule not in RULES:
        raise ValueError(f"rule must be one of {RULES}, got {rule!r}")
    if rule == "untestable":
        return "not testable"
    if rule in ("within", "in_range"):
        lo, hi = entry["interval"]
        x = doc if rule == "within" else got
        ok = x is not None and lo is not None and hi is not None and lo <= x <= hi
    elif got is None or doc is None:
        return "not testable"
    elif rule == "sign":
        ok = got * doc > 0
    elif rule == "at_least":
        ok = got >= doc
    else:
        ok = got <= doc
    return "reproduced" if ok else "not reproduced"


def claim(
    id: str, where: str, text: str, document, measured, rule: str, interval: Sequence | None = None, why: str = ""
) -> dict:
    """One entry, its verdict computed by :func:`verdict`."""
    entry = {
        "id": id,
        "where": where,
        "claim": text,
        "document": document,
        "measured": measured,
        "interval": None if interval is None else [float(interval[0]), float(interval[1])],
        "rule": rule,
        "why": why,
    }
    entry["verdict"] = verdict(entry)
    return entry


def seed_range(values: Sequence[float]) -> list[float]:
    """``[min, max]`` of the values our seeds gave: the interval a single run of the document is held against."""
    return [float(min(values)), float(max(values))]


def counts(entries: list[dict]) -> dict:
    return {v: sum(e["verdict"] == v for e in entries) for v in VERDICTS}


def markdown(entries: list[dict]) -> str:
    """The claims as a table: where, the claim, the document's number, ours, the interval, the verdict, why."""

    def fmt(x):
        if x is None:
            return "-"
        if isinstance(x, float):
            return f"{x:,.4g}" if abs(x) < 1e5 else f"{x:,.0f}"
        return str(x)

    lines = [
        "| id | where | claim | document | measured | interval | verdict | why |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for e in entries:
        interval = "-" if e["interval"] is None else f"[{fmt(e['interval'][0])}, {fmt(e['interval'][1])}]"
        lines.append(
            f"| {e['id']} | {e['where']} | {e['claim']} | {fmt(e['document'])} | {fmt(e['measured'])} | "
            f"{interval} | **{e['verdict']}** | {e['why']} |"
        )
    c = counts(entries)
    lines.append(
        f"\n{len(entries)} claims: {c['reproduced']} reproduced, {c['not reproduced']} not reproduced, "
        f"{c['not testable']} not testable."
    )
    return "\n".join(lines)
