"""DQN on the slippery QMaze, judged exactly, beside tabular Q-learning on the same layouts.

The maze's optimum is known (``pipeline.tabular.scoring``), so what function approximation costs and buys can be
measured, not guessed: DQN (``dqn_cartpole.py``'s pieces, ``pipeline.algos.dqn``: ``QValueActor``,
``EGreedyModule``, ``DQNLoss`` with its target network, ``HardUpdate``, the replay buffer, TorchRL's ``Collector``)
learns on ``QMazeEnv``; every ``--judge-every`` frames the network's greedy action in every cell is a policy, and the
exact judge scores it (success within the cap, expected steps against the fewest) as it scores the Q table.

The network's input is the **one-hot cell**: of the three inputs a user would try it is the only one from which
every policy, the optimal one included, can be written (the cell's coordinates leave the walls to be learned as a
function of two numbers; the local walls alias cells that need different moves), so what the network loses
against the table is what approximation and bootstrapping through it cost, not what its input hides.
Rewards are scaled by ``1 / size**2`` (TorchRL's ``RewardScaling``: the exit's size**2 becomes 1, a step -1/size**2;
the optimal policy is unchanged) so that the Huber loss sees targets of order 1.

Beside it, on the same layout and move probability: tabular Q-learning in the fused engine with 8 agents, zero
initial values, epsilon 1 x 0.999 per episode down to 0.04 (DQN's 8 envs and its end epsilon), and the recipe's
solve preset (Dyna-Q, optimistic, 100 agents). Each is judged every ``--judge-every`` frames and stops at the first
judgement meeting the maze study's aims (success >= 99%, expected steps <= 1.05x the fewest) or at the budget.

    python benchmarks/study_dqn_qmaze.py --sizes 15 40 --seeds 0 1 2 --out docs/study_dqn_qmaze.jsonl
    python benchmarks/study_dqn_qmaze.py --table docs/study_dqn_qmaze.jsonl
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import time
from pathlib import Path

import torch
from torch import nn
from torchrl.collectors import Collector
from torchrl.envs import RewardScaling, TransformedEnv
from torchrl.modules import MLP, QValueActor

from pipeline import seed_everything
from pipeline.algos import dqn
from pipeline.algos.tabular_td.presets import PRESETS
from pipeline.envs.maze import MazeModel, QMazeEnv
from pipeline.envs.maze.layout import prim_maze
from pipeline.tabular.engine import TabularEngine
from pipeline.tabular.mdp import FiniteMDP
from pipeline.tabular.scoring import score_policy, solve_optimum

AIMS = (0.99, 1.05)  # success within the cap, expected steps over the fewest (the maze study's)
MOVE_PROB = 0.6


class OneHotCell(nn.Module):
    """The cell index as a one-hot vector of the maze's states."""

    def __init__(self, states: int) -> None:
        super().__init__()
        self.states = states

    def forward(self, cell: torch.Tensor) -> torch.Tensor:
        return nn.functional.one_hot(cell, self.states).float()


def q_actor(states: int, hidden: tuple[int, ...], spec) -> QValueActor:
    net = nn.Sequential(OneHotCell(states), MLP(in_features=states, out_features=4, num_cells=list(hidden)))
    return QValueActor(net, in_keys=["observation"], spec=spec)


def met(score: dict) -> bool:
    return bool(score["greedy_success_rate"] >= AIMS[0] and score["steps_ratio"] <= AIMS[1])


def row_of(method, size, layout, seed, frames, seconds, score, opt) -> dict:
    return {
        "method": method,
        "size": size,
        "layout": layout,
        "seed": seed,
        "frames": frames,
        "train_seconds": seconds,
        "success": score["greedy_success_rate"],
        "steps_ratio": score["steps_ratio"],
        "fewest": opt.optimal_expected_steps,
        "met": met(score),
    }


def learn(data, frames, cfg, egreedy, replay_buffer, loss_module, optim, target_updater) -> None:
    """The DQN recipe's update on one collected batch: epsilon, the buffer, then (past ``learning_starts``)
    ``gradient_steps`` of (sample, Huber TD loss, clipped Adam step, target update)."""
    egreedy.step(data.numel())
    replay_buffer.extend(data.reshape(-1))
    if frames < cfg.learning_starts:
        return
    for group in optim.param_groups:
        group["lr"] = dqn.lr_at(cfg, frames - data.numel())  # as the recipe: the frames before this batch
    for _ in range(cfg.gradient_steps):
        loss = loss_module(replay_buffer.sample())["loss"]
        optim.zero_grad(set_to_none=True)
        loss.backward()
        torch.nn.utils.clip_grad_norm_(loss_module.parameters(), cfg.max_grad_norm)
        optim.step()
        target_updater.step()


def run_dqn(mdp, opt, layout, size: int, seed: int, args) -> dict:
    """DQN until the judge's aims are met or the frame budget is spent; the row of the last judgement."""
    seed_everything(seed)
    cfg = dataclasses.replace(
        dqn.Config(),
        frames=args.frames,
        exploration_frames=args.frames // 4,
        hidden=tuple(args.hidden),
        gamma=0.99,
        lr=args.lr,
        lr_schedule="constant",  # as the committed rows ran
        learning_starts=1_000,
    )
    base = QMazeEnv(layout, batch_size=cfg.num_envs, move_prob=MOVE_PROB, max_steps=mdp.max_steps, seed=seed)
    env = TransformedEnv(base, RewardScaling(loc=0.0, scale=1.0 / size**2))
    actor = q_actor(mdp.num_states, cfg.hidden, base.action_spec_unbatched)
    policy, egreedy = dqn.make_exploration(actor, base, cfg)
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
    cells = torch.arange(mdp.num_states)
    frames, train, next_judge, row = 0, 0.0, args.judge_every, {}
    t = time.perf_counter()
    for data in collector:
        frames += data.numel()
        learn(data, frames, cfg, egreedy, replay_buffer, loss_module, optim, target_updater)
        if frames >= next_judge or frames >= cfg.frames:
            train += time.perf_counter() - t
            next_judge += args.judge_every
            with torch.no_grad():
                greedy = actor.module[0](cells).argmax(-1)  # the network's greedy move in every cell
            score = score_policy(mdp, opt, greedy, 1.0)
            row = row_of("DQN (one-hot cell)", size, args.current_layout, seed, frames, train, score, opt)
            print(json.dumps(row), flush=True)
            if row["met"]:
                break
            t = time.perf_counter()
    collector.shutdown()
    return row


def run_table(mdp, opt, size: int, seed: int, args, solve: bool) -> dict:
    """Tabular Q-learning (8 agents, zero init, DQN's epsilon schedule), or the solve preset, judged at each of the
    same frame marks."""
    if solve:
        preset = PRESETS["solve"]
        q = torch.full((mdp.num_states, 4), float(mdp.reward.max()))
        kw = dict(num_envs=100, planning=preset["planning"], eps_init=preset["eps_init"], gamma=1.0)
        name = "tabular: solve preset (Dyna-Q n=8, optimistic)"
    else:
        q = torch.zeros(mdp.num_states, 4)
        kw = dict(num_envs=8, planning=0, eps_init=1.0, eps_end=0.04, gamma=0.99)
        name = "tabular Q-learning (8 agents, zero init)"
    steps = max(1, min(256, args.judge_every // kw["num_envs"]))  # a call's frames within a judgement's
    engine = TabularEngine(mdp, q, alpha=0.1, seed=seed, steps_per_call=steps, compile="auto", **kw)
    frames, train, row = 0, 0.0, {}
    while frames < args.frames:
        t, mark = time.perf_counter(), min(args.frames, (frames // args.judge_every + 1) * args.judge_every)
        while frames < mark:
            frames += int(engine.run_call()["frames"])
        train += time.perf_counter() - t
        score = score_policy(mdp, opt, q.argmax(-1), 1.0)
        row = row_of(name, size, args.current_layout, seed, frames, train, score, opt)
        if row["met"]:
            break
    print(json.dumps(row), flush=True)
    return row


def table(path: Path) -> str:
    rows = [json.loads(line) for line in path.read_text().splitlines() if line.strip()]
    lines = [
        "| size | method | runs meeting the aims | frames to the aims (median) | training s (median) "
        "| success / steps ratio at the end (worst) |",
        "|---|---|---|---|---|---|",
    ]
    keys = sorted({(r["size"], r["method"]) for r in rows})
    for size, method in keys:
        rs = [r for r in rows if r["size"] == size and r["method"] == method]
        ok = [r for r in rs if r["met"]]
        med = lambda xs: sorted(xs)[len(xs) // 2] if xs else None  # noqa: E731
        worst = min(rs, key=lambda r: (r["success"], -r["steps_ratio"]))
        frames = med([r["frames"] for r in ok])
        secs = med([r["train_seconds"] for r in ok])
        lines.append(
            f"| {size} | {method} | {len(ok)}/{len(rs)} | {'-' if frames is None else f'{frames:,}'} | "
            f"{'-' if secs is None else f'{secs:.1f}'} | {worst['success']:.1%} / {worst['steps_ratio']:.3f}x |"
        )
    return "\n".join(lines)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--sizes", type=int, nargs="+", default=[15, 40])
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2], help="layout and learner seeds, one each")
    p.add_argument("--frames", type=int, default=200_000)
    p.add_argument("--judge-every", type=int, default=10_240)
    p.add_argument("--hidden", type=int, nargs="+", default=[256])
    p.add_argument("--lr", type=float, default=1e-3)
    p.add_argument("--out", type=Path)
    p.add_argument("--table", type=Path, help="print the markdown table of a JSON-lines file and exit")
    args = p.parse_args()
    if args.table:
        print(table(args.table))
        return
    torch.set_num_threads(1)
    for size in args.sizes:
        for seed in args.seeds:
            args.current_layout = 1000 + seed  # layouts no test uses
            layout = prim_maze(size, seed=args.current_layout)
            mdp = FiniteMDP.from_maze(MazeModel(layout), MOVE_PROB, 10 * size * size)
            opt = solve_optimum(mdp, 1.0)
            rows = [
                run_dqn(mdp, opt, layout, size, seed, args),
                run_table(mdp, opt, size, seed, args, solve=False),
                run_table(mdp, opt, size, seed, args, solve=True),
            ]
            if args.out:
                with args.out.open("a") as f:
                    f.writelines(json.dumps(r) + "\n" for r in rows)


if __name__ == "__main__":
    main()
