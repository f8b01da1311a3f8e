"""What the coursework report states beside its tables, as rows: CartPole's limits as it gives them (gymnasium
measured: :mod:`pipeline.reproduction.facts`), the maze's generation and rules, its grid and its selected
models, the counts its prose gives of the test plays, and the sums it makes of its own numbers (``check``: the
report against itself, not counted)."""

from __future__ import annotations

from pipeline.reproduction.rows import Row

V1, V0 = "env/CartPole-v1", "env/CartPole-v0"
GYM = "gymnasium's CartPole, read from the env and a step from a set state"
SELECT = "the report's rule (its Fig 5 sort) applied to our {env} sweep, means over its seeds"
PLAYS = (
    "per seed of the selected configuration, {what} of its 100 plays ('{word}' read as at least {n}); the 95% "
    "interval of their mean must lie above {n}"
)


def _is(value: float, tol: float = 0.0) -> tuple:
    return (value - tol, value + tol)


def _select(env: str, where: str, values: dict) -> list[Row]:
    short = env[-2:]
    return [
        Row(f"select-{short}-{h}", where, f"the best {env} model's {h}: {v}", v, f"select/{env}/{h}", "exact",
            SELECT.format(env=env), _is(v))
        for h, v in values.items()
    ]  # fmt: skip


STATED_ROWS = [
    # Task 1: the maze
    Row("T1-size500-fast", "Task 1", "generated fairly quickly up till size 500", 16.68, "maze/500/seconds", "check",
        "'fairly quickly' read as faster than the report's quickest training run (16.68 s, Fig 2.1, size 15); "
        "ours: one Prim's layout of size 500 generated and validated, seconds on this machine (a timing of this "
        "machine against a reading of the prose: a check, not counted)", (0.0, 16.68)),
    Row("T1-cells", "Task 1", "size 500 (250000 cells)", 250_000, "maze/500/cells", "check", "500 x 500",
        _is(250_000)),
    Row("T1-actions", "Task 1, Fig 1", "four discrete one-step actions", 4, "", "by_construction",
        "QMaze's action spec (pipeline/envs/maze/env.py)"),
    Row("T1-rewards", "Task 1, Fig 1", "-1 a step, -5 into a wall, -5 back onto the entrance, size^2 at the exit",
        None, "", "by_construction", "pipeline/envs/maze/table.py sets them; tests/envs/test_maze.py checks each"),
    Row("T1-slip", "Task 1", "a 0.6 chance of moving to the intended cell, else a slip to another adjacent cell", 0.6,
        "", "by_construction", "QMaze's move_prob (default 0.6); tests/envs/test_maze.py measures the slip"),
    # Task 2: its own arithmetic
    Row("T2-third", "Task 2", "the timesteps increased exponentially even at 1/3 of the total episodes", 1 / 3,
        "fig2.2/share", "check", "Fig 2.2 runs sizes 30 and 40 for 500 of its 2,000 episodes: a quarter, not a third",
        _is(1 / 3, 1e-9)),
    # Task 3: CartPole-v1 as the report gives it
    Row("T3-env-actions", "Task 3, CartPole-v1", "an action space of size 2", 2, f"{V1}/actions", "exact", GYM,
        _is(2)),
    Row("T3-env-force", "Task 3, CartPole-v1", "a force of +1 or -1 that moves the cart", 1, f"{V1}/force", "exact",
        "gymnasium pushes with a force of 10 (force_mag); its actions are 0 and 1: the report's force is wrong",
        _is(1)),
    Row("T3-env-obs", "Task 3, CartPole-v1", "the observation is a vector of size 4", 4, f"{V1}/obs_dim", "exact",
        GYM, _is(4)),
    Row("T3-env-reward", "Task 3, CartPole-v1", "a reward of +1 for every step the pole has not fallen", 1,
        f"{V1}/reward", "exact", GYM, _is(1)),
    Row("T3-env-terminations", "Task 3, CartPole-v1", "CartPole-v1 has 4 terminating states", 4,
        f"{V1}/terminations", "exact", "gymnasium terminates on the angle and the position; of the report's four, "
        "the step limit truncates and the reward threshold ends nothing", _is(4)),
    Row("T3-env-limit", "Task 3, CartPole-v1", "env.spec.max_episode_steps: 500", 500, f"{V1}/max_episode_steps",
        "exact", GYM, _is(500)),
    Row("T3-env-threshold", "Task 3, CartPole-v1", "env.spec.reward_threshold: 475.0", 475.0,
        f"{V1}/reward_threshold", "exact", GYM, _is(475.0)),
    Row("T3-env-angle", "Task 3, CartPole-v1", "pole more than 15 degrees from vertical", 15, f"{V1}/angle_deg",
        "exact", "gymnasium's threshold is 12 degrees (the lecture's figure): the report's is wrong", _is(15, 1e-6)),
    Row("T3-env-position", "Task 3, CartPole-v1", "the cart moves more than 2.4 units from the centre", 2.4,
        f"{V1}/x_threshold", "exact", GYM, _is(2.4, 1e-9)),
    Row("T4-env-limit", "Task 4, CartPole-v0", "env.spec.max_episode_steps: 200", 200, f"{V0}/max_episode_steps",
        "exact", GYM, _is(200)),
    Row("T4-env-threshold", "Task 4, CartPole-v0", "env.spec.reward_threshold: 195.0", 195.0,
        f"{V0}/reward_threshold", "exact", GYM, _is(195.0)),
    # Task 3: its grid, its selection, its curves
    Row("T3-grid-54", "Task 3", "our final hyperparameters resulted in 54 models", 54, "grid/configurations",
        "check", "the configurations of Fig 3's grid as our CartPole-v1 sweep ran them, counted (the preset's grid: "
        "a check of our sweep, not counted)", _is(54)),
    Row("T3-fig3-budget", "Task 3, Fig 3", "No. of episodes: 50000, 10000", 10_000, "fig5/budget", "check",
        "its text and every Fig 5 row train 100,000: the table and the text disagree (the sweep reads Fig 3's "
        "10000 as 100,000)", _is(10_000)),
    Row("T3-gamma", "Task 3", "gamma would ideally have to be 0.6 and over for the agent to perform well", 0.6, "",
        "untestable", "the report ran no gamma study, nor do we (every run uses its 0.99)"),
    Row("T3-spike", "Task 3, Fig 6", "an unexplained spike in all loss figures between 7500 and 10000 updates",
        None, "", "untestable", "a feature of one run's curves (ours log every seed's: TensorBoard)"),
    Row("T3-8000", "Task 3, Fig 6", "40000 episodes / 5 reward steps = 8000 updates", 8000, "fig6/updates", "check",
        "40,000 / 5", _is(8000)),
    *_select("CartPole-v1", "Task 3 (its best model, Fig 5)", {"episodes": 100_000, "hidden": 128, "num_envs": 24,
                                                                 "lr": 0.003}),
    *_select("CartPole-v0", "Task 4 (its best v0 model)", {"episodes": 100_000, "hidden": 128, "num_envs": 24}),
    # the test plays, as the prose counts them
    Row("T3-range", "Task 3 (100 plays)", "largely underperforms in the range of 100 to 200", 0.5,
        "fig9/1/in_100_200", "at_least",
        "per seed of the selected v1 configuration, the share of its 100 plays on CartPole-v1 within 100-200 "
        "('largely' read as more than half); the 95% interval of their mean must lie above one half"),
    Row("T4-v0-200", "Task 4", "A2C-v0 easily met its max reward goal of 200.0 several times", 3,
        "fig9/2/at_limit", "at_least", PLAYS.format(what="the plays at CartPole-v0's 200", word="several", n=3)),
    Row("T4-v0-500", "Task 4", "A2C-v0 on CartPole-v1: hitting the max reward goal of 500.0 several times", 3,
        "fig9/4/at_limit", "at_least", PLAYS.format(what="the plays at CartPole-v1's 500", word="several", n=3)),
    Row("T4-v0-300", "Task 4", "A2C-v0 on CartPole-v1: plenty of scores above 300", 10, "fig9/4/above_300",
        "at_least", PLAYS.format(what="the plays above 300", word="plenty", n=10)),
    Row("T4-v1-200", "Task 4", "A2C-v1 on CartPole-v0 did hit the max reward goal of 200.0 several times", 3,
        "fig9/3/at_limit", "at_least", PLAYS.format(what="the plays at CartPole-v0's 200", word="several", n=3)),
]  # fmt: skip
