"""Actor and critic networks built from the env's specs: a softmax over discrete actions, a ``TanhNormal``
over a bounded continuous action."""

from __future__ import annotations

from tensordict.nn import AddStateIndependentNormalScale, TensorDictModule
from torch import nn
from torch.distributions import Categorical
from torchrl.data import Categorical as CategoricalSpec
from torchrl.envs import EnvBase
from torchrl.modules import MLP, ActorValueOperator, ProbabilisticActor, TanhNormal, ValueOperator

from pipeline.run.errors import ConfigError

ACTIVATIONS = {"tanh": nn.Tanh, "relu": nn.ReLU, "elu": nn.ELU}


def check_networks(
    hidden: tuple[int, ...],
    activation: str,
    shared: bool = False,
    continuous: bool = False,
    *,
    empty_ok: bool = False,
    env_id: str = "the env",
) -> None:
    """Refuse widths, an activation or a shared trunk the networks cannot take, with one :class:`ConfigError`
    naming the field (``empty_ok``: no hidden layer is allowed, a linear network; ``env_id``: named in the
    refusal of a shared trunk for continuous actions)."""
    if activation not in ACTIVATIONS:
        raise ConfigError(f"activation must be one of {tuple(ACTIVATIONS)}, got {activation!r}", "activation")
    if (not hidden and not empty_ok) or any(h < 1 for h in hidden):
        raise ConfigError(f"hidden must be positive widths, got {list(hidden)}", "hidden")
    if shared and continuous:
        raise ConfigError(f"shared is for discrete actions; {env_id} has continuous ones", "shared")


def _sizes(env: EnvBase) -> tuple[int, int]:
    """Observation width, and the number of actions (discrete) or the action's width (continuous)."""
    obs_dim = env.observation_spec["observation"].shape[-1]
    if isinstance(env.action_spec, CategoricalSpec):
        return obs_dim, int(env.action_spec.n)
    return obs_dim, int(env.action_spec.shape[-1])


def make_actor_critic(
    env: EnvBase,
    hidden: tuple[int, ...] = (64, 64),
    activation: str = "tanh",
    shared: bool = False,
    device=None,
    log_std_init: float = 0.0,
    loc_bound: float | None = 2.5,
    return_log_prob: bool = True,
) -> tuple[ProbabilisticActor, ValueOperator]:
    """A ``ProbabilisticActor`` (categorical for a ``Categorical`` action spec, ``TanhNormal`` for a bounded
    continuous one) and a ``ValueOperator`` for ``env``.

    Args:
        env: reads ``observation_spec["observation"]`` and the ``action_spec``.
        hidden: hidden layer widths (the coursework report's sweep: one layer of 32, 64 or 128; its best (128, 128)).
        activation: ``"tanh"``, ``"relu"`` or ``"elu"``.
        shared: one trunk for both heads (``ActorValueOperator``) instead of two networks (discrete only).
        log_std_init: a bounded continuous action spec gets a ``TanhNormal`` actor; its initial log-scale.
        loc_bound: the ``TanhNormal``'s location before the squash is kept within +-this (TorchRL's
            ``tanh_loc`` with ``upscale``: ``loc = bound * tanh(loc / bound)``), so the greedy action stays off
            the bounds and the location cannot run away to where every sample is squashed onto a bound (the
            seeds of A2C on Pendulum that collapsed to ~-1,500 without it); ``None``: unbounded.
        return_log_prob: the actor also writes its sample's ``action_log_prob`` (PPO's ratio reads it;
            ``A2CLoss`` and ``ReinforceLoss`` recompute the log-probability with gradients, so A2C's collector skips
            it: its cost per step is in docs/benchmarks.md).

    Returns:
        ``(actor, critic)``: the actor writes ``logits`` (discrete; ``loc`` and ``scale`` continuous),
        ``action`` and (``return_log_prob``) ``action_log_prob``;
        the critic writes ``state_value``.

    Examples:
        >>> from pipeline.envs import make_env
        >>> actor, critic = make_actor_critic(make_env("CartPole-v1"), hidden=(32,))
        >>> td = critic(actor(make_env("CartPole-v1").reset()))
        >>> td["action"].shape, td["state_value"].shape
        (torch.Size([]), torch.Size([1]))
    """
    continuous = not isinstance(env.action_spec, CategoricalSpec)
    check_networks(hidden, activation, shared, continuous)
    obs_dim, num_actions = _sizes(env)
    act = ACTIVATIONS[activation]
    if continuous:
        return _tanh_normal_actor(
            env, obs_dim, num_actions, hidden, act, device, log_std_init, loc_bound, return_log_prob
        ), ValueOperator(
            MLP(in_features=obs_dim, out_features=1, num_cells=list(hidden), activation_class=act, device=device),
            in_keys=["observation"],
        )
    if shared:
        trunk = TensorDictModule(
            MLP(
                in_features=obs_dim,
                out_features=hidden[-1],
                num_cells=list(hidden[:-1]),
                activation_class=act,
                activate_last_layer=True,
                device=device,
            ),
            in_keys=["observation"],
            out_keys=["hidden"],
        )
        policy_head = TensorDictModule(
            nn.Linear(hidden[-1], num_actions, device=device), in_keys=["hidden"], out_keys=["logits"]
        )
        value_head = ValueOperator(nn.Linear(hidden[-1], 1, device=device), in_keys=["hidden"])
        policy_head = _probabilistic(policy_head, env, return_log_prob)
        joint = ActorValueOperator(trunk, policy_head, value_head)
        return joint.get_policy_operator(), joint.get_value_operator()
    logits = TensorDictModule(
        MLP(in_features=obs_dim, out_features=num_actions, num_cells=list(hidden), activation_class=act, device=device),
        in_keys=["observation"],
        out_keys=["logits"],
    )
    critic = ValueOperator(
        MLP(in_features=obs_dim, out_features=1, num_cells=list(hidden), activation_class=act, device=device),
        in_keys=["observation"],
    )
    return _probabilistic(logits, env, return_log_prob), critic


def _tanh_normal_actor(
    env: EnvBase,
    obs_dim: int,
    act_dim: int,
    hidden,
    act,
    device,
    log_std_init: float = 0.0,
    loc_bound: float | None = 2.5,
    return_log_prob: bool = True,
):
    """A ``TanhNormal`` actor for a bounded continuous action spec: an MLP gives the location, a learned
    state-independent log-std (``AddStateIndependentNormalScale``) the scale, and the distribution is squashed
    into the spec's ``[low, high]``."""
    net = nn.Sequential(
        MLP(in_features=obs_dim, out_features=act_dim, num_cells=list(hidden), activation_class=act, device=device),
        AddStateIndependentNormalScale(act_dim, init_value=log_std_init, device=device),
    )
    module = TensorDictModule(net, in_keys=["observation"], out_keys=["loc", "scale"])
    spec = env.action_spec_unbatched  # bounds of one action: the actor also runs on envs of other batch sizes
    return ProbabilisticActor(
        module,
        in_keys=["loc", "scale"],
        out_keys=["action"],
        spec=spec,
        distribution_class=TanhNormal,
        distribution_kwargs={
            "low": spec.space.low,
            "high": spec.space.high,
            **({"tanh_loc": True, "upscale": loc_bound} if loc_bound else {}),
        },
        return_log_prob=return_log_prob,
    )


def _probabilistic(module: TensorDictModule, env: EnvBase, return_log_prob: bool = True) -> ProbabilisticActor:
    return ProbabilisticActor(
        module,
        in_keys=["logits"],
        out_keys=["action"],
        spec=env.action_spec,
        distribution_class=Categorical,
        return_log_prob=return_log_prob,
    )


def make_linear_actor(env: EnvBase, device=None) -> ProbabilisticActor:
    """A linear softmax policy: ``logits = W @ observation + b``, one row of ``W`` per action (the lecture's
    bonus homework). Writes ``logits``, ``action`` and ``action_log_prob``.

    Examples:
        >>> from pipeline.envs import make_env
        >>> actor = make_linear_actor(make_env("CartPole-v1"))
        >>> sum(p.numel() for p in actor.parameters())    # 2 actions x (4 weights + 1 bias)
        10
    """
    obs_dim, num_actions = _sizes(env)
    logits = TensorDictModule(
        nn.Linear(obs_dim, num_actions, device=device), in_keys=["observation"], out_keys=["logits"]
    )
    return _probabilistic(logits, env)


def make_critic(env: EnvBase, hidden: tuple[int, ...] = (64,), activation: str = "tanh", device=None) -> ValueOperator:
    """A state-value network ``V(observation)`` writing ``state_value``; ``hidden=()`` makes it linear."""
    check_networks(hidden, activation, empty_ok=True)
    obs_dim, _ = _sizes(env)
    net = MLP(
        in_features=obs_dim,
        out_features=1,
        num_cells=list(hidden),
        activation_class=ACTIVATIONS[activation],
        device=device,
    )
    return ValueOperator(net, in_keys=["observation"])
