import json
from pathlib import Path

import pytest
import torch
from tensordict import TensorDict

from pipeline.algos import reinforce
from pipeline.envs import make_env
from pipeline.modules.actor_critic import make_critic, make_linear_actor
from pipeline.run.logger import read_events
from tests.conftest import load_recipe


def _batch_of_episodes(lengths, gamma):
    """A flat batch of complete episodes (reward 1 per step, done at each episode's last step)."""
    n = sum(lengths)
    done = torch.zeros(n, 1, dtype=torch.bool)
    done[torch.tensor(lengths).cumsum(0) - 1] = True
    expected = torch.cat([torch.tensor([(1 - gamma ** (L - t)) / (1 - gamma) for t in range(L)]) for L in lengths])
    return n, done, expected


@pytest.mark.parametrize("baseline", [False, True])
def test_each_step_gets_its_discounted_return_and_only_a_baseline_trains_the_critic(baseline):
    cfg = reinforce.Config(batch_episodes=3, eval_episodes=2, gamma=0.9, normalize_advantage=False)
    env = make_env(cfg.env_id, num_envs=3, seed=0)
    actor, critic = make_linear_actor(env), make_critic(env, cfg.critic_hidden)
    lengths = [3, 1, 5]
    n, done, expected = _batch_of_episodes(lengths, cfg.gamma)
    obs = torch.randn(n, 4)
    data = TensorDict(
        {"observation": obs, "action": torch.randint(0, 2, (n,)), "next": {"reward": torch.ones(n, 1), "done": done}},
        [n],
    )
    with torch.no_grad():
        value = critic(TensorDict(observation=obs, batch_size=[n]))["state_value"]
    advantage = reinforce.advantages(data, critic, cfg, baseline)
    assert torch.allclose(data["value_target"].squeeze(-1), expected)
    assert torch.allclose(advantage, expected.unsqueeze(-1) - (value if baseline else 0), atol=1e-6)
    optimised = {
        id(p) for g in reinforce.make_optimizer(cfg, actor, critic, baseline).param_groups for p in g["params"]
    }
    assert all(id(p) in optimised for p in actor.parameters())
    assert any(id(p) in optimised for p in critic.parameters()) == baseline
    env.close()


def test_a_short_run_writes_its_directory(tmp_path):
    cfg = reinforce.Config(
        seeds=2,
        baseline="both",
        frames=2400,
        batch_episodes=8,
        eval_every=1200,
        eval_episodes=3,
        test_episodes=4,
        out=tmp_path / "run",
        progress=False,
    )
    s = load_recipe("reinforce_linear")[1](cfg)
    assert set(s["variants"]) == {"with", "without"} and len(s["runs"]) == 4
    assert {(r["baseline"], r["seed"]) for r in s["runs"]} == {(True, 0), (True, 1), (False, 0), (False, 1)}
    for r in s["runs"]:
        assert r["frames"] >= 2400 and r["test"]["episodes"] == 4
        assert [e["frames"] for e in r["evaluations"]][:2] == sorted({e["frames"] for e in r["evaluations"]})[:2]
        own = json.loads((Path(r["run_dir"]) / "summary.json").read_text())
        assert len(r["evaluations"]) >= 2 and len(own["episode_returns"]) == r["episodes"] > 0
        scalars = read_events(r["run_dir"])["scalars"]
        for tag in ("loss/actor", "loss/critic", "train/episode_return", "eval/mean_return", "test/mean_return"):
            assert tag in scalars, tag
    for name in ("episode_returns.png", "evaluations.png", "summary.json", "config.json"):
        assert (cfg.out / name).stat().st_size > 0
    # a linear policy: 2 actions x (4 weights + 1 bias)
    model = torch.load(cfg.out / reinforce.run_name(True, 0) / "last_model.pt", weights_only=True)
    assert sum(v.numel() for k, v in model.items() if k.startswith("actor_network_params")) == 10


@pytest.mark.slow
def test_the_default_linear_policy_solves_cartpole(tmp_path):
    s = load_recipe("reinforce_linear")[1](
        reinforce.Config(seeds=1, baseline="with", seed=5, out=tmp_path / "run", progress=False)
    )
    assert s["runs"][0]["test"]["mean"] >= 475
