"""A2C on CartPole, stage by stage: env -> Collector -> GAE -> A2CLoss -> optimiser -> logger, then one loop.

    python recipes/a2c_cartpole.py                       # CartPole-v1, solves it and prints the 100-play test
    python recipes/a2c_cartpole.py --env-id Acrobot-v1
    python recipes/a2c_cartpole.py --env-id Pendulum-v1     # continuous actions, with Pendulum's own defaults
    python recipes/a2c_cartpole.py --preset coursework      # the coursework report's Task 3 A2C, as written
    python recipes/a2c_cartpole.py --resume runs/a2c_cartpole/<stamp>

This file is the one definition of the A2C chain: the sweep's trials, the cross-test, compare_algorithms and the
benchmarks run it as a command (``pipeline.run.launch.run_recipe``). Each ``# Create`` block is one stage a
user can swap (another env, loss, optimiser or logger); the pieces live in ``pipeline`` (``pipeline.algos.a2c``:
config, models, optimiser, schedule, checkpoint, report).
"""

from __future__ import annotations

import dataclasses
import time

import torch
from torchrl.collectors import Collector
from torchrl.objectives import A2CLoss
from torchrl.objectives.value import GAE

from pipeline.algos import a2c
from pipeline.algos.protocol import evaluate_now, last_and_best_plays
from pipeline.algos.record import TrainingRecord
from pipeline.envs import make_env, reward_threshold
from pipeline.run.checkpoint import StopRequest
from pipeline.run.cli import flag_value, run_cli
from pipeline.run.config import config_dict, start_run
from pipeline.run.logger import log_metadata, open_logger
from pipeline.run.rundir import release_lock, save_torch, write_json

Config = a2c.Config


def main(cfg: Config) -> dict:
    # Resume: the stored config and the checkpoint, read (and the config checked) before anything is written
    cfg, ckpt = a2c.prepare(cfg)
    with StopRequest() as stop:  # from the moment the run directory exists, Ctrl-C ends with a checkpoint
        run = start_run(dataclasses.replace(cfg, overwrite=cfg.overwrite or ckpt is not None), a2c.RECIPE)
        device = run.device
        if device.type == "cpu":
            torch.set_num_threads(1)  # small networks: one thread is fastest, and the numbers do not depend on cores

        # Create env: num_envs batched copies for training, one copy per episode of a greedy evaluation
        env = make_env(cfg.env_id, num_envs=cfg.num_envs, seed=cfg.seed, device=device, backend=cfg.backend)
        eval_env = make_env(cfg.env_id, num_envs=cfg.eval_episodes, device=device, backend=cfg.backend)

        # Create models: the actor pi(a|s) and the critic V(s), shaped by the env's specs
        actor, critic = a2c.make_models(env, cfg, device)

        # Create advantage: GAE; lambda 1 is A2C's n-step advantage sum_k gamma^k r_t+k + gamma^n V(s_t+n) - V(s_t)
        advantage = GAE(
            gamma=cfg.gamma, lmbda=cfg.gae_lambda, value_network=critic, average_gae=cfg.normalize_advantage
        )

        # Create loss: -log pi(a|s) A + critic_coef (V - target)^2 - entropy_coef H(pi); on the networks themselves
        # (functional=False: A2C has no target network, and swapping parameters in per call costs ~3% of a run)
        loss_module = A2CLoss(
            actor,
            critic,
            entropy_coeff=cfg.entropy_coef,
            critic_coeff=cfg.critic_coef,
            loss_critic_type=cfg.critic_loss,
            functional=False,
        )
        reward_scaling = a2c.make_reward_scaling(cfg)  # None at scale 1

        # Create optimiser
        optim = a2c.make_optimizer(cfg, loss_module.parameters())
        params = list(loss_module.parameters())

        # Create collector: batches of num_envs x steps frames from the current policy
        collector = Collector(
            env,
            actor,
            frames_per_batch=cfg.num_envs * cfg.steps,
            total_frames=-1,
            device=device,
            auto_register_policy_transforms=False,
            track_traj_ids=False,
        )

        # Create logger (TensorBoard under <run>/tb) and the record of the run; a resumed run picks both up
        record = TrainingRecord(
            threshold=reward_threshold(cfg.env_id), early_stop=cfg.early_stop, loss_terms=("actor", "critic", "entropy")
        )
        if ckpt is not None:
            record = a2c.load_state(ckpt, loss_module, optim, collector, env)
            logger = open_logger(run.dir, purge_step=record.frames + 1)
        else:
            logger = open_logger(run.dir)
            log_metadata(logger, run.record, config_dict(cfg))
            a2c.save_state(run.dir, loss_module, optim, collector, env, record)  # a kill at any time can resume

        # Training loop: collect, update, log, evaluate, checkpoint; until the budget or the early stop
        bar = a2c.progress_bar(cfg, record)
        tick = time.perf_counter()
        finished_already = a2c.out_of_budget(cfg, record) or record.should_stop()  # a resumed run that had ended
        for data in collector if not finished_already else ():
            # Update: advantage, loss, one clipped gradient step
            if reward_scaling is not None:
                reward_scaling(data)
            with torch.no_grad():
                advantage(data)
            losses = loss_module(data)
            loss = sum(v for k, v in losses.items() if k.startswith("loss_"))
            lr = a2c.lr_at(cfg, record)
            a2c.set_lr(optim, lr)
            optim.zero_grad(set_to_none=True)
            loss.backward()
            grad_norm = torch.nn.utils.clip_grad_norm_(params, cfg.max_grad_norm)
            optim.step()

            # Log: the finished episodes and the update's metrics, as means over log_every updates
            done = data["next", "done"].squeeze(-1)
            finished = data["next", "episode_reward"].squeeze(-1)[done]
            metrics = record.add_update(data.numel(), finished, losses, loss, data["advantage"], grad_norm)
            record.train_seconds += time.perf_counter() - tick
            record.window_add({**metrics, "train/lr": lr})
            if record.updates % cfg.log_every == 0:
                a2c.log_window(record, logger)
            bar.update(len(finished) if cfg.episodes else data.numel())
            bar.set_postfix(
                ret=f"{record.recent_mean():.0f}", fps=f"{record.frames / max(record.train_seconds, 1e-9):,.0f}"
            )

            # Evaluate: greedy, on fixed seeds, off the training clock
            if cfg.eval_every and record.frames >= record.next_eval(cfg.eval_every):
                evaluate_now(eval_env, actor, loss_module, record, cfg.env_id, logger)
            if record.should_stop() or a2c.out_of_budget(cfg, record) or stop.requested:
                break

            # Checkpoint
            if cfg.checkpoint_every and record.updates % cfg.checkpoint_every == 0:
                a2c.save_state(run.dir, loss_module, optim, collector, env, record)
            tick = time.perf_counter()
        bar.close()
        if stop.requested:  # SIGINT / SIGTERM: the open log window stays in the checkpoint
            a2c.save_state(run.dir, loss_module, optim, collector, env, record)
            collector.shutdown()
            logger.experiment.close()
            print(
                f"{'SIGINT' if stop.signum == 2 else 'SIGTERM'}: stopped after {record.frames:,} frames; "
                f"checkpoint saved. Resume with:\n  python recipes/a2c_cartpole.py --resume {run.dir}"
            )
            raise SystemExit(130 if stop.signum == 2 else 143)
        if record.log_window:
            a2c.log_window(record, logger)

    # Test: a last evaluation, the final checkpoint, the 100-play test of the last and the best model
    if not record.evals or record.evals[-1]["frames"] != record.frames:
        evaluate_now(eval_env, actor, loss_module, record, cfg.env_id, logger)
    a2c.save_state(run.dir, loss_module, optim, collector, env, record)
    collector.shutdown()
    tested = None if finished_already else logger  # a finished run resumed: its test is in TensorBoard already
    test_last, test_best, last_state = last_and_best_plays(cfg, actor, loss_module, record, device, tested)
    save_torch(run.dir / "last_model.pt", last_state)
    save_torch(run.dir / "best_model.pt", record.best_state or last_state)
    logger.experiment.close()
    env.close(raise_if_closed=False), eval_env.close(raise_if_closed=False)

    # Report: summary.json last (a run with one is a finished run), the plots, the printed table
    summary = a2c.summarize(cfg, record, test_last, test_best, networks=(actor, critic))
    a2c.plot_curves(record, run.dir)
    write_json(run.dir / "summary.json", summary)
    release_lock(run.dir)
    print(a2c.report(summary, run.dir))
    return summary


def defaults(argv) -> Config:
    # the preset's values and the env id's own defaults (a2c.PRESETS, a2c.ENV_DEFAULTS); flags given beside them win
    return a2c.config_for(
        flag_value(argv, "--env-id", "--env_id") or Config.env_id, flag_value(argv, "--preset") or Config.preset
    )


if __name__ == "__main__":
    run_cli(Config, main, defaults=defaults)
