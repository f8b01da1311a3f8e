"""The maze learner's three presets (``solve``, ``coursework``, ``fig2.2``: the values the command line starts
from, see :func:`~pipeline.algos.tabular_td.config.config_for`) and the coursework report's own figures that the
two coursework presets print beside ours."""

from __future__ import annotations

from typing import Any

PRESETS: dict[str, dict[str, Any]] = {
    "solve": {
        "sizes": (40,),
        "episodes": 500,
        "episodes_per_side": 20,  # a size's budget: max(episodes, 20 x size) (size 100's layouts needed 500-2,000)
        "toy_text_episodes": 2000,
        "gamma": 1.0,  # the stochastic shortest path: the fewest steps at every size (docs/reproduction/maze.md)
        "toy_text_gamma": 0.99,  # FrozenLake's steps are free, so gamma 1 has no optimum there
        "alpha": 0.1,
        "optimistic": True,
        # the largest reward less the Manhattan distance: as fast at 40 and 100, faster at 200 on 4 of 5 layouts,
        # and at 300 the flat start was still improper after 6,000 episodes (docs/reproduction/maze.md)
        "optimism": "manhattan",
        "toy_text_optimism": "flat",
        "planning": 8,
        # each env's path of the block replayed backward by its first planning update a step: 4-50% fewer frames
        # to the aims at 100 and 200 at the same cost a frame (docs/reproduction/maze.md)
        "replay": True,
        "toy_text_replay": False,
        # every 8 blocks the table set to the learned model's exact optimum: at 200-500 a dead end's cost reaches
        # its entrance at once instead of counting down over thousands of updates (docs/reproduction/maze.md)
        "solve_every": 8,
        "toy_text_solve_every": 0,
        # optimism explores; epsilon 1.0 made every env's first episode a random walk (size 40: 2.1M steps for
        # 500 episodes against 0.26M at 0.5, the same exact policy; 0.3 and 0.1 fail at size 100 in 500 episodes:
        # docs/reproduction/maze.md, "Epsilon")
        "eps_init": 0.5,
        "toy_text_eps_init": 1.0,
    },
    "coursework": {
        "sizes": (15, 20, 30, 40),
        "episodes": 2000,
        "toy_text_episodes": 2000,
        "gamma": 0.9,
        "alpha": 0.1,
        "optimistic": False,
        "optimism": "flat",
        "planning": 0,
        "replay": False,
        "solve_every": 0,
        "eps_init": 1.0,
    },
    # the report's Fig 2.2 ran 2,000 episodes at sizes 15 and 20, 500 at 30 and 40: a size's budget, else "episodes"
    "fig2.2": {
        "sizes": (15, 20, 30, 40),
        "episodes": 500,
        "size_episodes": {15: 2000, 20: 2000},
        "toy_text_episodes": 2000,
        "gamma": 0.8,
        "alpha": 0.01,
        "optimistic": False,
        "optimism": "flat",
        "planning": 0,
        "replay": False,
        "solve_every": 0,
        "eps_init": 1.0,
    },
}
# The coursework report's tables, per preset and size: (average time steps per episode, average rewards per
# episode, training time in seconds), over its training episodes (Fig 2.1: 2,000 each; Fig 2.2: 2,000 at sizes 15
# and 20, 500 at 30 and 40), one agent, no episode cap.
REPORT_FIGURES = {
    "coursework": {
        15: (28.519, 132.506, 16.68),
        20: (43.891, 257.7375, 31.06),
        30: (79.324, 638.112, 86.48),
        40: (113.7745, 1227.969, 376.33),
    },
    "fig2.2": {
        15: (57.71, 42.42, 37.06),
        20: (56.15, 220.70, 178.76),
        30: (8816.48, -34227.82, 589.52),
        40: (41764.41, -163114.16, 10912.74),
    },
}
REPORT_FIGURE_NAMES = {"coursework": "Fig 2.1", "fig2.2": "Fig 2.2"}
