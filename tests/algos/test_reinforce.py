import json
from pathlib import Path

import pytest
import torch
from tensordict import TensorDict

from pipeline.algos import reinforce
from pipeline.envs import make_env
from pipeline.modules.actor_critic import make_critic, make_linear_actor
from pipeline.run.logger import read_events
from tests.conftest import load_recipe, run_recipe
from tests.learning_cases import CASES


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
        cpus=1,  # one after another in this process (Ray's path: tests/run/test_studies.py)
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
        for tag in ("loss/actor", "loss/total", "train/episode_return", "eval/mean_return", "test/mean_return"):
            assert tag in scalars, tag
        # the critic's loss is logged where a critic is fitted (a baseline); REINFORCE has no entropy term
        assert ("loss/critic" in scalars) == r["baseline"] and "loss/entropy" not in scalars
        assert ("mean_critic_loss" in r) == r["baseline"] and "mean_entropy_loss" not in r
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


def _returns_to_go(reward: torch.Tensor, done: torch.Tensor, gamma: float) -> torch.Tensor:
    """Each step's discounted return to the end of its episode, by hand (a flat batch of complete episodes)."""
    out, running = torch.zeros_like(reward), 0.0
    for t in reversed(range(len(reward))):
        running = reward[t] + (0.0 if done[t] else gamma * running)
        out[t] = running
    return out


@pytest.mark.parametrize("baseline", [False, True], ids=["without baseline", "with baseline"])
def test_one_update_moves_the_linear_policy_along_advantage_times_grad_log_pi(tmp_path, monkeypatch, baseline):
    """The recipe's own update, one of it, with the default normalisation: the actor's gradient is
    ``-mean_t A_t grad log pi(a_t|s_t)`` (for a linear softmax ``(onehot(a) - pi) x^T``, written out by hand,
    ``A`` the standardised return-to-go, less ``V(s)`` with a baseline) and Adam's first step moves each weight
    by ``-lr * g / (|g| + eps)``."""
    seen = {}
    make_optimizer, advantages = reinforce.make_optimizer, reinforce.advantages

    def spy_optimizer(cfg, actor, critic, with_baseline):
        optim = make_optimizer(cfg, actor, critic, with_baseline)
        seen.update(actor=actor, critic=critic, start=[p.detach().clone() for p in actor.parameters()])
        step = optim.step

        def spy_step(*args, **kwargs):
            seen.setdefault("grads", [p.grad.clone() for p in actor.parameters()])
            return step(*args, **kwargs)

        optim.step = spy_step
        return optim

    def spy_advantages(data, critic, cfg, with_baseline):
        if "data" not in seen:
            with torch.no_grad():
                value = critic(data.select(*critic.in_keys).clone())["state_value"]
            seen.update(data=data.select("observation", "action", ("next", "reward"), ("next", "done")).clone())
            seen["value"] = value
        return advantages(data, critic, cfg, with_baseline)

    monkeypatch.setattr(reinforce, "make_optimizer", spy_optimizer)
    monkeypatch.setattr(reinforce, "advantages", spy_advantages)
    cfg = reinforce.Config(frames=1, batch_episodes=4, eval_every=0, eval_episodes=1, test_episodes=1, progress=False)
    assert cfg.normalize_advantage  # the default path
    load_recipe("reinforce_linear")
    import sys

    summary = sys.modules["_recipe_reinforce_linear"].train_one(cfg, 0, baseline, tmp_path / "run", torch.device("cpu"))
    assert summary["updates"] == 1
    data = seen["data"]
    x, a = data["observation"], data["action"]
    reward, done = data["next", "reward"].squeeze(-1), data["next", "done"].squeeze(-1)
    assert int(done.sum()) == 4 and bool(done[-1])  # complete episodes only
    advantage = _returns_to_go(reward, done, cfg.gamma) - (seen["value"].squeeze(-1) if baseline else 0.0)
    advantage = (advantage - advantage.mean()) / (advantage.std() + 1e-8)
    weight, bias = seen["start"]  # nn.Linear: W [actions, obs], b [actions]
    pi = torch.softmax(x @ weight.T + bias, -1)
    score = torch.nn.functional.one_hot(a, 2).float() - pi  # d log pi(a|s) / d logits
    g_weight = -(advantage[:, None, None] * score[:, :, None] * x[:, None, :]).mean(0)
    g_bias = -(advantage[:, None] * score).mean(0)
    assert torch.allclose(seen["grads"][0], g_weight, atol=1e-5) and torch.allclose(seen["grads"][1], g_bias, atol=1e-5)
    after = [p.detach() for p in seen["actor"].parameters()]
    for p0, p1, g in zip(seen["start"], after, (g_weight, g_bias), strict=True):
        assert torch.allclose(p1 - p0, -cfg.lr * g / (g.abs() + 1e-8), atol=1e-6)
    # the step goes up the objective sum_t A_t log pi(a_t|s_t)
    direction = torch.cat([-g_weight.flatten(), -g_bias])
    moved = torch.cat([(p1 - p0).flatten() for p0, p1 in zip(seen["start"], after, strict=True)])
    assert (moved @ direction).item() > 0


@pytest.mark.parametrize("baseline", ["without", "with"])
def test_a_short_run_with_the_default_normalisation_learns_cartpole(tmp_path, baseline):
    """30,000 frames (a few seconds of training per variant): the 20-play test well above a random policy's ~22 on
    CartPole-v1; the criterion holds on 10 of 10 other seeds (``benchmarks/check_learning_tests.py``; at 10,000
    frames it held at the default seed only)."""
    case = CASES[f"reinforce_{baseline}_baseline_learns"]
    proc = run_recipe(case.recipe, *case.argv, *case.extra, "--out", str(tmp_path / "run"))
    s = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert reinforce.Config().normalize_advantage and s["variants"][baseline]["seeds"] == 1, proc.stdout
    assert case.holds(case.figure(s)), s["runs"][0]["test"]
