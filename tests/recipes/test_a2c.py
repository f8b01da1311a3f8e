import os
import signal
import subprocess
import sys
import time

import pytest
import torch

from tests.conftest import ROOT, read_json, run_recipe

TINY = ["--num-envs", "8", "--frames", "6000", "--eval-every", "2000", "--eval-episodes", "5",
        "--test-episodes", "10", "--hidden", "16", "--checkpoint-every", "5", "--no-progress"]


def test_short_run_writes_everything(tmp_path):
    out = tmp_path / "a"
    run_recipe("a2c_cartpole", *TINY, "--out", str(out))
    s = read_json(out / "summary.json")
    for key in ("env_id", "frames", "train_seconds", "frames_to_solve", "seconds_to_solve", "mean_reward",
                "min_reward", "max_reward", "reward_variance", "mean_actor_loss", "mean_critic_loss",
                "mean_entropy_loss", "mean_overall_loss", "wall_time"):
        assert key in s
    assert set(s["test"]) >= {"episodes", "mean", "std", "min", "max", "var", "ci_low", "ci_high", "solved_plays"}
    assert s["frames"] == 6000 and s["test"]["episodes"] == 10
    assert s["test"]["ci_low"] <= s["test"]["mean"] <= s["test"]["ci_high"]
    for name in ("checkpoint.pt", "best_model.pt", "last_model.pt", "config.json"):
        assert (out / name).exists()
    from pipeline.run.logger import read_events
    scalars = read_events(out)["scalars"]
    for tag in ("loss/actor", "loss/critic", "loss/entropy", "loss/total", "train/advantage_mean",
                "train/advantage_std", "train/grad_norm", "train/lr", "time/fps", "train/reward_variance",
                "train/episode_return", "eval/mean_return"):
        assert tag in scalars, tag
    assert len(scalars["loss/total"]) == s["updates"]
    # same seed, same numbers
    run_recipe("a2c_cartpole", *TINY, "--out", str(tmp_path / "b"))
    s2 = read_json(tmp_path / "b" / "summary.json")
    assert [e["mean"] for e in s2["evaluations"]] == [e["mean"] for e in s["evaluations"]]
    assert s2["test"]["returns"] == s["test"]["returns"] and s2["mean_overall_loss"] == s["mean_overall_loss"]


def test_sigint_leaves_checkpoint_and_resume_matches_one_go(tmp_path):
    whole = tmp_path / "whole"
    run_recipe("a2c_cartpole", *TINY, "--out", str(whole))
    cut = tmp_path / "cut"
    env = dict(os.environ, PYTHONWARNINGS="ignore")
    proc = subprocess.Popen([sys.executable, str(ROOT / "recipes" / "a2c_cartpole.py"), *TINY, "--out", str(cut)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT, env=env)
    deadline = time.time() + 120
    while not (cut / "checkpoint.pt").exists() and time.time() < deadline and proc.poll() is None:
        time.sleep(0.05)
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 130, stderr[-2000:]
    assert "--resume" in stdout and "Traceback" not in stderr
    ckpt = torch.load(cut / "checkpoint.pt", weights_only=False)
    assert ckpt["record"]["frames"] < 6000 and "loss_module" in ckpt
    run_recipe("a2c_cartpole", "--resume", str(cut))
    a, b = read_json(whole / "summary.json"), read_json(cut / "summary.json")
    assert [e["mean"] for e in a["evaluations"]] == [e["mean"] for e in b["evaluations"]]
    for key in ("frames", "episodes", "mean_reward", "mean_overall_loss", "mean_critic_loss"):
        assert a[key] == b[key], key
    assert a["test"]["returns"] == b["test"]["returns"]


def test_bad_input_exits_2(tmp_path):
    proc = run_recipe("a2c_cartpole", "--lr", "3", "--out", str(tmp_path / "x"), check=False)
    assert proc.returncode == 2 and "--lr must be in (0, 1), got 3.0" in proc.stderr
    proc = run_recipe("a2c_cartpole", "--optimizer", "sgd", "--out", str(tmp_path / "x"), check=False)
    assert proc.returncode == 2 and "rmsprop" in proc.stderr and not (tmp_path / "x").exists()
    proc = run_recipe("a2c_cartpole", "--resume", str(tmp_path / "nothing"), check=False)
    assert proc.returncode == 2 and "config.json" in proc.stderr


def test_learns_cartpole_v0_short(tmp_path):
    """Learnability on a short budget: CartPole-v0 (200 steps) well above random."""
    out = tmp_path / "v0"
    run_recipe("a2c_cartpole", "--env-id", "CartPole-v0", "--frames", "40000", "--eval-every", "10000",
               "--test-episodes", "20", "--no-progress", "--out", str(out))
    s = read_json(out / "summary.json")
    assert s["reward_threshold"] == 195.0
    assert s["test_best"]["mean"] > 100, s["test_best"]


@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_default_run_solves_cartpole_v1(tmp_path, seed):
    out = tmp_path / f"s{seed}"
    run_recipe("a2c_cartpole", "--seed", str(seed), "--no-progress", "--out", str(out), timeout=1200)
    s = read_json(out / "summary.json")
    assert s["test"]["mean"] >= 475, s["test"]


def test_acrobot_runs_with_its_own_threshold(tmp_path):
    out = tmp_path / "acro"
    run_recipe("a2c_cartpole", "--env-id", "Acrobot-v1", "--frames", "3000", "--eval-every", "0",
               "--test-episodes", "5", "--no-progress", "--out", str(out))
    s = read_json(out / "summary.json")
    assert s["reward_threshold"] == -100.0
    assert s["test"]["solved_plays"] == sum(r >= -100.0 for r in s["test"]["returns"])


def test_resuming_a_finished_run_changes_nothing(tmp_path):
    out = tmp_path / "done"
    run_recipe("a2c_cartpole", *TINY, "--out", str(out))
    before = read_json(out / "summary.json")
    run_recipe("a2c_cartpole", "--resume", str(out))
    after = read_json(out / "summary.json")
    assert after["frames"] == before["frames"] and after["test"]["returns"] == before["test"]["returns"]
    proc = run_recipe("a2c_cartpole", "--eval-every", "-5", "--out", str(tmp_path / "x"), check=False)
    assert proc.returncode == 2 and "--eval-every must be >= 0" in proc.stderr
