"""DQN's pieces: the TD target by hand, Double DQN's argmax from the online network, the target updates, the
epsilon schedule, the replay buffer's checkpoint, and the config's checks."""

import math

import pytest
import torch
from tensordict import TensorDict

from pipeline.algos import dqn
from pipeline.envs import make_env
from pipeline.run.errors import ConfigError

# the losses here are built without a target updater on purpose (the tests move the target parameters themselves)
pytestmark = pytest.mark.filterwarnings("ignore:No target network updater")


def _pieces(double=False, **fields):
    cfg = dqn.Config(hidden=(4,), double=double, td_loss="l2", gamma=0.9, **fields)
    env = make_env("CartPole-v1", num_envs=3, seed=0)
    torch.manual_seed(0)
    actor = dqn.make_q_actor(env, cfg.hidden, cfg.activation)
    return cfg, env, actor, dqn.make_loss(actor, cfg)


def _batch(n=5):
    g = torch.Generator().manual_seed(1)
    obs, nxt = torch.randn(n, 4, generator=g), torch.randn(n, 4, generator=g)
    terminated = torch.tensor([False, True, False, False, True][:n]).unsqueeze(-1)
    return TensorDict(
        {
            "observation": obs,
            "action": torch.tensor([0, 1, 1, 0, 1][:n]),
            "next": {
                "observation": nxt,
                "reward": torch.ones(n, 1),
                "terminated": terminated,
                "done": terminated.clone(),
                "truncated": torch.zeros(n, 1, dtype=torch.bool),
            },
        },
        batch_size=[n],
    )


def _target_net(loss):
    """The target network as a plain function of observations (the loss's target parameters swapped in)."""
    net = loss.value_network.module[0].module  # QValueActor -> TensorDictModule -> MLP

    def q(obs):
        with loss.target_value_network_params.to_module(loss.value_network), torch.no_grad():
            return net(obs)

    return q


def _perturb_target(loss):
    with torch.no_grad():
        for p in loss.target_value_network_params.values(True, True):
            p.add_(torch.randn(p.shape, generator=torch.Generator().manual_seed(p.numel())))


def test_the_td_target_by_hand():
    """loss = mean (Q(s, a) - (r + gamma (1 - terminated) max_a' Q_target(s', a')))^2, the target's own max."""
    cfg, _, actor, loss = _pieces()
    _perturb_target(loss)  # the target differs from the online network: which one bootstraps is visible
    batch = _batch()
    net = actor.module[0].module
    with torch.no_grad():
        q = net(batch["observation"]).gather(-1, batch["action"].unsqueeze(-1)).squeeze(-1)
        boot = _target_net(loss)(batch["next", "observation"]).max(-1).values
        not_term = (~batch["next", "terminated"]).squeeze(-1).float()
        target = 1.0 + cfg.gamma * not_term * boot
    assert loss(batch)["loss"].item() == pytest.approx((q - target).pow(2).mean().item(), rel=1e-5)
    # a terminal transition's target is its reward alone
    assert target[1].item() == 1.0 and target[4].item() == 1.0


def test_double_dqn_takes_the_next_action_from_the_online_network():
    cfg, _, actor, loss = _pieces(double=True)
    _perturb_target(loss)
    batch = _batch()
    net = actor.module[0].module
    with torch.no_grad():
        q = net(batch["observation"]).gather(-1, batch["action"].unsqueeze(-1)).squeeze(-1)
        nxt = batch["next", "observation"]
        a_online = net(nxt).argmax(-1, keepdim=True)
        q_target = _target_net(loss)(nxt)
        double_boot = q_target.gather(-1, a_online).squeeze(-1)
        not_term = (~batch["next", "terminated"]).squeeze(-1).float()
        target = 1.0 + cfg.gamma * not_term * double_boot
        plain = 1.0 + cfg.gamma * not_term * q_target.max(-1).values
    assert loss(batch)["loss"].item() == pytest.approx((q - target).pow(2).mean().item(), rel=1e-5)
    # on this batch the online argmax differs from the target's somewhere, so Double's loss is not DQN's
    assert not torch.allclose(target, plain)


def test_hard_update_copies_every_interval_and_soft_update_averages():
    _, _, _, loss = _pieces()
    updater = dqn.make_target_updater(loss, dqn.Config(target_update_interval=3))
    _perturb_target(loss)
    online = loss.value_network_params.clone()

    def equal():
        return all(
            torch.equal(a, b)
            for a, b in zip(online.values(True, True), loss.target_value_network_params.values(True, True), strict=True)
        )

    updater.step(), updater.step()
    assert not equal() and updater.state_dict()["counter"] == 2
    updater.step()
    assert equal() and updater.state_dict()["counter"] == 0
    # SoftUpdate: target <- (1 - tau) target + tau online
    soft = dqn.make_target_updater(loss, dqn.Config(tau=0.25))  # it starts by copying the online network
    _perturb_target(loss)
    before = [p.clone() for p in loss.target_value_network_params.values(True, True)]
    soft.step()
    for b, o, t in zip(
        before,
        online.values(True, True),
        loss.target_value_network_params.values(True, True),
        strict=True,
    ):
        assert torch.allclose(t, 0.75 * b + 0.25 * o, atol=1e-6)


def test_epsilon_anneals_linearly_to_its_end():
    cfg = dqn.Config(eps_init=1.0, eps_end=0.1, exploration_frames=100)
    env = make_env("CartPole-v1", num_envs=2, seed=0)
    _, egreedy = dqn.make_exploration(dqn.make_q_actor(env, (4,)), env, cfg)
    egreedy.step(50)
    assert egreedy.eps.item() == pytest.approx(0.55, abs=1e-5)
    egreedy.step(100)
    assert egreedy.eps.item() == pytest.approx(0.1)


def test_the_replay_buffer_round_trips_through_its_state_dict():
    """The storage, the write cursor and the count: a fresh buffer loaded from the state dict samples the same
    transitions from the same torch RNG state, and goes on writing at the same place."""
    cfg = dqn.Config(buffer_size=8, batch_size=4)
    rb = dqn.make_replay_buffer(cfg)
    rb.extend(_batch(5)), rb.extend(_batch(5))  # 10 into 8: the cursor has wrapped
    other = dqn.make_replay_buffer(cfg)
    other.load_state_dict(rb.state_dict())
    assert len(other) == len(rb) == 8
    torch.manual_seed(3)
    a = rb.sample()
    torch.manual_seed(3)
    b = other.sample()
    assert (a == b).all()
    rb.extend(_batch(3)), other.extend(_batch(3))
    assert (rb[:] == other[:]).all()


@pytest.mark.parametrize(
    ("fields", "message"),
    [
        ({"lr": math.nan}, "lr must be in (0, 1], got nan"),
        ({"gamma": 1.5}, "gamma must be in [0, 1], got 1.5"),
        ({"tau": math.inf}, "tau must be in (0, 1], got inf"),
        ({"max_grad_norm": -1.0}, "max_grad_norm must be finite and > 0, got -1.0"),
        ({"eps_end": 0.5, "eps_init": 0.1}, "eps_end must be in [0, 0.1], got 0.5"),
        ({"eps_init": math.nan}, "eps_init must be in [0, 1], got nan"),
        ({"buffer_size": 0}, "buffer_size must be >= 1, got 0"),
        ({"learning_starts": -1}, "learning_starts must be >= 0, got -1"),
        ({"frames_per_batch": 100, "num_envs": 8}, "frames_per_batch must be a multiple of num_envs 8, got 100"),
        ({"env_id": "Pendulum-v1"}, "env_id must have discrete actions"),
        ({"buffer_size": 10**13}, "buffer_size 10,000,000,000,000 needs ~"),
    ],
)
def test_bad_config_is_refused_naming_the_value(fields, message):
    with pytest.raises(ConfigError, match=None) as err:
        dqn.validate(dqn.Config(**fields))
    assert message in str(err.value) and "\n" not in str(err.value)


def test_the_rate_schedule_is_linear_to_zero_at_the_budget_and_a_bad_one_is_refused():
    linear = dqn.Config(lr=1e-3, lr_schedule="linear", frames=1_000)
    assert [dqn.lr_at(linear, f) for f in (0, 500, 1_000, 1_200)] == pytest.approx([1e-3, 5e-4, 0.0, 0.0])
    assert dqn.lr_at(dqn.Config(lr=1e-3, lr_schedule="constant", frames=1_000), 900) == 1e-3
    with pytest.raises(ConfigError, match="lr_schedule must be one of .*got 'cubic'"):
        dqn.validate(dqn.Config(lr_schedule="cubic"))
