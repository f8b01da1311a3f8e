import pytest
import torch
from tensordict import TensorDict
from torchrl.objectives import A2CLoss
from torchrl.objectives.value import GAE

from pipeline.envs import make_env
from pipeline.modules.actor_critic import make_actor_critic


@pytest.mark.parametrize("shared", [False, True])
@pytest.mark.parametrize("env_id,obs,acts", [("CartPole-v1", 4, 2), ("Acrobot-v1", 6, 3)])
def test_shapes_from_specs(shared, env_id, obs, acts):
    env = make_env(env_id, num_envs=3, seed=0)
    actor, critic = make_actor_critic(env, hidden=(32,), shared=shared)
    for shape in ((3,), (3, 7)):
        td = TensorDict(observation=torch.randn(*shape, obs), batch_size=shape)
        out = critic(actor(td))
        assert out["logits"].shape == (*shape, acts)
        assert out["action"].shape == shape and out["state_value"].shape == (*shape, 1)
        assert out["action_log_prob"].shape == shape
    env.close()


def test_hidden_and_activation_configurable():
    env = make_env("CartPole-v1")
    actor, critic = make_actor_critic(env, hidden=(128, 128), activation="relu")
    linears = [m for m in actor.modules() if isinstance(m, torch.nn.Linear)]
    assert [lin.out_features for lin in linears] == [128, 128, 2]
    assert any(isinstance(m, torch.nn.ReLU) for m in critic.modules())
    with pytest.raises(ValueError, match="activation"):
        make_actor_critic(env, activation="gelu2")


def test_one_loss_step_changes_weights():
    torch.manual_seed(0)
    env = make_env("CartPole-v1", num_envs=4, seed=0)
    actor, critic = make_actor_critic(env, hidden=(16,))
    data = env.rollout(10, actor, break_when_any_done=False)
    GAE(gamma=0.99, lmbda=1.0, value_network=critic)(data)
    loss = A2CLoss(actor, critic)
    before = [p.detach().clone() for p in loss.parameters()]
    out = loss(data)
    assert {"loss_objective", "loss_critic", "loss_entropy"} <= set(out.keys())
    total = sum(v for k, v in out.items() if k.startswith("loss_"))
    assert torch.isfinite(total)
    opt = torch.optim.Adam(loss.parameters(), lr=1e-2)
    total.backward()
    assert all(p.grad is not None for p in loss.parameters())
    opt.step()
    assert all(not torch.equal(a, b) for a, b in zip(before, loss.parameters(), strict=True))


def test_a_box_action_space_gets_a_tanh_normal_actor_within_the_bounds_on_any_batch_size():
    import torch
    from torchrl.envs.utils import ExplorationType, set_exploration_type

    from pipeline.envs import make_env
    from pipeline.modules.actor_critic import make_actor_critic

    env = make_env("Pendulum-v1", num_envs=4, seed=0)
    actor, critic = make_actor_critic(env, hidden=(16,), log_std_init=-1.0)
    td = env.rollout(30, actor)
    assert td["action"].shape == (4, 30, 1) and td["action_log_prob"].shape == (4, 30)
    assert td["action"].abs().max() <= 2.0 and torch.isfinite(td["action_log_prob"]).all()
    assert critic(td)["state_value"].shape == (4, 30, 1)
    other = make_env("Pendulum-v1", num_envs=7, seed=1)  # the actor is not tied to the training env's batch
    with set_exploration_type(ExplorationType.DETERMINISTIC):
        start = other.reset()
        a, b = actor(start.clone())["action"], actor(start.clone())["action"]
    assert a.shape == (7, 1) and torch.equal(a, b)
    scale = [p for n, p in actor.named_parameters() if "state_independent_scale" in n]
    assert scale and torch.allclose(scale[0], torch.full_like(scale[0], -1.0))
    env.close(), other.close()


def test_the_tanh_normal_location_is_bounded_before_the_squash():
    """However large the network's output, the pre-squash location stays within +-loc_bound, so the greedy
    torque stays below the bound (2 tanh(2.5) = 1.973); unbounded (None), it sits on the bound."""
    import math

    import torch
    from torchrl.envs.utils import ExplorationType, set_exploration_type

    from pipeline.envs import make_env
    from pipeline.modules.actor_critic import make_actor_critic

    env = make_env("Pendulum-v1", num_envs=5, seed=0)
    greedy = {}
    for bound in (2.5, None):
        torch.manual_seed(0)
        actor, _ = make_actor_critic(env, hidden=(8,), loc_bound=bound)
        last = [m for m in actor.modules() if isinstance(m, torch.nn.Linear)][-1]
        with torch.no_grad():
            last.bias.fill_(1e4)  # a location network gone far out
        with set_exploration_type(ExplorationType.DETERMINISTIC):
            greedy[bound] = actor(env.reset())["action"]
    assert (greedy[2.5] - 2 * math.tanh(2.5)).abs().max() < 1e-3
    assert (greedy[None] - 2.0).abs().max() < 1e-3
    env.close()
