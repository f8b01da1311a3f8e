"""What happens inside A2C's update over a run: the measurements behind docs/benchmarks.md's stability section.

The loop is the recipe's (``recipes/a2c_cartpole.py``: the same env, models, GAE, A2CLoss, optimiser, schedule and
clipping, in the same order from the same seed), with probes between its stages, so ``--check`` can confirm that
its last model's test equals the recipe's for the same seed and flags. Per window of 10,000 frames it prints:

- ``eval``: the greedy 20-episode evaluation at the window's end; ``ret``: the training episodes' mean return;
- ``H``: the policy's entropy (nats; 0.69 is uniform over CartPole's 2 actions); ``|A|``: the mean absolute
  advantage; ``V``: the mean value;
- ``Vtrunc`` / ``Vterm``: the critic's mean absolute error ``|V(s) - target|`` on the transitions whose next state is
  truncated (the time limit) / terminated (the pole fell or the cart left); ``nterm``: how many terminated;
- ``boot``: the largest ``|target - (r + gamma V(s'))|`` at a truncation and ``|target - r|`` at a termination (both
  0 when truncation bootstraps and termination does not);
- ``gA`` / ``g``: the actor's gradient norm and the whole (actor and critic) norm before clipping;
- ``step/lr``: the actor's largest per-parameter step over the learning rate (RMSprop's is at most
  ``1 / sqrt(1 - alpha) = 10``: the current gradient far above its running scale).

    python benchmarks/diagnose_a2c.py --seed 100 --frames 200000
    python benchmarks/diagnose_a2c.py --seed 100 --frames 200000 --set '{"lr": 0.002}' --check
"""

from __future__ import annotations

import argparse
import json
import tempfile
from pathlib import Path

import torch
from torchrl.collectors import Collector
from torchrl.objectives import A2CLoss
from torchrl.objectives.value import GAE

from pipeline.algos import a2c
from pipeline.algos.protocol import EVAL_SEED, TEST_SEED
from pipeline.algos.record import TrainingRecord
from pipeline.analysis.evaluation import evaluate, evaluate_env
from pipeline.envs import make_env, time_limit
from pipeline.run.launch import run_recipe
from pipeline.run.runtime import seed_everything

COLUMNS = ("frames", "eval", "ret", "H", "|A|", "V", "Vtrunc", "Vterm", "nterm", "boot", "gA", "g", "step/lr", "lr")


def diagnose(cfg: a2c.Config, window: int = 10_000) -> tuple[list[dict], float]:
    """The recipe's loop with probes; returns the per-window rows and the last model's 100-play test mean."""
    torch.set_num_threads(1)
    seed_everything(cfg.seed)
    env = make_env(cfg.env_id, num_envs=cfg.num_envs, seed=cfg.seed, backend=cfg.backend)
    eval_env = make_env(cfg.env_id, num_envs=cfg.eval_episodes, backend=cfg.backend)
    actor, critic = a2c.make_models(env, cfg, torch.device("cpu"))
    advantage = GAE(gamma=cfg.gamma, lmbda=cfg.gae_lambda, value_network=critic, average_gae=cfg.normalize_advantage)
    loss_module = A2CLoss(
        actor,
        critic,
        entropy_coeff=cfg.entropy_coef,
        critic_coeff=cfg.critic_coef,
        loss_critic_type=cfg.critic_loss,
        functional=False,  # as the recipe's
    )
    reward_scaling = a2c.make_reward_scaling(cfg)
    optim = a2c.make_optimizer(cfg, loss_module.parameters())
    params = list(loss_module.parameters())
    actor_params = [p for p in actor.parameters() if p.requires_grad]
    collector = Collector(
        env,
        actor,
        frames_per_batch=cfg.num_envs * cfg.steps,
        total_frames=-1,
        auto_register_policy_transforms=False,
        track_traj_ids=False,
    )
    record = TrainingRecord()
    rows, acc, next_row = [], {}, window

    def add(name, value, how="mean"):
        acc.setdefault(name, (how, []))[1].append(float(value))

    for data in collector:
        if reward_scaling is not None:
            reward_scaling(data)
        with torch.no_grad():
            advantage(data)
            nxt_trunc = data["next", "truncated"].squeeze(-1) & ~data["next", "terminated"].squeeze(-1)
            nxt_term = data["next", "terminated"].squeeze(-1)
            value, target = data["state_value"].squeeze(-1), data["value_target"].squeeze(-1)
            reward = data["next", "reward"].squeeze(-1)
            probs = data["logits"].softmax(-1)
            add("H", -(probs * probs.clamp_min(1e-12).log()).sum(-1).mean())
            add("|A|", data["advantage"].abs().mean())
            add("V", value.mean())
            if nxt_trunc.any():
                add("Vtrunc", (value - target)[nxt_trunc].abs().mean())
                next_value = critic(data["next"][nxt_trunc].select("observation").clone())["state_value"].squeeze(-1)
                add("boot", (target[nxt_trunc] - reward[nxt_trunc] - cfg.gamma * next_value).abs().max(), "max")
            if nxt_term.any():
                add("Vterm", (value - target)[nxt_term].abs().mean())
                add("nterm", nxt_term.sum(), "sum")
                add("boot", (target[nxt_term] - reward[nxt_term]).abs().max(), "max")
        losses = loss_module(data)
        loss = sum(v for k, v in losses.items() if k.startswith("loss_"))
        lr = a2c.lr_at(cfg, record)
        a2c.set_lr(optim, lr)
        optim.zero_grad(set_to_none=True)
        loss.backward()
        add("gA", torch.cat([p.grad.flatten() for p in actor_params]).norm())
        grad_norm = torch.nn.utils.clip_grad_norm_(params, cfg.max_grad_norm)
        add("g", grad_norm)
        before = [p.detach().clone() for p in actor_params]
        optim.step()
        with torch.no_grad():
            step = torch.cat([(p - b).flatten() for p, b in zip(actor_params, before, strict=True)]).abs().max()
            add("step/lr", step / max(lr, 1e-12), "max")
        done = data["next", "done"].squeeze(-1)
        finished = data["next", "episode_reward"].squeeze(-1)[done]
        record.add_update(data.numel(), finished, losses, loss, data["advantage"], grad_norm)
        if record.frames >= next_row:
            next_row += window
            out = evaluate_env(eval_env, actor, time_limit(cfg.env_id), EVAL_SEED, deterministic=True)
            row = {"frames": record.frames, "eval": out["returns"].float().mean().item(), "lr": lr}
            row["ret"] = record.recent_mean()
            for name, (how, values) in acc.items():
                row[name] = {"mean": sum(values) / len(values), "max": max(values), "sum": sum(values)}[how]
            rows.append(row)
            acc.clear()
        if a2c.out_of_budget(cfg, record):
            break
    collector.shutdown()
    test = evaluate(cfg.env_id, actor, cfg.test_episodes, TEST_SEED, backend=cfg.backend, deterministic=True)
    return rows, test["returns"].float().mean().item()


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--seed", type=int, default=100)
    parser.add_argument("--frames", type=int, default=200_000)
    parser.add_argument("--set", default="{}", help="a2c.Config fields as JSON, e.g. '{\"lr\": 0.002}'")
    parser.add_argument("--check", action="store_true", help="run the recipe too: the same last-model test")
    parser.add_argument("--json", type=Path, default=None, help="write the rows here")
    args = parser.parse_args()
    fields = json.loads(args.set)
    cfg = a2c.Config(seed=args.seed, frames=args.frames, early_stop=0, progress=False, **fields)
    rows, test = diagnose(cfg)
    print("  ".join(f"{c:>8}" for c in COLUMNS))
    for r in rows:
        print("  ".join(f"{r.get(c, float('nan')):>8.3g}" for c in COLUMNS))
    print(f"last model's 100-play test: {test:.1f}")
    if args.json:
        args.json.write_text(json.dumps({"config": fields, "seed": args.seed, "test": test, "rows": rows}))
    if args.check:
        with tempfile.TemporaryDirectory() as tmp:
            s = run_recipe("a2c_cartpole", a2c.Config(**{**vars(cfg), "out": Path(tmp) / "run"}))
        same = "the same" if s["test"]["mean"] == test else "DIFFERENT"
        print(f"the recipe's last-model test, same seed and flags: {s['test']['mean']:.1f} ({same})")


if __name__ == "__main__":
    main()
