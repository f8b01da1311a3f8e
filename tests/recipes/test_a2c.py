import os
import signal
import subprocess
import sys
import time

import pytest

from pipeline.run.checkpoint import load_checkpoint
from pipeline.run.errors import ConfigError
from tests.conftest import ROOT, read_json, run_recipe
from tests.learning_cases import CASES, RANDOM_PENDULUM

TINY = [
    "--num-envs",
    "8",
    "--frames",
    "6000",
    "--eval-every",
    "2000",
    "--eval-episodes",
    "5",
    "--test-episodes",
    "10",
    "--hidden",
    "16",
    "--checkpoint-every",
    "5",
    "--no-progress",
]


def test_short_run_writes_everything(tmp_path):
    out = tmp_path / "a"
    run_recipe("a2c_cartpole", *TINY, "--out", str(out))
    s = read_json(out / "summary.json")
    for key in (
        "env_id",
        "frames",
        "train_seconds",
        "frames_to_solve",
        "seconds_to_solve",
        "mean_reward",
        "min_reward",
        "max_reward",
        "reward_variance",
        "mean_actor_loss",
        "mean_critic_loss",
        "mean_entropy_loss",
        "mean_overall_loss",
        "wall_time",
    ):
        assert key in s
    assert set(s["test"]) >= {"episodes", "mean", "std", "min", "max", "var", "ci_low", "ci_high", "solved_plays"}
    assert s["frames"] == 6000 and s["test"]["episodes"] == 10
    assert s["test"]["ci_low"] <= s["test"]["mean"] <= s["test"]["ci_high"]
    for name in ("checkpoint.pt", "best_model.pt", "last_model.pt", "config.json"):
        assert (out / name).exists()
    from pipeline.run.logger import read_events

    scalars = read_events(out)["scalars"]
    for tag in (
        "loss/actor",
        "loss/critic",
        "loss/entropy",
        "loss/total",
        "train/advantage_mean",
        "train/advantage_std",
        "train/grad_norm",
        "train/lr",
        "time/fps",
        "train/reward_variance",
        "train/episode_return",
        "eval/mean_return",
    ):
        assert tag in scalars, tag
    # the training scalars are logged every 10 updates (their means), and once more for a last partial window
    assert len(scalars["loss/total"]) == -(-s["updates"] // 10)
    # same seed, same numbers
    run_recipe("a2c_cartpole", *TINY, "--out", str(tmp_path / "b"))
    s2 = read_json(tmp_path / "b" / "summary.json")
    assert [e["mean"] for e in s2["evaluations"]] == [e["mean"] for e in s["evaluations"]]
    assert s2["test"]["returns"] == s["test"]["returns"] and s2["mean_overall_loss"] == s["mean_overall_loss"]
    # another seed, other numbers
    run_recipe("a2c_cartpole", *TINY, "--seed", "1", "--out", str(tmp_path / "c"))
    s3 = read_json(tmp_path / "c" / "summary.json")
    assert s3["mean_overall_loss"] != s["mean_overall_loss"] and s3["episodes"] != s["episodes"]


def _start(out, *extra):
    env = dict(os.environ, PYTHONWARNINGS="ignore")
    return subprocess.Popen(
        [sys.executable, str(ROOT / "recipes" / "a2c_cartpole.py"), *TINY, *extra, "--out", str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=ROOT,
        env=env,
    )


def _wait_for_checkpoint(out, proc, min_frames, min_evals=0):
    deadline = time.time() + 120
    while time.time() < deadline and proc.poll() is None:
        try:
            record = load_checkpoint(out)["record"]
            if record["frames"] >= min_frames and len(record["evals"]) >= min_evals:
                return
        except (ConfigError, KeyError):  # not written yet (the writes are atomic: never half a file)
            pass
        time.sleep(0.02)


# seed 1 at these settings (pinned, not the tuned defaults) has its best evaluation first, before the cut
SEED = ("--seed", "1", "--lr", "4e-3", "--optim-eps", "1e-5", "--lr-horizon", "0")
LOSS_MEANS = ("mean_actor_loss", "mean_critic_loss", "mean_entropy_loss", "mean_overall_loss")


def _same_result(a, b):
    untimed = lambda s: [{k: v for k, v in e.items() if k != "seconds"} for e in s["evaluations"]]  # noqa: E731
    assert untimed(a) == untimed(b)
    for key in ("frames", "updates", "episodes", "mean_reward", "min_reward", "max_reward", *LOSS_MEANS):
        assert a[key] == b[key], key
    assert a["test"] == b["test"] and a["test_best"] == b["test_best"]


@pytest.mark.slow  # 18 s, and timing-bound under load; the default run keeps the finished-run resume test
def test_sigint_and_kill_9_resume_to_the_same_result_as_one_go(tmp_path):
    whole = tmp_path / "whole"
    run_recipe("a2c_cartpole", *TINY, *SEED, "--out", str(whole))
    one_go = read_json(whole / "summary.json")
    # at this seed the best evaluation is the first (before the cut), so the best model is not the last one
    assert max(one_go["evaluations"], key=lambda e: e["mean"])["frames"] == 2000
    assert one_go["test_best"]["returns"] != one_go["test"]["returns"]
    # SIGINT after the first evaluation (2,000 of 6,000 frames): a checkpoint, exit 130, resume equals one go,
    # the best model's test and every loss mean included
    cut = tmp_path / "cut"
    proc = _start(cut, *SEED)
    _wait_for_checkpoint(cut, proc, 2000, min_evals=1)
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 130, stderr[-2000:]
    assert "--resume" in stdout and "Traceback" not in stderr
    cut_record = load_checkpoint(cut)["record"]
    assert 2000 <= cut_record["frames"] < 6000 and len(cut_record["evals"]) >= 1
    run_recipe("a2c_cartpole", "--resume", str(cut))
    _same_result(one_go, read_json(cut / "summary.json"))
    # kill -9 after a periodic checkpoint: the stale lock is taken over, TensorBoard holds each step once
    killed = tmp_path / "killed"
    proc = _start(killed, *SEED)
    _wait_for_checkpoint(killed, proc, 1000)
    time.sleep(0.3)  # a few more updates logged after the checkpoint, then lost with the process
    proc.kill()
    proc.communicate(timeout=60)
    assert (killed / ".writer.lock").exists() and not (killed / "summary.json").exists()
    run_recipe("a2c_cartpole", "--resume", str(killed))
    _same_result(one_go, read_json(killed / "summary.json"))
    from pipeline.run.logger import read_events

    steps = [step for step, _ in read_events(killed)["scalars"]["loss/total"]]
    assert len(steps) == len(set(steps)) == -(-one_go["updates"] // 10)
    assert sorted(read_events(killed)["scalars"]["loss/total"]) == sorted(read_events(whole)["scalars"]["loss/total"])
    assert not (killed / ".writer.lock").exists()


def test_the_default_run_solves_cartpole_v1_in_seconds(tmp_path):
    """The default config on CartPole-v1 at the default seed (README's main command): early-stopped at the
    threshold, the 20-play test at 475 or more (random: ~22); the criterion holds on 10 of 10 other seeds
    (``benchmarks/check_learning_tests.py``)."""
    case = CASES["a2c_solves_cartpole"]
    out = tmp_path / "v1"
    run_recipe(case.recipe, *case.argv, *case.extra, "--out", str(out))
    s = read_json(out / "summary.json")
    assert s["env_id"] == "CartPole-v1" and s["reward_threshold"] == 475.0
    assert case.holds(case.figure(s)), s["test"]


def _random_pendulum_return(episodes: int) -> float:
    """Uniform random torques in [-2, 2] on the test's own seeds."""
    import torch
    from tensordict.nn import TensorDictModule

    from pipeline.algos.protocol import TEST_SEED
    from pipeline.analysis.evaluation import evaluate

    g = torch.Generator().manual_seed(0)

    class Uniform(torch.nn.Module):
        def forward(self, obs):
            return torch.rand(obs.shape[:-1] + (1,), generator=g) * 4 - 2

    policy = TensorDictModule(Uniform(), in_keys=["observation"], out_keys=["action"])
    return evaluate("Pendulum-v1", policy, episodes, TEST_SEED)["returns"].mean().item()


def test_a_short_pendulum_run_improves_well_above_random(tmp_path):
    """Pendulum-v1 on 300,000 frames at its own defaults, the rate 3e-3 annealed over the budget (the swing-up to
    -250 is the slow test's 2M frames): the 10-play test mean at least 200 above random torques' (~-1,200) on the
    same seeds; it holds on 10 of 10 other seeds (``benchmarks/check_learning_tests.py``)."""
    case = CASES["a2c_pendulum_improves"]
    out = tmp_path / "pendulum"
    run_recipe(case.recipe, *case.argv, *case.extra, "--out", str(out))
    s = read_json(out / "summary.json")
    random_mean = _random_pendulum_return(10)
    assert random_mean == pytest.approx(RANDOM_PENDULUM, abs=0.1)
    assert case.holds(case.figure(s)), (s["test"]["mean"], random_mean)


@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_default_run_solves_cartpole_v1(tmp_path, seed):
    out = tmp_path / f"s{seed}"
    run_recipe("a2c_cartpole", "--seed", str(seed), "--no-progress", "--out", str(out), timeout=1200)
    s = read_json(out / "summary.json")
    assert s["test"]["mean"] >= 475, s["test"]


@pytest.mark.slow
def test_default_run_swings_up_pendulum(tmp_path):
    """``--env-id Pendulum-v1`` alone: Pendulum's own defaults, a 100-play test mean of -250 or better."""
    out = tmp_path / "pendulum"
    run_recipe(
        "a2c_cartpole", "--env-id", "Pendulum-v1", "--seed", "3", "--no-progress", "--out", str(out), timeout=1200
    )
    s = read_json(out / "summary.json")
    assert s["frames"] >= 2_000_000 and s["test"]["mean"] >= -250, s["test"]


def test_acrobot_runs_with_its_own_threshold(tmp_path):
    out = tmp_path / "acro"
    run_recipe(
        "a2c_cartpole",
        "--env-id",
        "Acrobot-v1",
        "--frames",
        "3000",
        "--eval-every",
        "0",
        "--test-episodes",
        "5",
        "--no-progress",
        "--out",
        str(out),
    )
    s = read_json(out / "summary.json")
    assert s["reward_threshold"] == -100.0
    assert s["test"]["solved_plays"] == sum(r >= -100.0 for r in s["test"]["returns"])


def test_resuming_a_finished_run_changes_nothing(tmp_path):
    """The whole summary (timings included: a retrain would differ there) and every TensorBoard scalar's steps and
    values stay as they were."""
    from pipeline.run.logger import read_events

    out = tmp_path / "done"
    run_recipe("a2c_cartpole", *TINY, "--out", str(out))
    before, events_before = read_json(out / "summary.json"), read_events(out)["scalars"]
    run_recipe("a2c_cartpole", "--resume", str(out))
    assert read_json(out / "summary.json") == before
    assert read_events(out)["scalars"] == events_before
    assert before["train_seconds"] > 0 and len(events_before["test/mean_return"]) == 1
    proc = run_recipe("a2c_cartpole", "--eval-every", "-5", "--out", str(tmp_path / "x"), check=False)
    assert proc.returncode == 2 and "--eval-every must be >= 0" in proc.stderr


def _functional_keys(state: dict) -> dict:
    """A loss module's state dict keyed as TorchRL's default ``A2CLoss(functional=True)`` keys it."""
    out = {}
    for key, value in state.items():
        for net in ("actor_network", "critic_network"):
            if key.startswith(f"{net}."):
                key = f"{net}_params" + key[len(net) :]
        out[key] = value
    return out


def test_a_checkpoint_of_another_layout_is_refused_and_the_run_kept(tmp_path):
    """A checkpoint keyed as TorchRL's functional ``A2CLoss`` keys it (an unreleased earlier layout): ``--resume``
    exits 2 with one line naming the directory, and the finished run's files are left as they were."""
    from pipeline.run.rundir import save_torch

    out = tmp_path / "old"
    run_recipe("a2c_cartpole", *TINY, "--out", str(out))
    before = read_json(out / "summary.json")
    ckpt = load_checkpoint(out)
    ckpt["loss_module"] = _functional_keys(ckpt["loss_module"])
    save_torch(out / "checkpoint.pt", ckpt)
    proc = run_recipe("a2c_cartpole", "--resume", str(out), check=False)
    assert proc.returncode == 2, proc.stderr[-2000:]
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "does not fit this version's a2c_cartpole" in lines[0] and str(out) in lines[0]
    assert read_json(out / "summary.json") == before


def test_the_critic_learns_its_coefficient_reaches_the_update(tmp_path):
    """A critic that gets no gradient leaves the advantage's baseline at its initial weights, whatever its
    coefficient: two runs of one seed that differ only in it must then differ in what the actor saw."""
    short = [*TINY[:3], "2000", *TINY[4:]]  # --frames 2000
    actor_loss = []
    for coef in ("1.0", "0.25"):
        out = tmp_path / coef
        run_recipe("a2c_cartpole", *short, "--critic-coef", coef, "--out", str(out))
        actor_loss.append(read_json(out / "summary.json")["mean_actor_loss"])
    assert actor_loss[0] != actor_loss[1]
