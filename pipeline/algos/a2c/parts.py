"""The stages of A2C that its recipe builds: the models (with the compile fallback), the optimiser, the reward
scale, and the checkpoint a resumed run reads (the session writes and restores it: ``pipeline.algos.session``)."""

from __future__ import annotations

import warnings

import torch
from torchrl.envs import RewardScaling
from torchrl.modules import MLP

from pipeline.algos import session
from pipeline.algos.a2c.config import Config, resumed_config, validate
from pipeline.modules.actor_critic import make_actor_critic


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


def prepare(cfg: Config) -> tuple[Config, dict | None]:
    """The config to run and, with ``--resume``, the checkpoint (:func:`pipeline.algos.session.prepare`)."""
    return session.prepare(cfg, resumed_config, validate, "an A2C", ())
