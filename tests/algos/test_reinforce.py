import json
from pathlib import Path

import pytest
import torch
from tensordict import TensorDict

from pipeline.algos import reinforce
from pipeline.run.logger import read_events


def _batch_of_episodes(lengths, gamma):
    """A flat batch of complete episodes (reward 1 per step, done at each episode's last step)."""
    n = sum(lengths)
    done = torch.zeros(n, 1, dtype=torch.bool)
    done[torch.tensor(lengths).cumsum(0) - 1] = True
    expected = torch.cat([torch.tensor([(1 - gamma ** (L - t)) / (1 - gamma) for t in range(L)]) for L in lengths])
    return n, done, expected


@pytest.mark.parametrize("baseline", [False, True])
def test_update_uses_each_steps_discounted_return_and_trains_the_baseline_only_with_one(baseline):
    cfg = reinforce.Config(batch_episodes=3, eval_episodes=2, gamma=0.9, normalize_advantage=False)
    parts = reinforce.build(cfg, seed=0, baseline=baseline, device=torch.device("cpu"))
    lengths = [3, 1, 5]
    n, done, expected = _batch_of_episodes(lengths, cfg.gamma)
    obs = torch.randn(n, 4)
    data = TensorDict({"observation": obs, "action": torch.randint(0, 2, (n,)),
                       "next": {"reward": torch.ones(n, 1), "done": done,
                                "episode_reward": torch.arange(1, n + 1, dtype=torch.float32).view(n, 1)}}, [n])
    critic_before = [p.clone() for p in parts.critic.parameters()]
    with torch.no_grad():
        value = parts.critic(TensorDict(observation=obs, batch_size=[n]))["state_value"]
    parts.record.frames = 0
    reinforce.update(parts, data, cfg)
    assert torch.allclose(data["value_target"].squeeze(-1), expected)
    wanted = expected.unsqueeze(-1) - (value if baseline else 0)
    assert torch.allclose(data["advantage"], wanted, atol=1e-6)
    moved = any(not torch.equal(a, b) for a, b in zip(critic_before, parts.critic.parameters()))
    assert moved == baseline
    assert parts.record.episodes == len(lengths) and parts.record.frames == n
    parts.collector.shutdown()


def test_a_short_run_writes_its_directory(tmp_path):
    cfg = reinforce.Config(seeds=2, baseline="both", frames=2400, batch_episodes=8, eval_every=1200, eval_episodes=3,
                           test_episodes=4, out=tmp_path / "run", progress=False)
    result = reinforce.train(cfg)
    s = result.summary
    assert set(s["variants"]) == {"with", "without"} and len(s["runs"]) == 4
    assert set(result.actors) == {("with", 0), ("with", 1), ("without", 0), ("without", 1)}
    for r in s["runs"]:
        assert r["frames"] >= 2400 and r["test"]["episodes"] == 4
        assert [e["frames"] for e in r["evaluations"]][:2] == sorted({e["frames"] for e in r["evaluations"]})[:2]
        own = json.loads((Path(r["run_dir"]) / "summary.json").read_text())
        assert len(r["evaluations"]) >= 2 and len(own["episode_returns"]) == r["episodes"] > 0
        scalars = read_events(r["run_dir"])["scalars"]
        for tag in ("loss/actor", "loss/critic", "train/episode_return", "eval/mean_return", "test/mean_return"):
            assert tag in scalars, tag
    for name in ("episode_returns.png", "evaluations.png", "summary.json", "config.json"):
        assert (result.run_dir / name).stat().st_size > 0
    # a linear policy: 2 actions x (4 weights + 1 bias)
    assert sum(p.numel() for p in result.actors[("with", 0)].parameters()) == 10


@pytest.mark.slow
def test_the_default_linear_policy_solves_cartpole(tmp_path):
    result = reinforce.train(reinforce.Config(seeds=1, baseline="with", seed=5, out=tmp_path / "run", progress=False))
    assert result.summary["runs"][0]["test"]["mean"] >= 475
