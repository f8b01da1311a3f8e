"""The pieces of DQN and Double DQN that their recipe chains: the config and its checks (the replay buffer's
memory included), TorchRL's Q actor, epsilon-greedy policy, loss, target updater and replay buffer, the
checkpoint, the summary, the report and plots.

The chain itself (env -> Collector -> replay buffer -> DQNLoss -> optimiser -> target update -> logger) and its
loop are written out in ``recipes/dqn_cartpole.py``; everything else that trains DQN runs that recipe as a command
(:func:`pipeline.run.launch.run_recipe`).

    >>> config_for("CartPole-v1", double=True).double
    True
"""

from pipeline.algos.dqn.config import (  # noqa: F401
    ENV_DEFAULTS,
    RECIPE,
    Config,
    budget,
    check_memory,
    config_for,
    lr_at,
    replay_bytes,
    resumed_config,
    validate,
)
from pipeline.algos.dqn.parts import (  # noqa: F401
    make_exploration,
    make_loss,
    make_q_actor,
    make_replay_buffer,
    make_target_updater,
    prepare,
)
from pipeline.algos.dqn.report import (  # noqa: F401
    algorithm,
    load_actor,
    plot_curves,
    report,
    summarize,
)
