"""The pieces of A2C that its recipe chains: the config and its checks, the models (with the compile
fallback), the optimiser, the learning-rate schedule, the checkpoint, the summary, the report and plots.

The chain itself (env -> Collector -> GAE -> A2CLoss -> optimiser -> logger) and its loop are written out in
``recipes/a2c_cartpole.py``; everything else that trains A2C runs that recipe as a command
(:func:`pipeline.run.launch.run_recipe`).

    >>> config_for("Pendulum-v1").optimizer
    'adam'
"""

from pipeline.algos.a2c.config import (  # noqa: F401
    ENV_DEFAULTS,
    PRESETS,
    RECIPE,
    Config,
    budget,
    budget_frames,
    budget_text,
    config_for,
    lr_at,
    resumed_config,
    validate,
)
from pipeline.algos.a2c.parts import (  # noqa: F401
    compile_networks,
    make_models,
    make_optimizer,
    make_reward_scaling,
    prepare,
    set_lr,
)
from pipeline.algos.a2c.report import (  # noqa: F401
    load_actor,
    plot_curves,
    read_summary,
    report,
    summarize,
)
