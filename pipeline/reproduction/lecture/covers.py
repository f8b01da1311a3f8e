"""Where each number of the lecture goes: the entries that judge it, or why it is not a claim
(:mod:`pipeline.reproduction.coverage`; the text is ``docs/reproduction/sources/lecture.txt``)."""

from __future__ import annotations

from pipeline.reproduction.coverage import Cover

COURSE = "the course's own structure (a lecture, a week, a chapter or volume of a book), not a result"
CITE = "a citation's year"
MATH = "notation of a definition (an index, a bound of a sum, an interval of a parameter), not a result"
MARKER = "a list marker or an equation's tag"
SETTING = "a setting of the lecture's code or experiment (ours runs it: the recipe takes it as a flag)"
HEURISTIC = "the heuristic's definition (a setting): pipeline.modules.policies implements it as written"
EXAMPLE = "the lecture's example gamma (its G_0 sum is judged in exp03-terms)"
SEEDS = "a seed of the lecture's code (ours are flags; every run records its own)"
EPS2 = "egreedy_angle_velocity_0.2"
PRINTS = "the index of a printed element or an argument of a call in the lecture's code"

COVERS = [
    # the course, citations, markers
    Cover(r"Lectures? \d+(-\d+)?", reason=COURSE, pattern=True),
    Cover("Chapters 1-3", reason=COURSE),
    Cover("Volume 2", reason=COURSE),
    Cover("13-week roadmap", reason=COURSE),
    Cover(r"et al\. \(2015\)", reason=CITE, pattern=True),
    Cover("PvTorch 2.x", reason="the PyTorch major version the header is written for (ours: torch 2.13)"),
    Cover(r"\*\*[2349]\*\*", reason=MARKER, pattern=True),
    Cover(r"\\tag\{[12]\}", reason=MARKER, pattern=True),
    Cover(r"# [1-4]\. ", reason=MARKER, pattern=True),
    Cover(r"Experiment 0\d", reason="an experiment's number", pattern=True),
    Cover(r"exp0\d[^\n]*\(\d+ min\)", ids=("overview-minutes",), pattern=True),
    Cover("Next 70 Minutes", ids=("overview-minutes",)),
    Cover("9 Progressive Experiments", ids=("overview-count",)),
    # notation
    Cover(r"\$[^$\n]*[_^]\{?[^$\n]*\$", reason=MATH, pattern=True),
    Cover(r"\$\$G_t = \\sum_\{k=0\}\^\{T-t-1\}[^$]*\$\$", reason=MATH, pattern=True),
    Cover(r"\\gamma \\in [\[(]0,1[\])]", reason=MATH, pattern=True),
    Cover(r"\\varepsilon \\in \[0,1\]", reason=MATH, pattern=True),
    Cover(r"\$\$\\gamma = 0\$\$", reason=MATH, pattern=True),
    Cover(r"\\gamma = [01]\$", reason=MATH, pattern=True),
    Cover(r"\$\\gamma = 1\$", reason=MATH, pattern=True),
    Cover(r"\(1 \\varepsilon\)", reason=MATH, pattern=True),
    Cover(r"egin\{cases\} 1 - ", reason=MATH, pattern=True),
    Cover("Often bounded: [-1, 1]", reason="a typical bound of a continuous action (a definition)"),
    Cover(r"\\theta\$ +< 0|\\theta > 0\$", reason="the heuristic's intuition: the sign of the angle", pattern=True),
    # CartPole, as gymnasium has it
    Cover("CartPole: {0,1} (left, right)", ids=("env-actions", "env-left")),
    Cover("# Discrete(2)", ids=("env-actions",)),
    Cover("# Box(4,)", ids=("env-obs",)),
    Cover("4-dimensional continuous space", ids=("env-obs",)),
    Cover("# obs shape: (4.)", ids=("env-obs",)),
    Cover("- 0: Push cart left", ids=("env-left",)),
    Cover("- 1: Push cart right", ids=("env-left",)),
    Cover("r=+1 for each step pole stays up", ids=("env-reward",)),
    Cover(r"Pole angle  $> 12^{\circ}$  from vertical", ids=("env-angle",)),
    Cover("Cart position > 2.4 units from center", ids=("env-position",)),
    Cover("Episode length > 500 steps (truncation)", ids=("env-limit", "env-limit-truncates")),
    Cover("Truncated: Time limit reached (500 steps in CartPole)", ids=("env-limit", "env-limit-truncates")),
    Cover("CartPole-v0 (older version, 200 step limit)", ids=("env-v0-limit",)),
    Cover("max steps=500", reason=SETTING),
    # returns (exp03)
    Cover("Common values: 0.9, 0.95, 0.99", reason="common settings of gamma, not a result"),
    Cover(r"Example ( $\gamma = 0.9$ )", reason=EXAMPLE),
    Cover(r"$$G_0 = r_1 + 0.9r_2 + 0.81r_3 + \dots \tag{1}$$", ids=("exp03-terms",)),
    Cover(r"$$= 1 + 0.9 + 0.81 + 0.729 + \dots \tag{2}$$", ids=("exp03-terms",)),
    Cover("gamma=0.99):", reason=SETTING),
    Cover("G = 0.0", reason=SETTING),
    Cover("rewards = [1.0, 1.0, 1.0, 1.0, 1.0] # 5 steps", ids=("exp03-0.9", "exp03-0.99")),
    Cover(r"returns 09+ = calculate[_ ]returns\(rewards, gamma=0\.99?\)", ids=("exp03-0.9", "exp03-0.99"),
          pattern=True),
    Cover(r"gamma=0\.9: G_0 = [^\n]*# ~4\.095", ids=("exp03-0.9",), pattern=True),
    Cover(r"gamma=0\.99: G_0 = [^\n]*# ~4\.901", ids=("exp03-0.99",), pattern=True),
    Cover("Compares gamma values: 0.0, 0.5, 0.9, 0.95, 0.99, 1.0", ids=("exp03-higher-gamma",)),
    Cover(r"Mathematical Verification: $G_t = r_{t+1} + \gamma G_{t+1}$", ids=("exp03-recursion",)),
    # policies and exploration
    Cover(r"\varepsilon = 0.1$ : 90% exploitation, 10% exploration", ids=("eps-share-0.1",)),
    Cover(r"\varepsilon = 0.01$ : 99% exploitation, 1% exploration", ids=("eps-share-0.01",)),
    Cover("control_signal = theta + 0.5 * theta_dot", reason=HEURISTIC),
    Cover("return 1 if control_signal > 0.0 else 0", reason=HEURISTIC),
    Cover("Angle + velocity: theta + 0.5*theta_dot", reason=HEURISTIC),
    Cover("epsilon=0.1", reason=SETTING),
    Cover("np.random.randint(0, 2)", reason="CartPole's two actions drawn uniformly (rand-uniform)"),
    Cover("Each action has 50% probability", ids=("rand-uniform",)),
    # seeds, settings and code
    Cover(r"seed[ _(=]*42\)?", reason=SEEDS, pattern=True),
    Cover(r"\.seed\(42\)|manual_seed(_all)?\(42\)", reason=SEEDS, pattern=True),
    Cover("episodes=10, seed=123", reason=SETTING),
    Cover("total reward = 0.0", reason=SETTING),
    Cover("np.mean(returns), 0)", reason=PRINTS),
    Cover("returns, 0)", reason=PRINTS),
    Cover("20 episodes with random policy", reason=SETTING),
    Cover("Epsilon-greedy with eps = [0.0, 0.1, 0.2, 0.4]", reason=SETTING),
    # exp02 / exp04 / the benchmarks and the criteria
    Cover(r"Random policy gets  $22 \pm 20$  reward on average", ids=("exp02-random-mean", "exp02-random-spread")),
    Cover(r"Pure random:  $22 \pm 20$", ids=("exp02-random-mean", "exp02-random-spread")),
    Cover(r"Pure heuristic ( $\varepsilon = 0$ ): 480  $\pm$  50",
          ids=("exp04-angle_velocity-mean", "exp04-angle_velocity-spread", "exp04-ranking")),  # fmt: skip
    Cover(r"-greedy ( $\varepsilon$  = 0.2): 380  $\pm$  70",
          ids=(f"exp04-{EPS2}-mean", f"exp04-{EPS2}-spread", "exp04-ranking")),  # fmt: skip
    Cover("Small exploration helps in noisy environments!", ids=("exp04-small-helps",)),
    Cover(r"Random	$22\pm18$	High	0%", ids=("bench-random-mean", "bench-random-spread", "bench-random-success")),
    Cover(r"Heuristic	$480\pm45$	Low	85%",
          ids=tuple(f"bench-angle_velocity-{k}" for k in ("mean", "spread", "success"))),  # fmt: skip
    Cover(r"arepsilon-greedy (0.1)	$430\pm60$	Medium	75%",
          ids=("bench-egreedy_angle_velocity_0.1-mean", "bench-egreedy_angle_velocity_0.1-spread",
               "bench-egreedy_angle_velocity_0.1-success")),  # fmt: skip
    Cover(r"$\varepsilon$ -greedy (0.2)	$350\pm80$	Medium	60%",
          ids=("bench-egreedy_angle_velocity_0.2-mean", "bench-egreedy_angle_velocity_0.2-spread",
               "bench-egreedy_angle_velocity_0.2-success")),  # fmt: skip
    Cover("Random: 15-30 average return", ids=("crit-random",)),
    Cover("Heuristic: >400 average return", ids=("crit-heuristic",)),
    Cover("Between random and heuristic", ids=("crit-eps-0.1", "crit-eps-0.2")),
    Cover("<1% variation across runs", ids=("crit-repro",)),
    Cover('"ALL TESTS PASSED" message', ids=("exp01-passed",)),
    # the random and the heuristic policies' results
    Cover(r"Expected length  $\approx 20 25$  steps on CartPole", ids=("rand-length",)),
    Cover("Episode length follows geometric distribution", ids=("rand-geometric",)),
    Cover("Most episodes terminate due to pole falling", ids=("rand-falls",)),
    Cover("Rarely reaches 500-step truncation", ids=("rand-rare-500",)),
    Cover(r"Performance ceiling around  $\sim$  30 reward", ids=("rand-ceiling",)),
    Cover("Much better than random: 400-500 reward", ids=("heur-range",)),
    Cover("Often reaches 500-step truncation", ids=("heur-500",)),
    Cover("Lower variability than random", ids=("heur-variability",)),
    Cover(r"$\varepsilon = 0$ : Pure exploitation, highest average performance", ids=("eps-0-best",)),
    Cover(r"$\varepsilon \in [0.05, 0.1]$ : Small exploration can help in noisy environments",
          ids=("exp04-small-helps",)),
    Cover(r"$\varepsilon > 0.2$ : Too much exploration hurts performance", ids=("eps-0.4-hurts",)),
]  # fmt: skip
