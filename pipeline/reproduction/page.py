"""A reproduction's page as a pure rendering of its ``claims.json``: :func:`render` (the whole page, as
``report.md`` and ``docs/reproduction/<document>.md``) and :func:`maze_block` (the Task 1-2 entries that
docs/reproduction/maze.md shows between its markers).

``claims.json`` is ``{"document", "budget", "command", "seed", "minutes", "machine", "commands", "notes",
"entries"}``: ``notes`` is the markdown the document's own tables need (Fig 9 beside ours, the policies), written
when the run ends; every verdict is in ``entries``.
"""

from __future__ import annotations

import atexit
import json
import os
import platform
import time
from pathlib import Path

from pipeline.analysis.claims import headline
from pipeline.run.rundir import write_json

TITLES = {"coursework": "The coursework report", "lecture": "The lecture"}
MAZE_BEGIN = "<!-- claims: rendered from coursework.claims.json (pipeline.reproduction.page.maze_block) -->"
MAZE_END = "<!-- /claims -->"
RULES = (
    "Every verdict follows from its entry's rule, and `pipeline.analysis.claims.verdict` recomputes it from the "
    "entry alone (rules and their error rates: `pipeline/analysis/claims.py`). A single-run number of the "
    "document is held against the 95% normal-theory prediction interval of one new run from our seeds "
    "(`predict`); a claim of direction is reproduced only when a test at 0.05 (or a 95% interval) is on its "
    "side (`direction`, `trend`); an entry with fewer than 5 independent runs behind it is `inconclusive`. A "
    "statistic the document computes differently is `not comparable`, a claim true by construction is marked "
    "so, and neither is counted."
)
BUDGETS = {
    "full": "The document's own settings and budgets.",
    "quick": "**Reduced budgets (--quick)**: every verdict below is provisional and none is counted.",
    "smoke": "**A smoke run (--smoke)**: the smallest budgets through every step; its verdicts judge nothing.",
}


def _fmt(x) -> str:
    if x is None:
        return "-"
    if isinstance(x, list):
        return "[" + ", ".join(_fmt(v) for v in x) + "]"
    if isinstance(x, float):
        return f"{x:,.4g}" if abs(x) < 1e5 else f"{x:,.0f}"
    return str(x)


def _table(entries: list[dict]) -> list[str]:
    lines = [
        "| id | where | claim | document | measured | interval | n | rule | verdict | why |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for e in entries:
        lines.append(
            f"| {e['id']} | {e['where']} | {e['claim']} | {_fmt(e['document'])} | {_fmt(e['measured'])} | "
            f"{_fmt(e['interval'])} | {_fmt(e.get('n'))} | {e['rule']} | **{e['verdict']}** | {e['why']} |"
        )
    return lines


def markdown(entries: list[dict]) -> str:
    """The claims as tables: the full-budget ones with the headline, then the provisional ones apart."""
    full = [e for e in entries if e.get("budget", "full") == "full"]
    rest = [e for e in entries if e.get("budget", "full") != "full"]
    lines = _table(full) if full else ["No claim was measured at the document's budget."]
    lines.append(f"\n{headline(entries)}")
    if rest:
        budgets = sorted({e["budget"] for e in rest})
        lines += [
            "",
            f"### Provisional ({' and '.join(budgets)} budget): not counted",
            "",
            "Measured below the document's budget: these verdicts say where a full run may land, and judge nothing.",
            "",
            *_table(rest),
        ]
    return "\n".join(lines)


def machine() -> str:
    """This machine in a few words (the page states where its numbers were measured)."""
    return f"{platform.system()} {platform.machine()}, {os.cpu_count()} CPU cores, Python {platform.python_version()}"


def render(payload: dict) -> str:
    """The page of a reproduction, from its ``claims.json`` alone."""
    lines = [
        f"# {TITLES[payload['document']]}, reproduced ({payload['budget']} run)",
        "",
        f"Made by `{payload['command']}` (seed {payload['seed']}) in {payload['minutes']:.1f} minutes on "
        f"{payload['machine']}. {BUDGETS[payload['budget']]}",
        "",
        RULES,
        "",
        "## The commands",
        "",
        *[f"- `{c}`" for c in payload["commands"]],
        "",
        payload.get("notes", "").rstrip(),
        "",
        "## Every claim",
        "",
        markdown(payload["entries"]),
        "",
    ]
    return "\n".join(lines)


def maze_block(payload: dict) -> str:
    """The Task 1-2 entries of a coursework ``claims.json``, between the markers maze.md holds them in."""
    entries = [e for e in payload["entries"] if e["where"].startswith(("Task 1", "Task 2"))]
    return "\n".join([MAZE_BEGIN, "", markdown(entries), "", MAZE_END])


class WallClock:
    """The run's wall time over every invocation: a resumed run adds its own to what ``wall.json`` holds, and each
    invocation writes its total there as it exits (an invocation killed with SIGKILL loses its own minutes)."""

    def __init__(self, path: Path, resumed: bool) -> None:
        self.path, self.t0 = path, time.perf_counter()
        self.before = json.loads(path.read_text())["minutes"] if resumed and path.exists() else 0.0
        atexit.register(self.save)

    def minutes(self) -> float:
        return self.before + (time.perf_counter() - self.t0) / 60

    def save(self) -> None:
        write_json(self.path, {"minutes": self.minutes()})
