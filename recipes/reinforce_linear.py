"""REINFORCE with a linear softmax policy (the lecture's bonus homework), stage by stage: env -> Collector of
complete episodes -> reward-to-go -> ReinforceLoss -> Adam -> logger, with and without a learned baseline.

    python recipes/reinforce_linear.py                          # both variants, 3 seeds each, on every core
    python recipes/reinforce_linear.py --baseline with --seeds 5
    python recipes/reinforce_linear.py --env-id Acrobot-v1

This file is the one definition of the REINFORCE chain (compare_algorithms runs it as a command, one seed and
variant at a time); the pieces are in ``pipeline.algos.reinforce``. One run trains here, in this process; several
(variants x seeds) run side by side, each this file as a command with ``--seeds 1`` (``pipeline.run.parallel``:
Ray tasks on every local core, ``--cpus``, or a cluster, ``--address``), their results stored as they finish, so
``--resume <run dir>`` trains only the runs a killed study had not finished.
"""

from __future__ import annotations

import dataclasses
import os
import shutil
from pathlib import Path

import torch
from torchrl.collectors import Collector
from torchrl.objectives import ReinforceLoss

from pipeline.algos import reinforce
from pipeline.algos.session import TrainingSession
from pipeline.envs import make_env, time_limit
from pipeline.envs.memory import rollout_needs
from pipeline.modules.actor_critic import make_critic, make_linear_actor
from pipeline.run.cli import run_cli
from pipeline.run.config import config_dict, start_run
from pipeline.run.logger import log_metadata, open_logger
from pipeline.run.parallel import recipe_job_of, resumed, run_jobs, validate_study
from pipeline.run.resources import device_of, require
from pipeline.run.rundir import release_lock, write_json

Config = reinforce.Config


def train_one(cfg: Config, seed: int, baseline: bool, run_dir: Path, device: torch.device) -> dict:
    """One policy (seed, variant) into ``run_dir``: TensorBoard, models, its summary.json; returns the summary."""
    torch.manual_seed(seed)
    name = f"{'with' if baseline else 'without'} baseline, seed {seed}"
    # a run is not checkpointed: TorchRL's Collector holds its episodes in flight in its iterator, not in its
    # state_dict, so a run trained again (stopped, or its result lost) starts from its seed, its old events cleared
    if (run_dir / "tb").exists():
        shutil.rmtree(run_dir / "tb")
    session = TrainingSession(
        cfg, reinforce.RECIPE, budget=reinforce.budget(cfg), run_dir=run_dir, device=device, desc=name
    )
    with session:
        # Create env: one copy per episode of a batch, and the evaluation env
        env = make_env(cfg.env_id, num_envs=cfg.batch_episodes, seed=seed, device=device, backend=cfg.backend)
        eval_env = make_env(cfg.env_id, num_envs=cfg.eval_episodes, device=device, backend=cfg.backend)

        # Create models: a linear softmax policy; ReinforceLoss always takes a critic (without a baseline: unused)
        actor = make_linear_actor(env, device=device)
        critic = make_critic(env, cfg.critic_hidden, device=device)

        # Create loss: -log pi(a_t|s_t) A_t, and the critic's (V(s_t) - G_t)^2 with a baseline
        loss_module = ReinforceLoss(actor, critic, loss_critic_type="l2")

        # Create optimiser
        optim = reinforce.make_optimizer(cfg, actor, critic, baseline)
        params = [p for group in optim.param_groups for p in group["params"]]

        # Create collector: batches of complete episodes, polled 10 steps per copy at a time
        collector = Collector(
            env,
            actor,
            frames_per_batch=cfg.batch_episodes * 10,
            total_frames=-1,
            trajs_per_batch=cfg.batch_episodes,
            traj_format="cat",
            device=device,
            auto_register_policy_transforms=False,
        )

        # Create logger: TensorBoard under run_dir/tb
        session.attach(actor=actor, model=loss_module, optim=optim, collector=collector, env=env, eval_env=eval_env)

        # Training loop: collect, returns-to-go and advantage, loss, one gradient step; the session logs,
        # evaluates and stops
        for data in session.batches():
            data["advantage"] = advantage = reinforce.advantages(data, critic, cfg, baseline)
            losses = loss_module(data)
            loss = losses["loss_actor"] + (losses["loss_value"] if baseline else 0.0)
            optim.zero_grad(set_to_none=True)
            loss.backward()
            grad_norm = torch.nn.utils.clip_grad_norm_(params, cfg.max_grad_norm or float("inf"))
            optim.step()
            optimised = losses if baseline else losses.exclude("loss_value")  # without a baseline no critic is fitted
            session.after_update(data, optimised, loss, advantage, grad_norm)

    # Test: the 100-play test of the last and the best model; the run's summary
    test_last, test_best = session.test()
    summary = reinforce.run_summary(seed, baseline, run_dir, session.record, test_last, test_best)
    session.finish(summary)
    return summary


def check_memory(cfg: Config) -> None:
    """Refuse, before any directory is made, a run whose envs, batch of complete episodes or evaluation would need
    more memory than is available (``pipeline.run.resources``)."""
    batch = cfg.batch_episodes * (time_limit(cfg.env_id) or 1_000)  # complete episodes, up to the time limit
    label = f"batch_episodes {cfg.batch_episodes} (up to {batch:,} frames a batch)"
    needs = rollout_needs(
        cfg.env_id,
        envs=("batch_episodes", cfg.batch_episodes),
        batch=(("batch_episodes",), batch, label),
        hidden=cfg.critic_hidden,
        backend=cfg.backend,
        eval_episodes=cfg.eval_episodes,
        test_episodes=cfg.test_episodes,
    )
    require(needs, device_of(cfg.device))


def one_run(cfg: Config, baseline: bool, seed: int, run_dir: Path):
    """The job of one (variant, seed): this recipe as a command with ``--seeds 1``, into its own directory."""
    key = f"{'with' if baseline else 'without'}_baseline_seed{seed}"
    child = dataclasses.replace(
        cfg,
        seed=seed,
        seeds=1,
        baseline="with" if baseline else "without",
        out=run_dir.resolve() / "jobs" / key,
        overwrite=True,
        progress=False,
        cpus=1,
        address=None,
        resume=None,
    )
    return recipe_job_of(key, reinforce.RECIPE, child, summary=f"{reinforce.run_name(baseline, seed)}/summary.json")


def main(cfg: Config) -> dict:
    cfg = resumed(cfg, reinforce.RECIPE)
    reinforce.validate(cfg)
    validate_study(cfg)
    check_memory(cfg)
    run = start_run(cfg, reinforce.RECIPE)
    if run.device.type == "cpu":
        torch.set_num_threads(1)
    top = open_logger(run.dir)
    log_metadata(top, run.record, config_dict(cfg))
    top.experiment.close()
    # Every variant on every seed: one after another here (--cpus 1), or side by side, each this recipe as a command
    # with --seeds 1 (its directory linked where the run would be here); the same numbers either way (tested)
    pairs = [(b, seed) for b in reinforce.VARIANTS[cfg.baseline] for seed in range(cfg.seed, cfg.seed + cfg.seeds)]
    jobs = [one_run(cfg, b, seed, run.dir) for b, seed in pairs]
    of_key = {job.key: pair for job, pair in zip(jobs, pairs, strict=True)}

    def here(job):
        baseline, seed = of_key[job.key]
        return train_one(cfg, seed, baseline, run.dir / reinforce.run_name(baseline, seed), run.device)

    runs = list(run_jobs(jobs, run.dir / "results", cpus=cfg.cpus, address=cfg.address, here=here).values())
    for job, (baseline, seed) in zip(jobs, pairs, strict=True):
        link, ran = (
            run.dir / reinforce.run_name(baseline, seed),
            Path(job.kwargs["out"]) / reinforce.run_name(baseline, seed),
        )
        if ran.is_dir() and not link.exists():  # run as a command: its directory is linked where it would be here
            link.parent.mkdir(parents=True, exist_ok=True)
            link.symlink_to(os.path.relpath(ran, link.parent))
    # Report: the table over seeds, the per-episode return bands, the evaluations
    summary = reinforce.aggregate(cfg, runs)
    reinforce.plot_returns(runs, run.dir / "episode_returns.png")
    reinforce.plot_evaluations(runs, run.dir / "evaluations.png")
    write_json(run.dir / "summary.json", summary)
    release_lock(run.dir)
    print(reinforce.report(summary, run.dir))
    return summary


if __name__ == "__main__":
    run_cli(Config, main)
