"""The coursework report's numbers and claims, judged against the summaries of the runs that reproduce them.

The claims are rows of data (:data:`ROWS`: id, where, text, the report's number, what is measured, the rule);
the runs' summaries become measurements (:func:`maze_measurements`, :func:`a2c_measurements`) and
:func:`coursework_claims` judges every row on them. The report's own figures live as data too (the maze's
Fig 2.1 / 2.2 in :data:`pipeline.algos.tabular_td.REPORT_FIGURES`, Fig 5, Fig 6's v0 row and Fig 9 here).

    >>> FIG5[0]["mean_reward"], FIG5[0]["num_envs"]
    (140.426, 24)
"""

from __future__ import annotations

from pipeline.reproduction.coursework.a2c import a2c_measurements
from pipeline.reproduction.coursework.figures import FIG5, FIG6_V0, FIG9, fig9_table, notes
from pipeline.reproduction.coursework.maze import maze_measurements
from pipeline.reproduction.coursework.table import ROWS, Row, coursework_claims, judge

__all__ = [
    "FIG5",
    "FIG6_V0",
    "FIG9",
    "ROWS",
    "Row",
    "a2c_measurements",
    "coursework_claims",
    "fig9_table",
    "judge",
    "maze_measurements",
    "notes",
]
