"""A run stopped in the middle of training and resumed ends as one go does: every summary field (timings aside) and
every TensorBoard scalar. The stops are placed by update count, in this process, so no timing decides where they
fall: SIGINT delivered to the process after a fixed update (the recipe checkpoints and exits 130), and a kill right
after a periodic checkpoint (the run directory as that checkpoint left it, copied aside, then resumed). The long
version with real signals and ``kill -9`` from outside is the slow test in ``test_a2c.py``."""

import os
import shutil
import signal

import pytest

from pipeline.algos.session import TrainingSession
from pipeline.run.logger import read_events
from tests.conftest import read_json, run_recipe

UNCOMPARED = {  # timings, and the directory a run was written in
    "train_seconds",
    "wall_time",
    "seconds",
    "seconds_to_solve",
    "seconds_to_stable_solve",
    "run_dir",
}
A2C = (
    *("--num-envs", "8", "--frames", "4000", "--eval-every", "1000", "--eval-episodes", "3"),
    *("--test-episodes", "5", "--hidden", "16", "--checkpoint-every", "5", "--no-progress"),
    *("--seed", "1", "--lr", "4e-3", "--optim-eps", "1e-5", "--lr-horizon", "0"),
)


def _untimed(x):
    if isinstance(x, dict):
        return {k: _untimed(v) for k, v in x.items() if k not in UNCOMPARED}
    if isinstance(x, list):
        return [_untimed(v) for v in x]
    return x


def _scalars(run_dir):
    return {tag: sorted(v) for tag, v in read_events(run_dir)["scalars"].items() if not tag.startswith("time/")}


def _assert_same_as_one_go(one_go_dir, resumed_dir):
    assert _untimed(read_json(resumed_dir / "summary.json")) == _untimed(read_json(one_go_dir / "summary.json"))
    whole, resumed = _scalars(one_go_dir), _scalars(resumed_dir)
    assert whole.keys() == resumed.keys()
    for tag in whole:
        assert resumed[tag] == whole[tag], tag  # each step once, with the one-go value


@pytest.fixture(scope="module")
def one_go(tmp_path_factory):
    out = tmp_path_factory.mktemp("a2c") / "whole"
    run_recipe("a2c_cartpole", *A2C, "--out", str(out))
    return out


def test_sigint_after_an_update_then_resume_equals_one_go(tmp_path, monkeypatch, one_go):
    after_update = TrainingSession.after_update

    def interrupted(self, *args, **kwargs):
        after_update(self, *args, **kwargs)
        if self.record.updates == 37:  # between checkpoints (every 5) and after the first evaluation (25 updates)
            os.kill(os.getpid(), signal.SIGINT)

    monkeypatch.setattr(TrainingSession, "after_update", interrupted)
    cut = tmp_path / "cut"
    proc = run_recipe("a2c_cartpole", *A2C, "--out", str(cut), check=False)
    assert proc.returncode == 130 and "--resume" in proc.stdout, proc.stderr[-2000:]
    assert not (cut / "summary.json").exists()
    monkeypatch.setattr(TrainingSession, "after_update", after_update)
    run_recipe("a2c_cartpole", "--resume", str(cut))
    _assert_same_as_one_go(one_go, cut)


def test_a_kill_right_after_a_checkpoint_then_resume_equals_one_go(tmp_path, monkeypatch, one_go):
    save, killed = TrainingSession.save, tmp_path / "killed"

    def save_and_copy(self):
        save(self)
        if self.record.updates == 60 and not killed.exists():  # the process dies here: its directory is this copy
            shutil.copytree(self.dir, killed)

    monkeypatch.setattr(TrainingSession, "save", save_and_copy)
    run_recipe("a2c_cartpole", *A2C, "--out", str(tmp_path / "went_on"))
    monkeypatch.setattr(TrainingSession, "save", save)
    assert not (killed / "summary.json").exists() and (killed / "checkpoint.pt").exists()
    run_recipe("a2c_cartpole", "--resume", str(killed))
    _assert_same_as_one_go(one_go, killed)


REINFORCE = (
    *("--baseline", "with", "--seeds", "1", "--cpus", "1", "--frames", "6000", "--batch-episodes", "8"),
    *("--eval-every", "2000", "--eval-episodes", "3", "--test-episodes", "5"),
    *("--no-progress", "--seed", "2"),
)
JOB = "runs/with_baseline_seed2"  # reinforce.run_name(True, 2): the one run of the study


def test_a_reinforce_study_stopped_mid_run_resumes_to_the_same_result(tmp_path, monkeypatch):
    """REINFORCE's unit of resume is the run: the stopped one starts again from its seed (see the recipe)."""
    whole = tmp_path / "whole"
    run_recipe("reinforce_linear", *REINFORCE, "--out", str(whole))
    after_update = TrainingSession.after_update

    def interrupted(self, *args, **kwargs):
        after_update(self, *args, **kwargs)
        if self.record.updates == 7:  # after the first evaluation
            os.kill(os.getpid(), signal.SIGINT)

    monkeypatch.setattr(TrainingSession, "after_update", interrupted)
    cut = tmp_path / "cut"
    proc = run_recipe("reinforce_linear", *REINFORCE, "--out", str(cut), check=False)
    assert proc.returncode == 130 and "stopped after" in proc.stdout, proc.stderr[-2000:]
    assert (cut / JOB / "tb").exists() and not (cut / JOB / "summary.json").exists()
    monkeypatch.setattr(TrainingSession, "after_update", after_update)
    run_recipe("reinforce_linear", "--resume", str(cut))
    _assert_same_as_one_go(whole / JOB, cut / JOB)  # the stored study (every flag as it ran), each step logged once
