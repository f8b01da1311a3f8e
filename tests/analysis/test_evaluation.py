import torch
from torchrl.data import Categorical

from pipeline.analysis.episodes import collect_episodes, episode_records, episode_summary
from pipeline.analysis.evaluation import evaluate
from pipeline.envs import make_env
from pipeline.modules.exploration import epsilon_greedy
from pipeline.modules.policies import cartpole_policy, random_policy


def test_episode_i_uses_seed_plus_i():
    policy = epsilon_greedy(cartpole_policy("angle_velocity"), Categorical(2), 0.3)
    many = evaluate("CartPole-v1", cartpole_policy("angle"), 6, seed=10)
    for i in (0, 3, 5):
        single = evaluate("CartPole-v1", cartpole_policy("angle"), 1, seed=10 + i)
        assert single["lengths"].item() == many["lengths"][i].item()
    assert many["seeds"].tolist() == list(range(10, 16))
    a, b = evaluate("CartPole-v1", policy, 30, seed=1), evaluate("CartPole-v1", policy, 30, seed=1)
    assert torch.equal(a["returns"], b["returns"])


def test_backends_give_the_same_episodes():
    policy = epsilon_greedy(cartpole_policy("angle_velocity"), Categorical(2), 0.2)
    torch_ = evaluate("CartPole-v1", policy, 25, seed=3, backend="torch")
    gym_ = evaluate("CartPole-v1", policy, 25, seed=3, backend="gym")
    assert torch.equal(torch_["returns"], gym_["returns"])
    assert torch_["returns"].std() > 0


def test_chunks_keep_pairing():
    whole = evaluate("CartPole-v1", cartpole_policy("angle"), 10, seed=0)
    chunked = evaluate("CartPole-v1", cartpole_policy("angle"), 10, seed=0, chunk=3)
    assert torch.equal(whole["returns"], chunked["returns"])


def test_evaluate_counts_truncation():
    out = evaluate("CartPole-v0", cartpole_policy("angle_velocity"), 5, seed=0)
    assert out["returns"].tolist() == [200.0] * 5 and out["truncated"].all()
    out = evaluate("CartPole-v1", random_policy(2, 0), 50, seed=0)
    assert not out["truncated"].any() and 8 <= out["returns"].mean() <= 40


def test_collect_episodes_single_and_batched():
    env = make_env("CartPole-v1", seed=0)
    one = collect_episodes(env, random_policy(2, 0), max_steps=500, seed=0)
    assert one.shape[0] == 1
    env = make_env("CartPole-v1", num_envs=4)
    eps = collect_episodes(env, random_policy(2, 0), max_steps=500, seed=0)
    summary = episode_summary(eps)
    assert eps.shape[0] == 4 and summary["terminated"].all()
    assert torch.equal(summary["returns"], summary["lengths"].float())
    records = episode_records(eps)
    assert len(records[0]["observations"]) == records[0]["length"] + 1
    assert records[0]["terminated"] and not records[0]["truncated"]
    assert records[2]["return"] == summary["returns"][2].item()
