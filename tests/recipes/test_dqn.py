import os
import signal

import pytest

from pipeline.algos.session import TrainingSession
from pipeline.run.cli import run_cli
from pipeline.run.logger import read_events
from tests.conftest import load_recipe, read_json, run_recipe
from tests.learning_cases import CASES

TINY = [
    "--frames",
    "3072",
    "--learning-starts",
    "512",
    "--gradient-steps",
    "8",
    "--batch-size",
    "32",
    "--buffer-size",
    "2000",
    "--hidden",
    "32",
    "--eval-every",
    "1024",
    "--eval-episodes",
    "5",
    "--test-episodes",
    "10",
    "--checkpoint-every",
    "3",
    "--log-every",
    "2",
    "--no-progress",
]


class Killed(Exception):
    """A process dying where it stands (kill -9): no handler, no checkpoint."""


UNTIMED = ("frames", "updates", "episodes", "gradient_steps", "mean_reward", "min_reward", "max_reward")


def _same_result(a, b):
    untimed = lambda s: [{k: v for k, v in e.items() if k != "seconds"} for e in s["evaluations"]]  # noqa: E731
    assert untimed(a) == untimed(b)
    for key in (*UNTIMED, "mean_td_loss", "mean_overall_loss"):
        assert a[key] == b[key], key
    assert a["test"] == b["test"] and a["test_best"] == b["test_best"]


def test_short_run_writes_everything_and_repeats(tmp_path):
    out = tmp_path / "a"
    run_recipe("dqn_cartpole", *TINY, "--double", "--out", str(out))
    s = read_json(out / "summary.json")
    assert s["algorithm"] == "Double DQN" and s["frames"] == 3072 and s["test"]["episodes"] == 10
    # 12 batches of 256 frames; the first learns once 512 frames are in (the second batch), 8 steps each
    assert s["updates"] == 12 and s["gradient_steps"] == 11 * 8
    for name in ("checkpoint.pt", "best_model.pt", "last_model.pt", "config.json", "learning_curve.png"):
        assert (out / name).exists()
    scalars = read_events(out)["scalars"]
    for tag in ("loss/td", "loss/total", "train/grad_norm", "train/epsilon", "train/episode_return", "time/fps"):
        assert tag in scalars, tag
    for tag in ("eval/mean_return", "eval/min_return", "test/mean_return", "test/best_model_mean_return"):
        assert tag in scalars, tag
    assert not any(tag.startswith("train/advantage") for tag in scalars)
    # same seed, same numbers
    run_recipe("dqn_cartpole", *TINY, "--double", "--out", str(tmp_path / "b"))
    _same_result(s, read_json(tmp_path / "b" / "summary.json"))


def test_resume_after_sigint_or_a_kill_equals_one_go(tmp_path, monkeypatch):
    """SIGINT mid-run: a checkpoint (the replay buffer, the target updater's counter and epsilon in it), exit 130,
    and ``--resume`` ends with one go's numbers; a process killed after a periodic checkpoint (its later progress
    lost, as with kill -9) resumes from that checkpoint to the same numbers."""
    whole = tmp_path / "whole"
    run_recipe("dqn_cartpole", *TINY, "--out", str(whole))
    one_go = read_json(whole / "summary.json")
    after_update = TrainingSession.after_update

    def interrupted(self, *args, **kwargs):
        after_update(self, *args, **kwargs)
        if self.record.frames == 1792:  # 7 batches: mid-window, after an evaluation, 1 past a checkpoint
            os.kill(os.getpid(), signal.SIGINT)

    monkeypatch.setattr(TrainingSession, "after_update", interrupted)
    cut = tmp_path / "cut"
    proc = run_recipe("dqn_cartpole", *TINY, "--out", str(cut), check=False)
    assert proc.returncode == 130 and "--resume" in proc.stdout, proc.stderr[-2000:]
    monkeypatch.setattr(TrainingSession, "after_update", after_update)
    run_recipe("dqn_cartpole", "--resume", str(cut))
    _same_result(one_go, read_json(cut / "summary.json"))

    def killed(self, *args, **kwargs):
        after_update(self, *args, **kwargs)
        if self.record.frames == 2560:  # 10 batches: the last checkpoint at 9
            raise Killed  # dies without a checkpoint of its own

    monkeypatch.setattr(TrainingSession, "after_update", killed)
    dead = tmp_path / "dead"
    with pytest.raises(Killed):
        run_cli(*load_recipe("dqn_cartpole"), [*TINY, "--out", str(dead)])
    assert not (dead / "summary.json").exists()
    monkeypatch.setattr(TrainingSession, "after_update", after_update)
    run_recipe("dqn_cartpole", "--resume", str(dead))
    _same_result(one_go, read_json(dead / "summary.json"))
    steps = [step for step, _ in read_events(dead)["scalars"]["loss/td"]]
    assert len(steps) == len(set(steps))  # TensorBoard holds each step once


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--lr", "nan"], "--lr must be in (0, 1], got nan"),
        (["--gamma", "-0.5"], "--gamma must be in [0, 1], got -0.5"),
        (["--batch-size", "0"], "--batch-size must be >= 1, got 0"),
        (["--tau", "inf"], "--tau must be in (0, 1], got inf"),
        (["--buffer-size", "100000000000000"], "--buffer-size 100,000,000,000,000 needs ~"),
        (["--env-id", "Pendulum-v1"], "--env-id must have discrete actions"),
    ],
)
def test_bad_input_exits_2_with_one_line(tmp_path, args, message):
    out = tmp_path / "bad"
    proc = run_recipe("dqn_cartpole", *args, "--out", str(out), check=False)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], proc.stderr
    assert not out.exists()


def test_a_short_run_learns_well_above_random(tmp_path):
    """8,192 frames, 8 envs, 32 gradient steps of 256 after each 256 frames, a 64 x 64 network (928 gradient steps),
    its settings pinned whatever the defaults become: the 20-play greedy test mean at least 60, where a random policy
    scores ~22; the criterion holds on 10 of 10 other seeds (``benchmarks/check_learning_tests.py``)."""
    out = tmp_path / "short"
    case = CASES["dqn_learns"]
    run_recipe(case.recipe, *case.argv, *case.extra, "--out", str(out))
    s = read_json(out / "summary.json")
    assert s["frames"] == 8192 and s["gradient_steps"] == 928
    assert case.holds(case.figure(s)), s["test"]
