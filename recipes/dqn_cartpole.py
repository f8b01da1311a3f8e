"""DQN on CartPole, stage by stage: env -> Collector -> replay buffer -> DQNLoss -> optimiser -> target update ->
logger, then one loop.

    python recipes/dqn_cartpole.py                         # CartPole-v1, solves it and prints the 100-play test
    python recipes/dqn_cartpole.py --double                # Double DQN
    python recipes/dqn_cartpole.py --env-id Acrobot-v1     # CartPole's defaults, untuned (docs/benchmarks.md)
    python recipes/dqn_cartpole.py --resume runs/dqn_cartpole/<stamp>

This file is the one definition of the DQN chain: the benchmark runs it as a command
(``pipeline.run.launch.run_recipe``). Each ``# Create`` block is one stage a user can swap; the pieces are
TorchRL's, built in ``pipeline.algos.dqn`` (config, Q actor, exploration, loss, target updater, replay buffer,
checkpoint, report).
"""

from __future__ import annotations

import torch
from torchrl.collectors import Collector

from pipeline.algos import dqn
from pipeline.algos.session import TrainingSession
from pipeline.envs import make_env
from pipeline.run.cli import flag_value, run_cli

Config = dqn.Config


def main(cfg: Config) -> dict:
    # Resume: the stored config and the checkpoint, read (and the config checked) before anything is written
    cfg, ckpt = dqn.prepare(cfg)
    session = TrainingSession(
        cfg,
        dqn.RECIPE,
        budget=dqn.budget(cfg),
        checkpoint=ckpt,
        loss_terms=("td",),
        desc=dqn.algorithm(cfg),
    )
    with session:  # the run directory, seeded; from here Ctrl-C ends with a checkpoint
        # Create env: num_envs batched copies for training, one copy per episode of a greedy evaluation
        env = make_env(cfg.env_id, num_envs=cfg.num_envs, seed=cfg.seed, device=session.device, backend=cfg.backend)
        eval_env = make_env(cfg.env_id, num_envs=cfg.eval_episodes, device=session.device, backend=cfg.backend)

        # Create model: Q(s, .) as a QValueActor (greedy: argmax), and the collector's policy, epsilon-greedy on it
        actor = dqn.make_q_actor(env, cfg.hidden, cfg.activation, session.device)
        policy, egreedy = dqn.make_exploration(actor, env, cfg)

        # Create loss: Huber(Q(s, a), r + gamma (1 - terminated) Q_target(s', a')), a' = argmax of the target
        # network, or (--double) of the online one
        loss_module = dqn.make_loss(actor, cfg)

        # Create target updater: copy the online network into the target every target_update_interval steps
        target_updater = dqn.make_target_updater(loss_module, cfg)

        # Create replay buffer: the last buffer_size transitions, sampled uniformly
        replay_buffer = dqn.make_replay_buffer(cfg, session.device)

        # Create optimiser
        optim = torch.optim.Adam(loss_module.parameters(), lr=cfg.lr)
        params = list(loss_module.parameters())

        # Create collector: batches of frames_per_batch frames from the epsilon-greedy policy
        collector = Collector(
            env,
            policy,
            frames_per_batch=cfg.frames_per_batch,
            total_frames=-1,
            device=session.device,
            auto_register_policy_transforms=False,
            track_traj_ids=False,
        )

        # Create logger: TensorBoard under <run>/tb; a resumed run restores every part (the replay buffer, the
        # target updater's counter and epsilon included) from its checkpoint here
        session.attach(
            actor=actor,
            model=loss_module,
            optim=optim,
            collector=collector,
            env=env,
            eval_env=eval_env,
            state={"replay_buffer": replay_buffer, "target_updater": target_updater, "exploration": egreedy},
        )

        # Training loop: collect, extend the buffer, then gradient_steps of (sample, loss, clipped step, target
        # update); the session logs, evaluates, checkpoints and stops (budget, early stop, Ctrl-C)
        for data in session.batches():
            egreedy.step(data.numel())
            replay_buffer.extend(data.reshape(-1))
            lr = dqn.lr_at(cfg, session.record.frames)
            for group in optim.param_groups:
                group["lr"] = lr
            extra = {"train/epsilon": egreedy.eps.item(), "train/lr": lr}
            if session.record.frames + data.numel() < cfg.learning_starts:
                session.after_update(data, None, None, None, None, extra=extra)  # warm-up: frames only
                continue
            td_sum, norm_sum = torch.zeros((), device=session.device), torch.zeros((), device=session.device)
            for _ in range(cfg.gradient_steps):
                loss = loss_module(replay_buffer.sample())["loss"]
                optim.zero_grad(set_to_none=True)
                loss.backward()
                norm_sum += torch.nn.utils.clip_grad_norm_(params, cfg.max_grad_norm)
                optim.step()
                target_updater.step()
                td_sum += loss.detach()
            td = td_sum / cfg.gradient_steps
            session.after_update(data, {"loss_td": td}, td, None, norm_sum / cfg.gradient_steps, extra=extra)

    # Test: a last evaluation, the final checkpoint, the 100-play test of the last and the best model
    test_last, test_best = session.test()

    # Report: the plots, summary.json last (a run with one is a finished run), the printed table
    steps = len(session.record.losses.get("td", [])) * cfg.gradient_steps
    summary = dqn.summarize(cfg, session.record, test_last, test_best, steps)
    dqn.plot_curves(session.record, session.dir, dqn.algorithm(cfg))
    session.finish(summary)
    print(dqn.report(summary, session.dir))
    return summary


def defaults(argv) -> Config:
    # the env id's own defaults (dqn.ENV_DEFAULTS); flags given beside them win
    return dqn.config_for(flag_value(argv, "--env-id", "--env_id") or Config.env_id)


if __name__ == "__main__":
    run_cli(Config, main, defaults=defaults)
