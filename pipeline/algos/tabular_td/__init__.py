"""The pieces of tabular TD learning on the QMaze (or a gymnasium toy-text env) that its recipe chains: the
config and its presets, the task (layout, transition table, TorchRL env), the episode log, the summary entry,
the pictures and the report.

Three presets. ``solve`` (the default) learns the policy of the fewest expected steps to the exit:
gamma 1 (the stochastic shortest path, :mod:`pipeline.tabular.ssp`; toy-text 0.99), optimistic initial
values (the largest reward of the MDP, less the Manhattan distance to the exit on the maze) and Dyna-Q with 8
planning updates per real step on a learned outcome-count model, the first replaying the env's path backward.
``coursework`` is the coursework report's Fig 2.1 setting (alpha 0.1, gamma 0.9, epsilon decayed 0.999 per
episode, 2,000 episodes, sizes 15-40), under which the optimum itself does not head for the exit (the report
says why, with numbers);
``fig2.2`` is its Fig 2.2 (alpha 0.01, gamma 0.8, 2,000 episodes at sizes 15 and 20, 500 at 30 and 40).
Both coursework presets print the report's own figures (:data:`REPORT_FIGURES`) beside ours and what the
exploration costs, exactly.

The chain and its loop are written out in ``recipes/qmaze_tabular.py``, on two engines that run the same
learner (B agents sharing one table): ``collector`` (the TorchRL chain: env -> Collector -> TD loss -> SGD ->
logger, then Dyna's planning loss; every rule) and ``fused`` (:class:`~pipeline.tabular.engine.TabularEngine`,
Q-learning with its options on any finite MDP, tested equal to the chain).

    >>> config_for("coursework").gamma
    0.9
"""

from pipeline.algos.tabular_td.config import (  # noqa: F401
    ENGINES,
    MAX_SIZE,
    PROGRESS,
    RECIPE,
    Config,
    at_size,
    command_line_defaults,
    config_for,
    engine_of,
    learner_of,
    replays,
    resumed,
    solves_every,
    validate,
)
from pipeline.algos.tabular_td.exploration import (  # noqa: F401
    UNDISCOUNTED,
    epsilon_greedy,
    exploration_of,
    one_action_mdp,
    policy_figures,
)
from pipeline.algos.tabular_td.presets import PRESETS, REPORT_FIGURE_NAMES, REPORT_FIGURES  # noqa: F401
from pipeline.algos.tabular_td.report import (  # noqa: F401
    capped_text,
    render_path,
    report,
    report_beside,
    save_outputs,
    steps_text,
    summarize,
    why_gamma,
    why_steps,
)
from pipeline.algos.tabular_td.task import (  # noqa: F401
    EpisodeLog,
    Task,
    entry_of,
    initial_table,
    initial_value,
    make_task,
    prepare,
    tasks_left,
)
