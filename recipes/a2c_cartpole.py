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

import torch
from torchrl.collectors import Collector
from torchrl.objectives import A2CLoss
from torchrl.objectives.value import GAE

from pipeline.algos import a2c
from pipeline.algos.session import TrainingSession
from pipeline.envs import make_env
from pipeline.run.cli import flag_value, run_cli

Config = a2c.Config


def main(cfg: Config) -> dict:
    # Resume: the stored config and the checkpoint, read (and the config checked) before anything is written
    cfg, ckpt = a2c.prepare(cfg)
    terms = ("actor", "critic", "entropy")
    session = TrainingSession(cfg, a2c.RECIPE, budget=a2c.budget(cfg), checkpoint=ckpt, loss_terms=terms)
    with session:  # the run directory, seeded; from here Ctrl-C ends with a checkpoint
        # Create env: num_envs batched copies for training, one copy per episode of a greedy evaluation
        env = make_env(cfg.env_id, num_envs=cfg.num_envs, seed=cfg.seed, device=session.device, backend=cfg.backend)
        eval_env = make_env(cfg.env_id, num_envs=cfg.eval_episodes, device=session.device, backend=cfg.backend)

        # Create models: the actor pi(a|s) and the critic V(s), shaped by the env's specs
        actor, critic = a2c.make_models(env, cfg, session.device)

        # Create advantage: GAE; lambda 1 is A2C's n-step advantage sum_k gamma^k r_t+k + gamma^n V(s_t+n) - V(s_t)
        advantage = GAE(
            gamma=cfg.gamma, lmbda=cfg.gae_lambda, value_network=critic, average_gae=cfg.normalize_advantage
        )

        # Create loss: -log pi(a|s) A + critic_coef (V - target)^2 - entropy_coef H(pi), on the networks themselves
        # (functional=False: without a target network there is no need to swap parameters in at every call)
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
            device=session.device,
            auto_register_policy_transforms=False,
            track_traj_ids=False,
        )

        # Create logger: TensorBoard under <run>/tb; a resumed run restores every part from its checkpoint here
        session.attach(actor=actor, model=loss_module, optim=optim, collector=collector, env=env, eval_env=eval_env)

        # Training loop: collect, advantage, loss, one clipped gradient step; the session logs, evaluates,
        # checkpoints and stops (budget, early stop, Ctrl-C)
        for data in session.batches():
            if reward_scaling is not None:
                reward_scaling(data)
            with torch.no_grad():
                advantage(data)
            losses = loss_module(data)
            loss = sum(v for k, v in losses.items() if k.startswith("loss_"))
            lr = a2c.lr_at(cfg, session.record)
            a2c.set_lr(optim, lr)
            optim.zero_grad(set_to_none=True)
            loss.backward()
            grad_norm = torch.nn.utils.clip_grad_norm_(params, cfg.max_grad_norm)
            optim.step()
            session.after_update(data, losses, loss, data["advantage"], grad_norm, extra={"train/lr": lr})

    # Test: a last evaluation, the final checkpoint, the 100-play test of the last and the best model
    test_last, test_best = session.test()

    # Report: the plots, summary.json last (a run with one is a finished run), the printed table
    summary = a2c.summarize(cfg, session.record, test_last, test_best, networks=(actor, critic))
    a2c.plot_curves(session.record, session.dir)
    session.finish(summary)
    print(a2c.report(summary, session.dir))
    return summary


def defaults(argv) -> Config:
    # the preset's values and the env id's own defaults (a2c.PRESETS, a2c.ENV_DEFAULTS); flags given beside them win
    return a2c.config_for(
        flag_value(argv, "--env-id", "--env_id") or Config.env_id, flag_value(argv, "--preset") or Config.preset
    )


if __name__ == "__main__":
    run_cli(Config, main, defaults=defaults)
