"""``make_env``: a gymnasium id as a seeded env that writes ``step_count`` and ``episode_reward``: a
``TransformedEnv`` with TorchRL's standard transforms over gymnasium, or one of the batched torch envs."""

from __future__ import annotations

import difflib
import functools
from typing import Any, Literal, get_args

import gymnasium as gym
import torch
from tensordict import TensorDictBase
from torchrl.data import Bounded, Categorical
from torchrl.envs import (
    DoubleToFloat,
    EnvBase,
    GymWrapper,
    RewardSum,
    SerialEnv,
    StepCounter,
    TransformedEnv,
)
from torchrl.envs.transforms import FiniteTensorDictCheck

from pipeline.envs.cartpole import CartPoleEnv
from pipeline.envs.pendulum import PendulumEnv
from pipeline.run.errors import ConfigError

Backend = Literal["auto", "torch", "gym"]
BACKENDS: tuple[str, ...] = get_args(Backend)
# ids the torch backend implements: (env class, gymnasium's time limit)
TORCH_ENVS = {"CartPole-v0": (CartPoleEnv, 200), "CartPole-v1": (CartPoleEnv, 500), "Pendulum-v1": (PendulumEnv, 200)}


class FiniteObservationCheck(FiniteTensorDictCheck):
    """Refuse NaN or inf in an observation, naming the env, the key and the step.

    Runs after :class:`~torchrl.envs.StepCounter`, so the step count is known.
    """

    def __init__(self, env_id: str, keys=("observation",)):
        super().__init__()
        self.env_id = env_id
        self.keys = tuple(keys)

    def _check(self, td: TensorDictBase, when: str) -> TensorDictBase:
        for key in self.keys:
            value = td.get(key, None)
            if value is None or not value.is_floating_point():
                continue
            finite = torch.isfinite(value)
            if not bool(finite.all()):
                steps = td.get("step_count", None)
                bad = (~finite).reshape(*td.batch_size, -1).any(-1)
                where = ""
                if steps is not None:
                    where = f" at step {steps.reshape(*td.batch_size, -1)[..., 0][bad].tolist()}"
                if td.batch_dims:
                    where += f" in sub-env {bad.nonzero().flatten().tolist()}"
                raise ValueError(
                    f"{self.env_id}: non-finite {key!r} {when}{where}: {value[bad].tolist()} "
                    "(NaN/inf observations are never passed to a policy)"
                )
        return td

    def _call(self, next_tensordict: TensorDictBase) -> TensorDictBase:
        return self._check(next_tensordict, "after step")

    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase) -> TensorDictBase:
        return self._check(tensordict_reset, "after reset")

    forward = _call


def check_env_id(env_id: str) -> None:
    """Raise :class:`ConfigError` listing close matches when ``env_id`` is not registered."""
    if env_id in gym.registry:
        return
    close = difflib.get_close_matches(env_id, list(gym.registry), n=5, cutoff=0.5)
    hint = f"; close matches: {', '.join(close)}" if close else ""
    raise ConfigError(f"unknown env id {env_id!r}{hint}")


@functools.cache
def _spaces(env_id: str) -> tuple:
    """``(action_space, observation_space)`` of a registered id, from one probe per id."""
    check_env_id(env_id)
    try:
        probe = gym.make(env_id)
    except Exception as err:  # a missing optional dependency (box2d, mujoco, ...), a broken registration
        raise ConfigError(f"{env_id!r} cannot be made here: {type(err).__name__}: {str(err).splitlines()[0]}") from None
    spaces = probe.action_space, probe.observation_space
    probe.close()
    return spaces


def action_kind(env_id: str) -> str:
    """``"discrete"`` (a ``Discrete`` action space) or ``"continuous"`` (a ``Box``) for a registered id."""
    space = _spaces(env_id)[0]
    if isinstance(space, gym.spaces.Discrete):
        return "discrete"
    if isinstance(space, gym.spaces.Box):
        return "continuous"
    raise ConfigError(f"{env_id!r} has a {type(space).__name__} action space; pipeline runs Discrete or Box ones")


def require_discrete(env_id: str, what: str) -> None:
    """Refuse, before any run directory exists, an env whose actions are not discrete or whose observation
    is not a vector (a network's input: toy-text ids such as FrozenLake's are not)."""
    if action_kind(env_id) != "discrete":
        raise ConfigError(f"{what} needs a discrete action space; {env_id!r} has continuous actions")
    require_vector_observation(env_id, what)


def require_vector_observation(env_id: str, what: str) -> None:
    """Refuse, before any run directory exists, an env whose observation is not a 1-D Box."""
    obs = _spaces(env_id)[1]
    if not (isinstance(obs, gym.spaces.Box) and len(obs.shape) == 1):
        raise ConfigError(
            f"{what} needs a vector (1-D Box) observation; {env_id!r} has another kind "
            "(toy-text envs: recipes/qmaze_tabular.py --env-id)"
        )


def time_limit(env_id: str, max_episode_steps: int | None = None) -> int | None:
    """The episode step limit: ``max_episode_steps`` if given, else the id's registered one."""
    if max_episode_steps is not None:
        return max_episode_steps
    check_env_id(env_id)
    return gym.spec(env_id).max_episode_steps


def reward_threshold(env_id: str) -> float | None:
    """The registered success threshold of an env id (475 for CartPole-v1), or ``None``."""
    check_env_id(env_id)
    return gym.spec(env_id).reward_threshold


def _gym_base(env_id: str, num_envs: int, device, max_episode_steps: int | None) -> tuple[EnvBase, dict]:
    """The TorchRL env over gymnasium, and ``{index: gymnasium env}`` of the gymnasium objects it steps
    (kept by us, so that their spaces can be seeded without reaching into TorchRL's wrappers)."""
    make_kwargs: dict[str, Any] = {} if max_episode_steps is None else {"max_episode_steps": max_episode_steps}
    gym_envs: dict = {}
    if num_envs == 1:
        gym_envs[0] = gym.make(env_id, **make_kwargs)
        return GymWrapper(gym_envs[0], categorical_action_encoding=True, device=device), gym_envs
    probe = gym.make(env_id)
    discrete_obs = isinstance(probe.observation_space, gym.spaces.Discrete)
    probe.close()
    if discrete_obs:
        # torchrl 0.15's VecGymEnvTransform writes the float final observation into an integer
        # one under SAME_STEP autoreset; toy-text envs are cheap, so step them in a SerialEnv
        def make_one(i: int):
            gym_envs[i] = gym.make(env_id, **make_kwargs)  # SerialEnv may build a copy first for its specs
            return GymWrapper(gym_envs[i], categorical_action_encoding=True)

        return SerialEnv(num_envs, [functools.partial(make_one, i) for i in range(num_envs)], device=device), gym_envs
    vec = gym.vector.SyncVectorEnv(
        [lambda: gym.make(env_id, **make_kwargs)] * num_envs,
        autoreset_mode=gym.vector.AutoresetMode.SAME_STEP,
    )
    gym_envs[0] = vec
    return GymWrapper(vec, categorical_action_encoding=True, device=device), gym_envs


def make_env(
    env_id: str = "CartPole-v1",
    *,
    num_envs: int = 1,
    seed: int | None = None,
    device: torch.device | str | None = None,
    max_episode_steps: int | None = None,
    backend: str = "auto",
) -> EnvBase:
    """A seeded env that writes ``observation``, ``step_count`` and ``episode_reward`` (the return so far).

    The gym backend is a ``TransformedEnv``: gymnasium through ``GymWrapper``, with TorchRL's ``StepCounter``,
    ``DoubleToFloat``, ``RewardSum`` and a finiteness check. The torch backend is a
    :class:`~pipeline.envs.batched.BatchedPhysicsEnv` (CartPole, Pendulum), which keeps the same keys and
    refuses a non-finite state, so its step needs no transform.

    Args:
        env_id: any gymnasium id with a discrete action space.
        num_envs: copies stepped together in this process (batch size ``[num_envs]``;
            1 gives an unbatched env).
        seed: seeds the env (sub-env ``i`` with ``seed + i``) and its gymnasium spaces.
        device: where the env's tensors live (default CPU).
        max_episode_steps: override the registered time limit.
        backend: ``"gym"`` (gymnasium through ``GymWrapper``, over ``SyncVectorEnv`` for several copies),
            ``"torch"`` (:class:`~pipeline.envs.cartpole.CartPoleEnv` for CartPole-v0/v1,
            :class:`~pipeline.envs.pendulum.PendulumEnv` for Pendulum-v1), or ``"auto"`` (torch where it
            exists, gym otherwise).

    Examples:
        >>> env = make_env("CartPole-v1", num_envs=4, seed=0)
        >>> env.rollout(10, break_when_any_done=False).shape  # random actions: an episode may end early
        torch.Size([4, 10])
    """
    if backend not in BACKENDS:
        raise ConfigError(f"backend must be one of {BACKENDS}, got {backend!r}", "backend")
    if not isinstance(num_envs, int) or isinstance(num_envs, bool) or num_envs < 1:
        raise ConfigError(f"num_envs must be a positive integer, got {num_envs!r}", "num_envs")
    if max_episode_steps is not None and (not isinstance(max_episode_steps, int) or max_episode_steps < 1):
        raise ConfigError(
            f"max_episode_steps must be a positive integer or None, got {max_episode_steps!r}", "max_episode_steps"
        )
    check_env_id(env_id)
    device = torch.device(device) if device is not None else torch.device("cpu")
    if backend == "auto":
        backend = "torch" if env_id in TORCH_ENVS else "gym"
    if backend == "torch":
        if env_id not in TORCH_ENVS:
            raise ConfigError(f"backend 'torch' implements {sorted(TORCH_ENVS)} only, got {env_id!r}")
        # the time limit, step count and episode return are the env's own, so that its step needs no transform
        cls, limit = TORCH_ENVS[env_id]
        env = cls(num_envs, max_steps=max_episode_steps or limit, device=device, seed=seed)
        env.env_id = env_id
        return env
    base, gym_envs = _gym_base(env_id, num_envs, device, max_episode_steps)
    if not isinstance(base.action_spec, (Categorical, Bounded)):
        base.close()
        raise ConfigError(
            f"{env_id!r} has a {type(base.action_spec).__name__} action space; "
            "pipeline runs discrete (Categorical) or bounded continuous (Box) ones"
        )
    env = TransformedEnv(base, auto_unwrap=True)
    env.append_transform(StepCounter())
    env.append_transform(DoubleToFloat())
    env.append_transform(RewardSum())
    env.append_transform(FiniteObservationCheck(env_id))
    env.env_id = env_id
    env.gym_envs = gym_envs  # {index: the gymnasium env (or vector env) behind sub-env index}
    if seed is not None:
        seed_env(env, seed)
    return env


def seed_env(env: EnvBase, seed: int) -> None:
    """Seed an env made by :func:`make_env` and, for gymnasium ones, its action/observation spaces."""
    env.set_seed(seed)
    for i, gym_env in sorted(getattr(env, "gym_envs", {}).items()):
        gym_env.action_space.seed(seed + i)
        gym_env.observation_space.seed(seed + i)
