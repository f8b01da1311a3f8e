"""Overestimation, measured: what a learner's values predict at the start states against what its greedy policy
actually gets from them, over training, for the max-based target and its double counterpart.

- ``--part cartpole``: DQN and Double DQN (``dqn_cartpole.py``'s pieces at its defaults, ``pipeline.algos.dqn``) on
  CartPole-v1. Every ``--judge-every`` frames, ``--episodes`` greedy episodes from fixed seeds: the network's
  ``max_a Q(s_0, a)`` at each first state against the discounted return the greedy policy then obtained from it
  (``(1 - gamma**L) / (1 - gamma)`` for an episode of length L; DQN's target bootstraps through the time limit, so
  a policy that reaches 500 shows ~0.66 of "overestimation" at gamma 0.99 by construction: 100 against 99.34).
- ``--part maze``: tabular Q-learning and Double Q-learning (``TabularTDLoss``, TorchRL's Collector, the maze's
  QMaze at size 15, gamma 0.9, epsilon 1 x 0.99 per episode, alpha 0.1, 8 envs, ``--maze-episodes`` episodes).
  The "obtained" side is exact: the greedy policy's value from each entrance, by the exact solver (one LU,
  solved for every entrance's variant), not a sample.

Overestimation = predicted - obtained (positive: the values promise more than the policy gets). Prints one
JSON line per judgement and, with ``--out``, appends them to a JSON-lines file; ``--plot`` draws a file's lines.

    python benchmarks/study_overestimation.py --part maze --seeds 0 1 2 --out docs/study_overestimation.jsonl
    python benchmarks/study_overestimation.py --part cartpole --seeds 0 1 2 --out docs/study_overestimation.jsonl
    python benchmarks/study_overestimation.py --plot docs/study_overestimation.jsonl
"""

from __future__ import annotations

import argparse
import dataclasses
import json
from pathlib import Path

import torch
from study_dqn_qmaze import learn  # this folder's sibling script (on sys.path when run)
from torchrl.collectors import Collector
from torchrl.envs.utils import ExplorationType, set_exploration_type

from pipeline import seed_everything
from pipeline.algos import dqn
from pipeline.envs import make_env
from pipeline.envs.maze import MazeModel, QMazeEnv
from pipeline.envs.maze.layout import prim_maze
from pipeline.losses.q_learning import TabularTDLoss
from pipeline.modules.qtable import explorative_policy, q_value_module
from pipeline.tabular.dp import policy_solver
from pipeline.tabular.mdp import FiniteMDP
from pipeline.tabular.variants import over_variants

EVAL_SEED = 20_000  # no test or study uses these starts


def cartpole(double: bool, seed: int, args):
    """Yield ``(frames, predicted, obtained)`` of DQN (or Double DQN) at the recipe's defaults."""
    seed_everything(seed)
    cfg = dataclasses.replace(dqn.Config(), double=double, frames=args.frames, seed=seed)
    env = make_env(cfg.env_id, num_envs=cfg.num_envs, seed=seed)
    eval_env = make_env(cfg.env_id, num_envs=args.episodes)
    actor = dqn.make_q_actor(env, cfg.hidden, cfg.activation)
    policy, egreedy = dqn.make_exploration(actor, env, cfg)
    loss_module = dqn.make_loss(actor, cfg)
    target_updater = dqn.make_target_updater(loss_module, cfg)
    replay_buffer = dqn.make_replay_buffer(cfg)
    optim = torch.optim.Adam(loss_module.parameters(), lr=cfg.lr)
    collector = Collector(
        env,
        policy,
        frames_per_batch=cfg.frames_per_batch,
        total_frames=cfg.frames,
        auto_register_policy_transforms=False,
    )
    frames, next_judge = 0, 0
    for data in collector:
        frames += data.numel()
        learn(data, frames, cfg, egreedy, replay_buffer, loss_module, optim, target_updater)
        if frames >= next_judge:
            next_judge += args.judge_every
            yield frames, *greedy_episodes(eval_env, actor, cfg.gamma)
    collector.shutdown()


def greedy_episodes(eval_env, actor, gamma: float) -> tuple[float, float]:
    """The mean over the eval env's copies of ``max_a Q(s_0, a)`` and of the discounted return of the greedy
    episode from ``s_0`` (CartPole pays 1 a step)."""
    eval_env.set_seed(EVAL_SEED)
    with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
        first = eval_env.reset()
        predicted = actor(first.clone())["chosen_action_value"].squeeze(-1)
        rollout = eval_env.rollout(500, actor, auto_reset=False, tensordict=first, break_when_any_done=False)
    # steps to the first done of each copy (the rollout goes on past it in the copies that ended); CartPole-v1
    # truncates at 500, so every copy has one
    length = rollout["next", "done"].squeeze(-1).float().argmax(-1) + 1  # [copies]
    obtained = (1 - gamma ** length.double()) / (1 - gamma)
    return float(predicted.mean()), float(obtained.mean())


def maze(double: bool, seed: int, args):
    """Yield ``(episodes, predicted, obtained)`` of tabular Q-learning (or Double Q) on QMaze 15, gamma 0.9."""
    seed_everything(seed)
    layout, gamma = prim_maze(15, seed=1000 + seed), 0.9
    qenv = QMazeEnv(layout, batch_size=8, move_prob=0.6, max_steps=2000, seed=seed)
    mdp = FiniteMDP.from_maze(MazeModel(layout), 0.6, 2000)
    qmodule = q_value_module(mdp.num_states, 4, num_tables=2 if double else 1)
    policy = explorative_policy(qmodule, eps_init=1.0, decay=0.99)
    loss_module = TabularTDLoss(qmodule, gamma=gamma, rule="double_q" if double else "q_learning", seed=seed)
    optim = torch.optim.SGD(qmodule.parameters(), lr=0.1)
    collector = Collector(qenv, policy, frames_per_batch=64, total_frames=-1, auto_register_policy_transforms=False)
    episodes, next_judge = 0, 0
    for data in collector:
        loss = loss_module(data)["loss_td"]
        optim.zero_grad()
        loss.backward()
        optim.step()
        finished = int(data["next", "done"].sum())
        episodes += finished
        policy[-1].step(finished)
        if episodes >= next_judge:
            next_judge += args.maze_judge_every
            values = qmodule.module.values
            greedy = values.argmax(-1)
            at_start, _ = over_variants(mdp.dp_model, mdp.starts, policy_solver(mdp.dp_model, greedy, gamma))
            yield episodes, float(values.max(-1).values[mdp.starts].mean()), float(at_start.mean())
        if episodes >= args.maze_episodes:
            break
    collector.shutdown()


def plot(path: Path, out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = [json.loads(line) for line in path.read_text().splitlines() if line.strip()]
    rows = [r for r in rows if r["step"] > 0]  # the untrained values (0: the maze's zero table) set no scale
    parts = sorted({r["part"] for r in rows})
    fig, axes = plt.subplots(1, len(parts), figsize=(6 * len(parts), 4), squeeze=False)
    for ax, part in zip(axes[0], parts, strict=True):
        for learner in sorted({r["learner"] for r in rows if r["part"] == part}):
            i = int(learner.startswith("Double"))  # the same colour for the max-based target in both panels
            for seed in sorted({r["seed"] for r in rows if r["part"] == part and r["learner"] == learner}):
                rs = [r for r in rows if r["part"] == part and r["learner"] == learner and r["seed"] == seed]
                x = [r["step"] for r in rs]
                label = learner if seed == rs[0]["seed"] and seed == min(r["seed"] for r in rows) else None
                ax.plot(x, [r["predicted"] - r["obtained"] for r in rs], color=f"C{i}", alpha=0.8, label=label)
        ax.axhline(0, color="k", lw=0.8)
        ax.set(
            xlabel="frames" if part == "cartpole" else "episodes",
            ylabel="predicted - obtained (start states)",
            title=f"{part}: overestimation, one line a seed",
        )
        ax.legend()
    fig.tight_layout()
    fig.savefig(out, dpi=100)
    print(f"wrote {out}")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--part", choices=("cartpole", "maze"), default="maze")
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    p.add_argument("--frames", type=int, default=100_000, help="CartPole's budget (the recipe's default)")
    p.add_argument("--judge-every", type=int, default=5_000)
    p.add_argument("--episodes", type=int, default=20, help="CartPole's greedy episodes per judgement")
    p.add_argument("--maze-episodes", type=int, default=1_000, help="the maze's budget, in finished episodes")
    p.add_argument("--maze-judge-every", type=int, default=100, help="episodes between two maze judgements")
    p.add_argument("--out", type=Path)
    p.add_argument("--plot", type=Path, help="draw a JSON-lines file to PNG (next to it) and exit")
    args = p.parse_args()
    if args.plot:
        plot(args.plot, args.plot.with_suffix(".png"))
        return
    torch.set_num_threads(1)
    run = cartpole if args.part == "cartpole" else maze
    names = ("DQN", "Double DQN") if args.part == "cartpole" else ("Q-learning", "Double Q-learning")
    for seed in args.seeds:
        for double, name in zip((False, True), names, strict=True):
            for step, predicted, obtained in run(double, seed, args):
                row = dict(part=args.part, learner=name, seed=seed, step=step, predicted=predicted, obtained=obtained)
                print(json.dumps(row), flush=True)
                if args.out:
                    with args.out.open("a") as f:
                        f.write(json.dumps(row) + "\n")


if __name__ == "__main__":
    main()
