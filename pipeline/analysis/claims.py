"""A document's claims judged by measurement: one entry per claim, its verdict from a rule with a stated error rate.

An entry is plain JSON: ``{"id", "where", "claim", "document", "measured", "interval", "rule", "n", "budget",
"verdict", "why"}``, plus the raw numbers its rule reads (``values``, or ``x`` and ``y``). :func:`verdict` recomputes
the verdict from the entry alone, so a reader (or a test) can check every one, and moving a number moves it.

Statistical rules (each needs ``n >= MIN_RUNS`` independent runs behind it, else ``inconclusive``):

- ``predict``: a single-run number of the document against our runs. ``values`` are our per-seed numbers; the
  normal-theory 95% prediction interval for one new run, ``mean +- t(0.975, n-1) * s * sqrt(1 + 1/n)``, must hold
  the document's number. A true claim fails it about 5% of the time (if the runs are roughly normal). With a
  ``support`` (the values the statistic can take: ``[0, 500]`` for a CartPole-v1 return), an interval that leaves
  it says the runs are too far from normal for it to mean what it says: clipped to the support, a document's number
  inside it is ``inconclusive`` (an interval of episode lengths reaching below 0 would "reproduce" almost any
  number), outside it ``not reproduced`` (even that spread does not reach it).
- ``within``: the document's number inside ``interval``, a 95% confidence interval of our statistic (``why`` says
  which: a bootstrap over episodes, a Wilson interval of a share).
- ``in_range``: ``document`` is a range ``[lo, hi]`` the document states; reproduced when our 95% interval lies
  inside it, not reproduced when it lies wholly outside, inconclusive when it straddles an end.
- ``at_least`` / ``at_most``: against the bound ``document``, by our 95% ``interval``: reproduced when the whole
  interval is on the claimed side, not reproduced when it is wholly on the other, inconclusive otherwise.
- ``direction``: a claim of the sign of an effect (``document`` is ``+1`` or ``-1``). With ``values`` (per-run
  effects, paired by seed) a two-sided one-sample t-test at 0.05; without, the 95% ``interval`` of the effect.
  Significant on the document's side: reproduced; significant on the other: not reproduced; else inconclusive.
- ``trend``: a monotone trend over configurations: Spearman's rho of ``x`` and ``y`` and its p-value (scipy),
  judged as ``direction`` is.

Rules without a statistical verdict (never counted as reproduced or not):

- ``exact``: a deterministic computation (the same for every seed): ``measured`` inside ``interval``, the
  document's rounding. Counted, with ``n`` 1: there is no noise to need more runs.
- ``check``: a check of our own code (its setup tests, determinism): ``check passed`` / ``check failed``.
- ``not_comparable``: the document computes a different statistic (``why`` says how).
- ``by_construction``: the claim holds by how the code is built (``why`` says where), so measuring it tests nothing.
- ``untestable``: the claim cannot be measured here (``why`` says why); ``measured`` may still be reported.

An entry's ``budget`` is ``full`` (the document's settings), ``quick`` or ``smoke``: only ``full`` entries count
(:func:`counts`), and :func:`pipeline.reproduction.page.markdown` prints the others apart as provisional.

    >>> e = claim("t1", "Fig 1", "ten steps", 10.0, rule="predict", values=[8.0, 8.2, 8.4, 8.6, 8.8])
    >>> e["verdict"], e["n"]
    ('not reproduced', 5)
    >>> verdict({**e, "values": [8.0, 8.5, 9.0, 9.2, 9.4]})
    'reproduced'
    >>> verdict({**e, "values": [8.0, 10.0]})
    'inconclusive'
"""

from __future__ import annotations

import math
import statistics
from collections.abc import Sequence

from scipy.stats import spearmanr, t, ttest_1samp

MIN_RUNS = 5
ALPHA = 0.05
STATISTICAL = ("predict", "within", "in_range", "at_least", "at_most", "direction", "trend")
RULES = (*STATISTICAL, "exact", "check", "not_comparable", "by_construction", "untestable")
COUNTED = ("reproduced", "not reproduced", "inconclusive")
VERDICTS = (*COUNTED, "not testable", "not comparable", "by construction", "check passed", "check failed")
BUDGETS = ("full", "quick", "smoke")
_FIXED = {"untestable": "not testable", "not_comparable": "not comparable", "by_construction": "by construction"}


def _number(x) -> float | None:
    return None if x is None or (isinstance(x, float) and math.isnan(x)) else float(x)


def _inside(x: float | None, interval) -> bool:
    lo, hi = (_number(v) for v in interval)
    return x is not None and (lo is None or lo <= x) and (hi is None or x <= hi)


def prediction_interval(values: Sequence[float]) -> list[float]:
    """The normal-theory 95% prediction interval for one new run from ``values`` (``n >= 2``)."""
    n, m = len(values), statistics.mean(values)
    half = t.ppf(0.975, n - 1) * statistics.stdev(values) * math.sqrt(1 + 1 / n)
    return [m - half, m + half]


def mean_interval(values: Sequence[float]) -> list[float]:
    """The t 95% confidence interval of the mean of ``values`` (``n >= 2``)."""
    n, m = len(values), statistics.mean(values)
    half = t.ppf(0.975, n - 1) * statistics.stdev(values) / math.sqrt(n)
    return [m - half, m + half]


def _side(sign: float, interval) -> str:
    """Which side of 0 a 95% interval lies on, against the claimed sign."""
    lo, hi = (_number(v) for v in interval)
    if lo is None or hi is None:
        return "not testable"
    if (lo > 0 and sign > 0) or (hi < 0 and sign < 0):
        return "reproduced"
    if (lo > 0 and sign < 0) or (hi < 0 and sign > 0):
        return "not reproduced"
    return "inconclusive"


def _significant(sign: float, effect: float, p: float) -> str:
    if math.isnan(p) or p >= ALPHA or effect == 0:
        return "inconclusive"
    return "reproduced" if effect * sign > 0 else "not reproduced"


def t_test(values: Sequence[float]) -> tuple[float, float]:
    """The mean of ``values`` and the two-sided p-value of a one-sample t-test against 0 (0 when every value is the
    same non-zero number, 1 when they are all 0)."""
    m = statistics.mean(values)
    if len(set(values)) == 1:
        return m, 1.0 if m == 0 else 0.0
    return m, float(ttest_1samp(values, 0.0).pvalue)


def spearman(x: Sequence[float], y: Sequence[float]) -> tuple[float, float]:
    """Spearman's rho of ``x`` and ``y`` and its p-value (nan when either is constant)."""
    if len(set(x)) < 2 or len(set(y)) < 2:
        return math.nan, math.nan
    r = spearmanr(x, y)
    return float(r.statistic), float(r.pvalue)


def _runs(entry: dict) -> int:
    """The independent runs behind an entry: its own ``values`` or ``x`` where it carries them, else ``n``."""
    if entry["rule"] == "trend":
        return len(entry["x"])
    if entry["rule"] in ("predict", "direction") and entry.get("values") is not None:
        return len(entry["values"])
    return int(entry.get("n") or 0)


def clipped(interval, support) -> tuple[list[float], bool]:
    """``interval`` cut to ``support`` (``[lo, hi]``, an end ``None``: unbounded), and whether it reached beyond it."""
    lo, hi = -math.inf if support[0] is None else support[0], math.inf if support[1] is None else support[1]
    return [max(interval[0], lo), min(interval[1], hi)], interval[0] < lo or interval[1] > hi


def _statistical(entry: dict, rule: str, doc, got) -> str:
    if rule == "predict":
        interval, support = prediction_interval(entry["values"]), entry.get("support")
        cut, beyond = clipped(interval, support) if support is not None else (interval, False)
        if beyond:  # the runs are too far from normal: inside the interval cut to what is possible proves nothing
            return "inconclusive" if _inside(doc, cut) else "not reproduced"
        return "reproduced" if _inside(doc, interval) else "not reproduced"
    if rule == "within":
        return "reproduced" if _inside(doc, entry["interval"]) else "not reproduced"
    if rule == "trend":
        rho, p = spearman(entry["x"], entry["y"])
        return _significant(doc, rho, p)
    if rule == "direction":
        if entry.get("values"):
            return _significant(doc, *t_test(entry["values"]))
        return _side(doc, entry["interval"])
    lo, hi = (_number(v) for v in entry["interval"])
    if lo is None or hi is None:
        return "not testable"
    if rule == "in_range":
        a, b = (float(v) for v in entry["document"])
        return "reproduced" if a <= lo and hi <= b else "not reproduced" if hi < a or lo > b else "inconclusive"
    return _side(+1 if rule == "at_least" else -1, [lo - doc, hi - doc])


def verdict(entry: dict) -> str:
    """The verdict that ``entry``'s rule gives for its numbers (the entry alone decides it)."""
    rule = entry["rule"]
    if rule not in RULES:
        raise ValueError(f"rule must be one of {RULES}, got {rule!r}")
    if rule in _FIXED:
        return _FIXED[rule]
    got = _number(entry.get("measured"))
    if rule in ("exact", "check"):
        ok = _inside(got, entry["interval"])
        return (
            ("reproduced" if ok else "not reproduced") if rule == "exact" else f"check {'passed' if ok else 'failed'}"
        )
    doc = entry.get("document") if rule == "in_range" else _number(entry.get("document"))
    if got is None or doc is None:
        return "not testable"
    if _runs(entry) < MIN_RUNS:
        return "inconclusive"
    return _statistical(entry, rule, doc, got)


def claim(
    id: str,
    where: str,
    text: str,
    document,
    measured=None,
    rule: str = "untestable",
    interval: Sequence | None = None,
    why: str = "",
    n: int | None = None,
    values: Sequence[float] | None = None,
    x: Sequence[float] | None = None,
    y: Sequence[float] | None = None,
    budget: str = "full",
    support: Sequence | None = None,
) -> dict:
    """One entry, its verdict computed by :func:`verdict`. ``values`` (``predict``, ``direction``) or ``x`` and
    ``y`` (``trend``) fill ``measured``, ``interval`` and ``n`` from themselves; ``support``: the values the
    statistic can take (``predict``)."""
    extra: dict = {} if support is None else {"support": [_number(support[0]), _number(support[1])]}
    if values is not None:
        values = [float(v) for v in values if _number(v) is not None]
        extra["values"] = values
        n = len(values)
        if values:
            measured = statistics.mean(values)
            if len(values) >= 2:
                interval = prediction_interval(values) if rule == "predict" else mean_interval(values)
        if rule == "direction" and values:
            extra["p"] = t_test(values)[1]
    if x is not None and y is not None:
        extra.update(x=[float(v) for v in x], y=[float(v) for v in y])
        n = len(extra["x"])
        measured, extra["p"] = spearman(extra["x"], extra["y"])
    if "p" in extra:
        extra["p"] = _number(extra["p"])
    if isinstance(measured, float):
        measured = _number(measured)  # JSON has no nan: an unmeasured number is null
    entry = {
        "id": id,
        "where": where,
        "claim": text,
        "document": document,
        "measured": measured,
        "interval": None if interval is None else [_number(interval[0]), _number(interval[1])],
        "rule": rule,
        "n": n,
        "budget": budget,
        "why": why,
        **extra,
    }
    entry["verdict"] = verdict(entry)
    if rule == "predict" and support is not None and entry["interval"] and clipped(entry["interval"], support)[1]:
        lo, hi = (f"{x:,g}" for x in clipped([-math.inf, math.inf], extra["support"])[0])
        note = f"our runs' interval leaves the possible range [{lo}, {hi}]: judged on the interval clipped to it"
        entry["why"] = f"{why}; {note}" if why else note
    return entry


def tagged(entries: list[dict], budget: str) -> list[dict]:
    """The entries marked with the budget they were measured at."""
    if budget not in BUDGETS:
        raise ValueError(f"budget must be one of {BUDGETS}, got {budget!r}")
    return [{**e, "budget": budget} for e in entries]


def counts(entries: list[dict]) -> dict:
    """Verdicts of the full-budget entries (quick and smoke ones are provisional and count nothing)."""
    full = [e for e in entries if e.get("budget", "full") == "full"]
    return {v: sum(e["verdict"] == v for e in full) for v in VERDICTS}


def headline(entries: list[dict]) -> str:
    """One line: how many full-budget claims each verdict has, and how many provisional ones are left out."""
    c, full = counts(entries), sum(e.get("budget", "full") == "full" for e in entries)
    said = ", ".join(f"{c[v]} {v}" for v in VERDICTS if c[v] or v in COUNTED)
    return f"{full} claims at the document's budget: {said}; {len(entries) - full} provisional (not counted)."
