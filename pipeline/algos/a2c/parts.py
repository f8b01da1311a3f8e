"""The stages of A2C that its recipe builds and the state it checkpoints: the models (with the compile
fallback), the optimiser, the reward scale, the budget's progress, the checkpoint."""

from __future__ import annotations

import warnings
from pathlib import Path

import torch
from torchrl.envs import RewardScaling
from torchrl.modules import MLP

from pipeline.algos.a2c.config import Config, budget_frames, resumed_config, validate
from pipeline.algos.record import TrainingRecord
from pipeline.modules.actor_critic import make_actor_critic
from pipeline.run.checkpoint import env_state, load_checkpoint, load_env_state, restore_rng, save_checkpoint
from pipeline.run.errors import ConfigError
from pipeline.run.progress import progress


def compile_networks(modules: list[torch.nn.Module], device) -> bool:
    """``torch.compile`` every MLP of the actor and critic in place (state dict keys unchanged), compiled now
    by one forward and backward on zeros; ``False``, with a warning, when that fails (the networks are then
    unusable: rebuild them eager)."""
    try:
        for net in {id(m): m for module in modules for m in module.modules() if isinstance(m, MLP)}.values():
            net.compile(dynamic=True)
            net(torch.zeros(2, net.in_features, device=device)).sum().backward()
            net.zero_grad(set_to_none=True)
        return True
    except Exception as err:  # a missing C++ compiler, an unsupported op or backend: any of many kinds
        first = (str(err).splitlines() or [""])[0][:200]
        warnings.warn(f"--compile: torch.compile failed ({type(err).__name__}: {first}); running eager", stacklevel=2)
        return False


def make_models(env, cfg: Config, device: torch.device, return_log_prob: bool = False):
    """The actor pi(a|s) and critic V(s) for ``env``'s specs; with ``cfg.compile`` their MLPs compiled in place,
    or, when compiling fails, rebuilt eager from the same torch RNG state (the same weights as an eager run).
    The actor writes no ``action_log_prob`` (``A2CLoss`` recomputes it with gradients); ``return_log_prob=True``
    for a loss that reads the sampling policy's, such as TorchRL's ``ClipPPOLoss``."""
    rng = torch.get_rng_state()
    cuda_rng = torch.cuda.get_rng_state_all() if cfg.compile and torch.cuda.is_available() else None

    def build():
        return make_actor_critic(
            env,
            cfg.hidden,
            cfg.activation,
            cfg.shared,
            device=device,  # noqa: E731
            log_std_init=cfg.log_std_init,
            loc_bound=cfg.loc_bound,
            return_log_prob=return_log_prob,
        )

    actor, critic = build()
    if cfg.compile and not compile_networks([actor, critic], device):
        torch.set_rng_state(rng)
        if cuda_rng is not None:
            torch.cuda.set_rng_state_all(cuda_rng)
        actor, critic = build()
    return actor, critic


def make_optimizer(cfg: Config, params) -> torch.optim.Optimizer:
    """Adam or RMSprop (alpha 0.99, as SB3's and rl-zoo's A2C) over ``params`` at ``cfg.lr``."""
    params = list(params)
    if cfg.optimizer == "adam":
        return torch.optim.Adam(params, lr=cfg.lr, eps=cfg.optim_eps)
    return torch.optim.RMSprop(params, lr=cfg.lr, eps=cfg.optim_eps, alpha=0.99)


def make_reward_scaling(cfg: Config) -> RewardScaling | None:
    """The learner's reward scale as TorchRL's ``RewardScaling`` applied to each batch (on the env it would make a
    torch env a ``TransformedEnv``, stepped by TorchRL's generic path); the episode returns stay unscaled."""
    if cfg.reward_scale == 1:
        return None
    return RewardScaling(loc=0.0, scale=cfg.reward_scale, in_keys=[("next", "reward")])


def set_lr(optim: torch.optim.Optimizer, lr: float) -> None:
    for group in optim.param_groups:
        group["lr"] = lr


def out_of_budget(cfg: Config, record: TrainingRecord) -> bool:
    """The budget is spent: episodes with ``--episodes``, frames (or vector steps) otherwise."""
    return record.episodes >= cfg.episodes if cfg.episodes else record.frames >= budget_frames(cfg)


def progress_bar(cfg: Config, record: TrainingRecord):
    return progress(
        total=cfg.episodes or budget_frames(cfg),
        initial=record.episodes if cfg.episodes else record.frames,
        unit="ep" if cfg.episodes else "frames",
        enabled=cfg.progress,
    )


def log_window(record: TrainingRecord, logger) -> None:
    """Log the means of the training scalars since the last window, against frames."""
    for name, value in record.window_flush().items():
        logger.log_scalar(name, value, step=record.frames)


def prepare(cfg: Config) -> tuple[Config, dict | None]:
    """The config to run and, with ``--resume``, the checkpoint: both read, and the config validated, before
    anything is written."""
    ckpt = None
    if cfg.resume is not None:
        ckpt = read_state(cfg.resume)
        cfg = resumed_config(cfg.resume)
    validate(cfg)
    return cfg, ckpt


def save_state(run_dir: Path, loss_module, optim, collector, env, record: TrainingRecord) -> None:
    """Checkpoint everything a resumed run needs to finish equal to one go."""
    save_checkpoint(
        run_dir,
        {
            "loss_module": loss_module.state_dict(),
            "optimizer": optim.state_dict(),
            "collector": collector.state_dict(),
            "env": env_state(env),
            "record": record.state(),
        },
    )


def read_state(run_dir: Path) -> dict:
    """The checkpoint of ``run_dir``, refused with one line if it is missing, half-written or foreign."""
    resumed_config(run_dir)  # a directory without a run config is refused first
    ckpt = load_checkpoint(run_dir)  # tensors and plain data only (weights_only): a crafted file is refused
    needed = {"loss_module", "optimizer", "collector", "env", "record", "torch_rng"}
    if not isinstance(ckpt, dict) or needed - set(ckpt):
        raise ConfigError(f"resume {str(run_dir)!r}: checkpoint.pt is not an A2C checkpoint", "resume")
    return ckpt


def loss_state(state: dict) -> dict:
    """A loss module's state dict (a checkpoint's, or a model file) keyed as the recipe's ``A2CLoss(...,
    functional=False)`` keys it: files written before it (``functional=True``, TorchRL's default) key the same
    tensors ``actor_network_params.*`` and ``critic_network_params.*``."""
    renamed = {}
    for key, value in state.items():
        for net in ("actor_network", "critic_network"):
            if key.startswith(f"{net}_params."):
                key = net + key[len(net) + len("_params") :]
        renamed[key] = value
    return renamed


def load_state(ckpt: dict, loss_module, optim, collector, env) -> TrainingRecord:
    """Restore a checkpoint written by :func:`save_state` (and torch's RNG); returns its record."""
    loss_module.load_state_dict(loss_state(ckpt["loss_module"]))
    optim.load_state_dict(ckpt["optimizer"])
    collector.load_state_dict(ckpt["collector"])
    load_env_state(env, ckpt["env"], collector)
    restore_rng(ckpt)
    record = dict(ckpt["record"])
    if record.get("best_state"):  # the best model so far: a copy of the loss module's state dict, keyed as it was
        record["best_state"] = loss_state(record["best_state"])
    return TrainingRecord.from_state(record)
