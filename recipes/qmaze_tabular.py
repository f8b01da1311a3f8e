"""Tabular TD learning on the slippery QMaze (or a gymnasium toy-text env), stage by stage, judged by the exact
optimum: env -> Collector -> TabularTDLoss -> SGD(lr=alpha) -> logger, or the same learner on the fused engine.

    python recipes/qmaze_tabular.py                          # size 40: the fewest expected steps to the exit
    python recipes/qmaze_tabular.py --sizes 15 40 100 200    # up to 500 where memory allows
    python recipes/qmaze_tabular.py --preset coursework      # the coursework report's Fig 2.1 (gamma 0.9), explained
    python recipes/qmaze_tabular.py --preset fig2.2          # its Fig 2.2 (alpha 0.01, gamma 0.8), beside its figures
    python recipes/qmaze_tabular.py --env-id FrozenLake-v1
    python recipes/qmaze_tabular.py --planning 0 --init 0    # plain Q-learning; --rule sarsa / double_q, --bonus 1

With SGD at lr = alpha, the TD loss 0.5 (Q(s,a) - target)^2, target = r + gamma (1 - terminated) max_a' Q(s',a'),
is exactly the Q-learning update Q <- Q + alpha (target - Q). This file is the one definition of the chain; the
pieces are in ``pipeline.algos.tabular_td``, ``pipeline.modules``, ``pipeline.losses`` and ``pipeline.tabular``.
"""

from __future__ import annotations

import time

import torch
from torchrl.collectors import Collector

from pipeline.algos import tabular_td
from pipeline.losses.dyna import DynaPlanningLoss
from pipeline.losses.q_learning import TabularTDLoss
from pipeline.modules.dyna import DynaModel, VisitCounts
from pipeline.modules.qtable import explorative_policy, q_value_module
from pipeline.run.cli import run_cli
from pipeline.run.config import config_dict, start_run
from pipeline.run.logger import drop_events, log_metadata, open_logger
from pipeline.run.progress import progress
from pipeline.run.rundir import release_lock, write_json
from pipeline.tabular.engine import TabularEngine
from pipeline.tabular.scoring import judge_steps, score_policy, solve_optimum

Config = tabular_td.Config


def train_collector(cfg: Config, task: tabular_td.Task, qmodule, log: tabular_td.EpisodeLog) -> int:
    """The TorchRL chain on one task until the episode budget; returns the frames."""
    # Create env: num_envs batched QMazes (RewardSum, StepCounter) or the gymnasium env
    env = task.make_env(cfg, cfg.num_envs, cfg.seed)
    S, A = task.mdp.num_states, task.mdp.num_actions

    # Create policy: epsilon-greedy over the Q table, epsilon decayed per finished episode
    policy = explorative_policy(qmodule, cfg.eps_init, cfg.eps_end, cfg.eps_decay)

    # Create loss: the TD target of the rule (q_learning, sarsa, double_q), with the count bonus if asked
    visits = VisitCounts(S, A) if cfg.bonus > 0 else None
    loss_module = TabularTDLoss(qmodule, cfg.gamma, cfg.rule, seed=cfg.seed, bonus=cfg.bonus, visits=visits)

    # Create optimiser: SGD at lr = alpha is the tabular update
    optim = torch.optim.SGD(qmodule.parameters(), lr=cfg.alpha)

    # Create planner (Dyna-Q): a model of outcome counts, expected updates on it with SGD at lr 1
    model = DynaModel(S, A, cfg.model_slots) if cfg.planning else None
    planner = DynaPlanningLoss(qmodule, model, cfg.gamma, cfg.bonus, visits) if cfg.planning else None
    plan_optim = torch.optim.SGD(qmodule.parameters(), lr=1.0)
    rng = torch.Generator().manual_seed(cfg.seed)

    # Create collector
    collector = Collector(
        env, policy, frames_per_batch=cfg.num_envs * cfg.steps, total_frames=-1, auto_register_policy_transforms=False
    )

    # Training loop: collect, update, plan, log
    frames = 0
    for data in collector:
        if visits is not None:
            visits.update(data)
        losses = loss_module(data)
        optim.zero_grad(set_to_none=True)
        losses["loss_td"].backward()
        optim.step()
        if model is not None:
            model.update(data)
            for _ in range(cfg.steps):
                planned = model.sample_pairs(torch.rand(cfg.planning * cfg.num_envs, generator=rng))
                plan_optim.zero_grad(set_to_none=True)
                planner(planned)["loss_planning"].backward()
                plan_optim.step()
        frames += data.numel()
        done = data["next", "done"].squeeze(-1)
        if done.any():
            log.add(
                data["next", "episode_reward"].squeeze(-1)[done].tolist(),
                data["next", "step_count"].squeeze(-1)[done].tolist(),
            )
            policy[-1].step(int(done.sum()))
        log.logger.log_scalar(f"loss/{log.tag}/td_error", losses["td_error"].item(), step=frames)
        if log.done:
            break
    collector.shutdown()
    env.close(raise_if_closed=False)
    return frames


def train_fused(cfg: Config, task: tabular_td.Task, table: torch.Tensor, log: tabular_td.EpisodeLog):
    """The same Q-learning on the fused engine (policy, step and update in one compiled scan); returns
    (frames, compile seconds, compiled?)."""
    # Create engine over the task's transition table, updating ``table`` in place
    engine = TabularEngine(
        task.mdp,
        table,
        num_envs=cfg.num_envs,
        alpha=cfg.alpha,
        gamma=cfg.gamma,
        eps_init=cfg.eps_init,
        eps_end=cfg.eps_end,
        decay=cfg.eps_decay,
        bonus=cfg.bonus,
        planning=cfg.planning,
        replay=tabular_td.replays(cfg),
        solve_every=tabular_td.solves_every(cfg),
        model_slots=cfg.model_slots,
        seed=cfg.seed,
        steps_per_call=cfg.fused_steps,
        compile=cfg.compile,  # auto: the engine compiles once its estimate says that pays
    )
    # Training loop: fused_steps steps per call, then log (by default the engine compiles once it finds that pays)
    frames = 0
    while not log.done:
        batch = engine.run_call(cfg.episodes)
        frames += int(batch["frames"])
        log.add(batch["episode_reward"].tolist(), batch["step_count"].tolist())
        log.logger.log_scalar(f"loss/{log.tag}/td_error", batch["td_error"].item(), step=frames)
    return frames, engine.compile_seconds, engine.compiled


def main(cfg: Config) -> dict:
    # Resume: the finished sizes and the stored config, checked before anything is written
    cfg, done = tabular_td.prepare(cfg)
    run = start_run(cfg, tabular_td.RECIPE)
    torch.set_num_threads(1)
    # one compiled engine per size: keep dynamo from falling back to eager after its default 8
    torch._dynamo.config.cache_size_limit = max(torch._dynamo.config.cache_size_limit, 4 * len(cfg.sizes) + 8)

    # Create logger; a resumed run drops the events of the size it had not finished, which runs again whole
    if cfg.resume is not None:
        again = [f"/{cfg.env_id or f'size{n}'}/" for n in tabular_td.tasks_left(cfg, done)]
        first = () if done else ("metadata", "_hparams_")  # logged again below when nothing had finished
        drop_events(run.dir, lambda tag: any(part in tag for part in again) or tag.startswith(first))
    logger = open_logger(run.dir)
    if not done:
        log_metadata(logger, run.record, config_dict(cfg))

    runs = list(done)
    for size in tabular_td.tasks_left(cfg, done):
        # Create the task (layout, transition table) and its exact optimum (value iteration); this size's budget
        cfg_size = tabular_td.at_size(cfg, size)
        task = tabular_td.make_task(cfg, size)
        opt = solve_optimum(task.mdp, cfg.gamma)

        # Create the Q table as a TensorDictModule, optimistic to the largest reward (less the Manhattan distance)
        init, start = tabular_td.initial_value(cfg, task), tabular_td.initial_table(cfg, task)
        qmodule = q_value_module(
            task.mdp.num_states, task.mdp.num_actions, num_tables=2 if cfg.rule == "double_q" else 1, init=start
        )

        # Train on the collector chain or the fused engine (train_seconds leaves out the one-off compile)
        tag = cfg.env_id or f"size{size}"
        bar = progress(total=cfg_size.episodes, desc=tag, unit="ep", enabled=cfg.progress)
        log = tabular_td.EpisodeLog(cfg_size, logger, tag, bar)
        engine = tabular_td.engine_of(cfg)
        t0 = time.perf_counter()
        if engine == "fused":
            frames, compile_seconds, compiled = train_fused(cfg_size, task, qmodule.module.tables.data[0], log)
            engine = "fused" if compiled else "fused (eager)"
        else:
            frames, compile_seconds = train_collector(cfg_size, task, qmodule, log), 0.0
        train_seconds = time.perf_counter() - t0 - compile_seconds
        bar.close()

        # Evaluate exactly: the greedy policy's success, expected steps and value gap to V*; with a coursework
        # preset, what its exploration costs per episode
        greedy = qmodule.module.values.argmax(-1)
        score = score_policy(task.mdp, opt, greedy, cfg.gamma, work=judge_steps(task.mdp, opt))  # bounds past it
        for name in ("greedy_success_rate", "steps_ratio", "greedy_expected_steps", "normalised_gap"):
            if score[name] is not None:  # None: inf steps, or a value beyond the solver's precision
                logger.log_scalar(f"eval/{tag}/{name}", score[name], step=len(log.returns))
        timing = dict(frames=frames, train_seconds=train_seconds, compile_seconds=compile_seconds)
        entry = tabular_td.entry_of(cfg_size, task, opt, log, score=score, init=init, engine=engine, **timing)
        runs.append({**entry, **tabular_td.exploration_of(cfg_size, task, opt, greedy, len(log.returns))})
        tabular_td.save_outputs(cfg, task, opt, qmodule, greedy, run.dir / tag)
        logger.experiment.flush()  # the size's events reach the disk before it counts as finished
        write_json(run.dir / tabular_td.PROGRESS, runs)  # a killed run resumes at the next size
    logger.experiment.close()

    # Report
    summary = tabular_td.summarize(cfg, runs)
    write_json(run.dir / "summary.json", summary)
    release_lock(run.dir)
    print(tabular_td.report({**summary, "run_dir": str(run.dir)}))
    return {**summary, "run_dir": str(run.dir)}


defaults = tabular_td.command_line_defaults  # the preset's values; flags given beside them win

if __name__ == "__main__":
    run_cli(Config, main, defaults=defaults)
