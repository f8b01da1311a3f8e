"""A claim as data (:class:`Row`: id, where, text, the document's number, what is measured, the rule) and
:func:`judge`, which turns a row and its measurement into an entry. Both documents' rows use them."""

from __future__ import annotations

import statistics
from dataclasses import dataclass

from pipeline.analysis.claims import claim, spearman


@dataclass(frozen=True)
class Row:
    id: str
    where: str
    text: str
    document: float | list | None
    measure: str
    rule: str
    why: str = ""
    interval: tuple | None = None
    support: tuple | None = None  # the values the statistic can take (predict: an interval beyond it judges nothing)


def judge(row: Row, m: dict | None) -> dict:
    """One entry: the row's rule applied to its measurement ``m`` (``values``, ``x`` / ``y`` or ``measured``)."""
    m = m or {}
    values = m.get("values")
    why = "; ".join(w for w in (row.why, m.get("note", "")) if w)
    if row.rule in ("untestable", "not_comparable", "by_construction"):
        shown = statistics.mean(values) if values else spearman(m["x"], m["y"])[0] if m.get("x") else m.get("measured")
        return claim(row.id, row.where, row.text, row.document, shown, row.rule, why=why, n=len(values or []) or None)
    if row.rule == "trend" and m.get("x"):
        return claim(row.id, row.where, row.text, row.document, rule="trend", why=why, x=m["x"], y=m["y"])
    if values:
        return claim(
            row.id, row.where, row.text, row.document, rule=row.rule, why=why, values=values, support=row.support
        )
    if "measured" in m:
        interval, n = m.get("interval", row.interval), m.get("n", 1)
        return claim(row.id, row.where, row.text, row.document, m["measured"], row.rule, interval, why, n=n)
    return claim(row.id, row.where, row.text, row.document, None, "untestable", why="no run measured it")
