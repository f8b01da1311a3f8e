"""The stages of DQN that its recipe builds, all TorchRL's pieces: the Q network (``QValueActor``) and its
epsilon-greedy policy (``EGreedyModule``), the loss (``DQNLoss``), the target updater (``HardUpdate`` /
``SoftUpdate``), the replay buffer (``TensorDictReplayBuffer`` over ``LazyTensorStorage``), and the checkpoint a
resumed run reads (the session writes and restores it: ``pipeline.algos.session``)."""

from __future__ import annotations

from tensordict.nn import TensorDictSequential
from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer
from torchrl.modules import MLP, EGreedyModule, QValueActor
from torchrl.objectives import DQNLoss, HardUpdate, SoftUpdate
from torchrl.objectives.utils import TargetNetUpdater

from pipeline.algos import session
from pipeline.algos.dqn.config import Config, resumed_config, validate
from pipeline.modules.actor_critic import ACTIVATIONS


def make_q_actor(env, hidden=(256, 256), activation: str = "relu", device=None) -> QValueActor:
    """The Q network as TorchRL's ``QValueActor``: an MLP from ``observation`` to one value per action
    (``action_value``), the greedy ``action`` (argmax) and its ``chosen_action_value``; shaped by ``env``'s specs.

    Examples:
        >>> from pipeline.envs import make_env
        >>> actor = make_q_actor(make_env("CartPole-v1", num_envs=3, seed=0), hidden=(8,))
        >>> actor(make_env("CartPole-v1", num_envs=3, seed=0).reset())["action_value"].shape
        torch.Size([3, 2])
    """
    spec = env.action_spec_unbatched
    net = MLP(
        in_features=env.observation_spec["observation"].shape[-1],
        out_features=int(spec.n),
        num_cells=list(hidden),
        activation_class=ACTIVATIONS[activation],
        device=device,
    )
    return QValueActor(net, in_keys=["observation"], spec=spec.to(device) if device is not None else spec)


def make_exploration(actor: QValueActor, env, cfg: Config) -> tuple[TensorDictSequential, EGreedyModule]:
    """The collector's policy: the greedy actor, then TorchRL's ``EGreedyModule`` (a uniform random action with
    probability epsilon, annealed linearly from ``eps_init`` to ``eps_end`` over ``exploration_frames`` by its
    ``step(frames)``); returns ``(policy, egreedy)``."""
    egreedy = EGreedyModule(
        env.action_spec_unbatched,
        eps_init=float(cfg.eps_init),
        eps_end=float(cfg.eps_end),
        annealing_num_steps=max(cfg.exploration_frames, 1),
        device=env.device,
    )
    return TensorDictSequential(actor, egreedy), egreedy


def make_loss(actor: QValueActor, cfg: Config) -> DQNLoss:
    """TorchRL's ``DQNLoss`` with a target network (``delay_value``) and the one-step TD target
    ``r + gamma (1 - terminated) Q_target(s', a')``, ``a'`` the target's argmax, or with ``cfg.double`` the online
    network's (Double DQN)."""
    loss = DQNLoss(actor, loss_function=cfg.td_loss, delay_value=True, double_dqn=cfg.double, action_space=actor.spec)
    loss.make_value_estimator(gamma=cfg.gamma)
    return loss


def make_target_updater(loss: DQNLoss, cfg: Config) -> TargetNetUpdater:
    """TorchRL's ``HardUpdate`` (a copy every ``target_update_interval`` gradient steps) or, with ``tau``, its
    ``SoftUpdate`` (Polyak averaging at every step); either's ``state_dict`` holds its step counter."""
    if cfg.tau is not None:
        return SoftUpdate(loss, tau=cfg.tau)
    return HardUpdate(loss, value_network_update_interval=cfg.target_update_interval)


def make_replay_buffer(cfg: Config, device=None) -> TensorDictReplayBuffer:
    """TorchRL's ``TensorDictReplayBuffer`` over a ``LazyTensorStorage`` of ``buffer_size`` transitions (first in,
    first out once full), sampling ``batch_size`` uniformly with replacement from torch's global RNG (which the
    checkpoint holds). Its ``state_dict`` holds the storage, the write cursor and the sampler."""
    return TensorDictReplayBuffer(
        storage=LazyTensorStorage(cfg.buffer_size, device=device if device is not None else "cpu"),
        batch_size=cfg.batch_size,
    )


def prepare(cfg: Config) -> tuple[Config, dict | None]:
    """The config to run and, with ``--resume``, the checkpoint (:func:`pipeline.algos.session.prepare`)."""
    return session.prepare(cfg, resumed_config, validate, "a DQN", ("replay_buffer", "target_updater"))
