"""Where each number of the coursework report goes: the entries that judge it, or why it is not a claim
(:mod:`pipeline.reproduction.coverage`; the text is ``docs/reproduction/sources/coursework.txt``)."""

from __future__ import annotations

from pipeline.reproduction.coverage import Cover

CITE = "a citation (a reference's number and pages)"
SECTION = "a section, figure or list number of the report"
AUTHORS = "the authors' account of their own code and course, not a result of the experiments"
ENCODING = "Fig 1's encoding of the cells (a label, not a result)"
EXAMPLE = "an example observation of Fig 1 (the original Maze's observation, not QMaze's state)"
MATH = "notation of a formula (an index or a bound), not a result"
SETTING = "a setting of the report's experiment (ours runs it: the presets and flags take it)"
CHOICE = "a choice the report made by hand, not a result (its effect is judged where it has one)"
OCR = "digits of the wall time split off by the text extraction, and the hidden layer printed as the report's code does"


def _fig(ref: int, n: int) -> tuple[str, ...]:
    return tuple(f"Fig{ref}-{n}-{s}" for s in ("min", "max", "std", "mean")) if ref == 9 else ()


def _run(prefix: str) -> tuple[str, ...]:
    stats = ("mean_reward", "reward_std", "min_reward", "max_reward", "mean_overall_loss", "wall_time")
    return tuple(f"{prefix}-{s}" for s in stats)


def _maze(fig: str, size: int) -> tuple[str, ...]:
    return tuple(f"{fig}-{size}-{s}" for s in ("steps", "reward", "time"))


COVERS = [
    # the report's structure, citations, the authors' account
    Cover(r"\[\d+(?:, ?(?:pp\. ?)?\d+(?:-\d+)?| ?, Supplementary Material)?\]", reason=CITE, pattern=True),
    Cover("See [6] and [7]", reason=CITE),
    Cover(r"[Tt]ask \d", reason=SECTION, pattern=True),
    Cover(r"[Ff]ig\. ?\d(?:\.\d)?", reason=SECTION, pattern=True),
    Cover(r"^- \d\. ", reason=SECTION, pattern=True),
    Cover("row 1 of Fig.9", reason=SECTION),
    Cover("Fig.8 and 9", reason=SECTION),
    Cover("Lecture 9", reason=SECTION),
    Cover("INM707 Deep Learning Optimisation, led by prof.Michael Garcia Ortiz. Our report is structured in 4 parts",
          reason=SECTION),  # fmt: skip
    Cover(r"→ 10% of code borrowed|→ 20- 25 % of code|\$\\rightarrow\$  50%|→ 50%", reason=AUTHORS, pattern=True),
    Cover("Column 1", reason="a column's label"),
    Cover("Lapan observed A2C Pong over 8 million steps", reason="a cited work's budget (Pong), not this report's"),
    Cover("DQN and Double DQN[22]", reason=CITE),
    # Task 1: the maze, its rules and its generation
    Cover("cell types (only the first 4 are relevant)	EMPTY	0", reason=ENCODING),
    Cover(r"^\t(WALL\t1|ENTRANCE\t2|EXIT\t3)$", reason=ENCODING, pattern=True),
    Cover("Action space (4 discrete actions)", ids=("T1-actions",)),
    Cover("Rewards (4 excluding TREASURE)	EMPTY	-1", ids=("T1-rewards",)),
    Cover(r"^\t(WALL|ENTRANCE)\t-5$", ids=("T1-rewards",), pattern=True),
    Cover("each earning the agent a -1 reward", ids=("T1-rewards",)),
    Cover("incurs a -5 reward if it chooses to walk into a wall", ids=("T1-rewards",)),
    Cover("earns a similar -5 reward for returning to", ids=("T1-rewards",)),
    Cover("the agent has a 0.6 chance of moving to the cell it intends to", ids=("T1-slip",)),
    Cover("coordinates tuple, 3x3 array of cell states", reason=EXAMPLE),
    Cover(r"dist_to_exit=\(8, 5\),\s+neighbours=array\(\s+\[\[1, 1, 1\],\s+\[4, 2, 0\],\s+\[1, 1, 4\]\]",
          reason=EXAMPLE, pattern=True),  # fmt: skip
    Cover("generated fairly quickly up till size 500 (250000 cells)", ids=("T1-size500-fast", "T1-cells")),
    Cover("guaranteed-solvable maze based on Prim's algorithm", ids=("T1-solvable",)),
    # Task 2: Q-learning
    Cover("we can observe a stable scalability in the environment", ids=("T2-stable",)),
    Cover("the agent is quite efficient in optimising route even if maze if scaled", ids=("T2-efficient",)),
    Cover(r"\$\$Q\(s_\{t'\}[^$]*\$\$", reason=MATH, pattern=True),
    Cover(r"\$\$\\pi\(s\) = \\max_\{i=0,0\\dots n-1\} Q\(s, a_i\)\$\$", reason=MATH, pattern=True),
    Cover("Decay = 0.999 / Alpha = 0.1 / Gamma = 0.9", reason=SETTING),
    Cover("Decay = 0.999/ Alpha = 0.01 /Gamma = 0.8", reason=SETTING),
    Cover("Maze Size per 2000 episodes", reason=SETTING),
    Cover("15	28.519	132.506	16.68", ids=_maze("Fig 2.1", 15)),
    Cover("20	43.891	257.7375	31.06", ids=_maze("Fig 2.1", 20)),
    Cover("30	79.324	638.112	86.48", ids=_maze("Fig 2.1", 30)),
    Cover("40	113.7745	1227.969	376.33", ids=_maze("Fig 2.1", 40)),
    Cover("15	57.71	42.42	37.06", ids=_maze("Fig 2.2", 15)),
    Cover("20	56.15	220.70	178.76", ids=_maze("Fig 2.2", 20)),
    Cover("30 (500 episodes)	8816.48	-34227.82	589.52", ids=_maze("Fig 2.2", 30)),
    Cover("40 (500 episodes)	41764.41	-163114.16	10912.74", ids=_maze("Fig 2.2", 40)),
    Cover("we used the setup presented in the fig.2.1 and 2.2", reason=SECTION),
    Cover(r"$\varepsilon = 0.999$ ,  $\alpha = 0.1$ ,  $\gamma = 0.9$  has a positive effect in reducing exploration",
          ids=("T2-fig2.2-more-steps", "T2-fig2.2-lower-reward")),  # fmt: skip
    Cover(r"$\varepsilon=0.999, \alpha=0.01, \gamma=0.8$  discounting the future rewards",
          ids=("T2-fig2.2-more-steps", "T2-fig2.2-lower-reward", "T2-fig2.2-slower")),  # fmt: skip
    Cover(r"ex.2 maze 30/40 size where the timesteps increased exponentially even at  $\frac{1}{3}$  of the total",
          ids=("T2-fig2.2-explodes", "T2-third")),  # fmt: skip
    Cover("see.fig 2.2 for details", ids=("T2-fig2.2-negative",)),
    # Task 3: CartPole-v1 as the report gives it
    Cover(r"\$\$A\(s_t, a_t\) = r_\{t\+1\}[^$]*\$\$", reason=MATH, pattern=True),
    Cover("CartPole-v1 has an action space of size 2: a force of +1 or -1 that moves the cart",
          ids=("T3-env-actions", "T3-env-force")),  # fmt: skip
    Cover("The observation space is a vector of size 4", ids=("T3-env-obs",)),
    Cover("We receive a reward of +1 for every step", ids=("T3-env-reward",)),
    Cover("CartPole-v1 has 4 terminating states", ids=("T3-env-terminations",)),
    Cover(r"- env.spec.max\_episode\_steps: 500", ids=("T3-env-limit",)),
    Cover(r"- env.spec.reward\_threshold: 475.0", ids=("T3-env-threshold",)),
    Cover("(although confusingly we did manage to hit reward 500)",
          reason="a return of 500 is the cap, above the 475 threshold by definition (T3-env-limit, T3-env-threshold)"),
    Cover("Pole is more than 15 degrees from vertical", ids=("T3-env-angle",)),
    Cover("The cart moves more than 2.4 units from the centre", ids=("T3-env-position",)),
    Cover(r"env.spec.max\_episode\_steps: 200", ids=("T4-env-limit",)),
    Cover(r"env.spec.reward\_threshold: 195.0", ids=("T4-env-threshold",)),
    Cover("(confusingly again we did manage to hit reward 200)",
          reason="a return of 200 is CartPole-v0's cap, above its 195 threshold by definition (T4-env-limit)"),
    # Task 3: its grid, its settings, its selection, the directions it saw
    Cover(r"$S_{t+1}$", reason=MATH),
    Cover("reward variance decreases as mean overall loss increases, and max and mean reward are positively "
          "correlated", ids=("T3-variance-loss", "T3-max-mean")),  # fmt: skip
    Cover("based on a lower mean overall loss, and sizeable increases in max and mean reward",
          ids=("T3-envs-loss", "T3-envs-max", "T3-envs-mean")),  # fmt: skip
    Cover("On increasing learning rate, based on the lower mean overall loss and higher max reward, we will favour a "
          "model with higher learning rate, but again be cautious of the increase in reward variance",
          ids=("T3-lr-max", "T3-lr-variance")),  # fmt: skip
    Cover("we found that RMSProp clearly", ids=("T3-rmsprop-variance",)),
    Cover("stabilised the reward variance as promised, but the max reward also remained very low and performance "
          "was unsatisfying", ids=("T3-rmsprop-variance", "T3-rmsprop-max", "T3-rmsprop-test")),  # fmt: skip
    Cover("Our final hyperparameters resulted in 54 models", ids=("T3-grid-54",)),
    Cover("We examined our 54 models", ids=("T3-grid-54",)),
    Cover("No. of environments	6,12,24", reason=SETTING),
    Cover("No. of episodes	50000,10000", ids=("T3-fig3-budget",)),
    Cover("Learning rate	0.001, 0.002, 0.003", reason=SETTING),
    Cover("Hidden layers (number of neurons)	32, 64, 128", reason=SETTING),
    Cover("We tried this at 5 and 10, but as a larger number meant fewer updates and possibly slower convergence, "
          "we found 5 to be sufficient", reason=CHOICE),  # fmt: skip
    Cover("our gamma would ideally have to be 0.6 and over for the agent to perform well", ids=("T3-gamma",)),
    Cover("We decided to keep this at 0.99", reason=SETTING),
    Cover("decided to keep this constant at 0.1", reason=SETTING),
    Cover("the default of 1e-08 was sufficient", reason=SETTING),
    Cover("we favour a model trained on 100000 episodes", ids=("select-v1-episodes", "T3-budget-variance")),
    Cover("we will favour a model with 128 neurons", ids=("select-v1-hidden", "T3-hidden-loss", "T3-hidden-max")),
    Cover("Given a surprising drop in reward variance compared with 64 neurons, 128 neurons",
          reason="a remark on one pair of widths in the report's notebook, without its numbers"),  # fmt: skip
    Cover("in order of priority: 100000 episodes, 128 hidden layer neurons",
          ids=("select-v1-episodes", "select-v1-hidden", "select-v1-num_envs", "select-v1-lr")),  # fmt: skip
    Cover(r"^423\.19291\t[^\n]*", ids=_run("Fig5-1"), pattern=True),
    Cover(r"^433\.80738\t[^\n]*", ids=_run("Fig5-2"), pattern=True),
    Cover(r"^439\.60047\t[^\n]*", ids=_run("Fig5-3"), pattern=True),
    Cover(r"^325\.48609\t[^\n]*", ids=_run("Fig5-4"), pattern=True),
    Cover(r"^323\.05623\t[^\n]*", ids=_run("Fig5-5"), pattern=True),
    Cover(r"^\d+\.\d+	(\d)	\d+	100000	0\.00\d	\(128	(3), 128", reason=OCR, pattern=True),
    # Task 3: the curves and the test plays
    Cover('actor loss "oscillates" around 0', reason="a cited description of a loss curve, no number of this report"),
    Cover("spike in all loss figures between 7500 and 10000 updates", ids=("T3-spike",)),
    Cover("rewards at the 40000th episode mark (40000 episodes/5 reward steps = 8000 updates)", ids=("T3-8000",)),
    Cover("We then tested this model with 100 plays on CartPole-v1", reason=SETTING),
    Cover("The model hits a max reward 448.0 once", ids=("Fig9-1-max",)),
    Cover("largely underperforms in the range of 100 to 200", ids=("T3-range",)),
    # Task 4
    Cover("we observed a pattern of reward variance markedly increasing as episodes were accumulated",
          ids=("T4-variance-grows",)),  # fmt: skip
    Cover("but clearly underperformed against A2C-v0 on the same environment", ids=("T4-v1-under-on-v0",)),
    Cover("our best CartPole-v0 model learned on 100000 episodes, 128 hidden layer neurons, 24 environments, and a "
          "learning rate of 0.002", ids=("select-v0-episodes", "select-v0-hidden", "select-v0-num_envs",
                                         "T4-v0-lr-text")),  # fmt: skip
    Cover(r"^424\.64463\t[^\n]*", ids=_run("Fig6v0"), pattern=True),
    Cover("easily met its max reward goal of 200.0 several times", ids=("T4-v0-200",)),
    Cover("it also significantly surpassed A2C-v1 on CartPole-v1", ids=("T4-v0-beats-v1",)),
    Cover("hitting the max reward goal of 500.0 several times", ids=("T4-v0-500",)),
    Cover("with plenty of scores above 300", ids=("T4-v0-300",)),
    Cover("A2C-v1 on CartPole-v0 did hit the max reward goal of 200.0 several times", ids=("T4-v1-200",)),
    Cover("1	CartPole-v1	CartPole-v1	11.0	448.0	75.21	119.95", ids=_fig(9, 1)),
    Cover("2	CartPole-v0	CartPole-v0	27.0	200.0	46.33	171.62", ids=_fig(9, 2)),
    Cover("3	CartPole-v1	CartPole-v0	13.0	200.0	56.20	118.03", ids=_fig(9, 3)),
    Cover("4	CartPole-v0	CartPole-v1	28.0	500.0	138.91	271.12", ids=_fig(9, 4)),
]  # fmt: skip
