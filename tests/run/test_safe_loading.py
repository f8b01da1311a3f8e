"""Files read back from a run directory never run code: each loader refuses a crafted pickle in one line, leaving
the directory as it was; the allowlist is torch's own (plus tensordict's containers)."""

import dataclasses
import fractions
import os
import pathlib
import shutil
import subprocess
import sys

import numpy as np
import pytest
import torch

from pipeline.algos.record import TrainingRecord
from pipeline.run.checkpoint import load_checkpoint, safe_load
from pipeline.run.errors import ConfigError
from pipeline.run.rundir import save_torch
from tests.conftest import ROOT, run_recipe

TINY = [
    "--frames",
    "640",
    "--num-envs",
    "4",
    "--eval-every",
    "0",
    "--eval-episodes",
    "2",
    "--test-episodes",
    "2",
    "--no-progress",
]


@dataclasses.dataclass
class Payload:
    """Unpickling it calls ``call(*args)``: what a crafted file would run."""

    call: object
    args: tuple

    def __reduce__(self):
        return self.call, self.args


def touch_payload(marker: pathlib.Path) -> Payload:
    return Payload(pathlib.Path.touch, (marker,))


def system_payload(marker: pathlib.Path) -> Payload:
    return Payload(os.system, (f"touch {marker}",))


PAYLOADS = [touch_payload, system_payload]


def crafted(path: pathlib.Path, payload: Payload, shape: str = "checkpoint") -> None:
    """A file as ``torch.save`` writes it, the payload beside real tensors."""
    inner = {"loss_module": {"w": torch.zeros(2)}, "record": payload} if shape == "checkpoint" else {"w": payload}
    torch.save(inner, path)


def snapshot(directory: pathlib.Path) -> dict:
    """Every file and folder under ``directory``: bytes and modification time."""
    return {
        p.relative_to(directory): (p.read_bytes() if p.is_file() else None, p.stat().st_mtime_ns)
        for p in sorted(directory.rglob("*"))
    } | {".": (None, directory.stat().st_mtime_ns)}


def one_line(message: str) -> str:
    lines = message.strip().splitlines()
    assert len(lines) == 1, message
    return lines[0]


@pytest.fixture(scope="module")
def real_run(tmp_path_factory):
    """A tiny finished A2C run (its config.json, checkpoint.pt and models are genuine)."""
    out = tmp_path_factory.mktemp("real") / "run"
    run_recipe("a2c_cartpole", *TINY, "--out", str(out))
    return out


@pytest.fixture
def run_copy(real_run, tmp_path):
    out = tmp_path / "run"
    shutil.copytree(real_run, out)
    return out


@pytest.mark.parametrize("payload", PAYLOADS)
def test_the_crafted_pickle_would_run_its_code_if_unpickled(tmp_path, payload):
    """The payloads below are real: ``weights_only=False`` (the old loaders) creates the marker."""
    marker = tmp_path / "marker"
    crafted(tmp_path / "f.pt", payload(marker))
    torch.load(tmp_path / "f.pt", weights_only=False)
    assert marker.exists()


@pytest.mark.parametrize("payload", PAYLOADS)
def test_a_crafted_checkpoint_is_refused_in_one_line_and_runs_nothing(run_copy, tmp_path, payload):
    marker = tmp_path / "marker"
    crafted(run_copy / "checkpoint.pt", payload(marker))
    before = snapshot(run_copy)
    with pytest.raises(ConfigError, match="something other than tensors and plain data") as err:
        load_checkpoint(run_copy)
    line = one_line(str(err.value))
    assert str(run_copy / "checkpoint.pt") in line and "something other than tensors and plain data" in line
    assert not marker.exists() and snapshot(run_copy) == before


@pytest.mark.parametrize("payload", PAYLOADS)
@pytest.mark.parametrize("which", ["last_model.pt", "best_model.pt"])
def test_a_crafted_model_is_refused_in_one_line_and_runs_nothing(run_copy, tmp_path, payload, which):
    marker = tmp_path / "marker"
    crafted(run_copy / which, payload(marker), shape="model")
    before = snapshot(run_copy)
    with pytest.raises(ConfigError, match="holds something other than tensors and plain data") as err:
        safe_load(run_copy / which, "model")
    line = one_line(str(err.value))
    assert line.startswith(f"model {str(run_copy / which)!r} holds something other than tensors and plain data")
    assert not marker.exists() and snapshot(run_copy) == before


def test_genuine_models_and_checkpoints_load_safely(real_run, tmp_path):
    """What the project writes is tensors and plain data: a state dict (what a2c's load_actor reads), the models
    and checkpoint of a real run, a q_table tensor."""
    module = torch.nn.Sequential(torch.nn.Linear(4, 8), torch.nn.Tanh(), torch.nn.Linear(8, 2))
    save_torch(tmp_path / "last_model.pt", module.state_dict())
    loaded = safe_load(tmp_path / "last_model.pt", "model")
    assert loaded.keys() == module.state_dict().keys()
    assert all(torch.equal(loaded[k], v) for k, v in module.state_dict().items())
    module.load_state_dict(loaded)
    for name in ("last_model.pt", "best_model.pt"):
        assert all(isinstance(v, torch.Tensor) for v in safe_load(real_run / name, "model").values())
    ckpt = load_checkpoint(real_run)
    assert {"loss_module", "optimizer", "collector", "env", "record", "torch_rng"} <= set(ckpt)
    TrainingRecord.from_state(ckpt["record"])
    save_torch(tmp_path / "q_table.pt", torch.rand(3, 5, 4))
    assert safe_load(tmp_path / "q_table.pt", "Q-table").shape == (3, 5, 4)


@pytest.mark.parametrize("env_cls", ["CartPoleEnv", "PendulumEnv"])
def test_a_torch_envs_state_and_a_record_load_safely_and_restore_exactly(tmp_path, env_cls):
    """What checkpoint.pt holds of the env (arrays as tensors, PCG64 states as plain dicts) and of the training
    record goes through weights_only=True and restore them exactly (the same next draws)."""
    from pipeline.envs.cartpole import CartPoleEnv
    from pipeline.envs.pendulum import PendulumEnv

    cls = {"CartPoleEnv": CartPoleEnv, "PendulumEnv": PendulumEnv}[env_cls]
    env = cls(3, max_steps=5, seed=1)
    env.rollout(7, break_when_any_done=False)
    record = TrainingRecord(threshold=1.0, frames=7, episode_returns=[1.5, 2.0], evals=[{"frames": 7, "mean": 1.0}])
    save_torch(tmp_path / "state.pt", {"env": env.env_state_dict(), "record": record.state()})
    loaded = safe_load(tmp_path / "state.pt", "checkpoint")
    assert TrainingRecord.from_state(loaded["record"]) == record
    twin = cls(3, max_steps=5, seed=99)
    twin.load_env_state_dict(loaded["env"])
    mine, theirs = twin.env_state_dict(), env.env_state_dict()
    assert (
        all(torch.equal(mine[k], theirs[k]) for k in ("state", "steps", "returns")) and mine["rngs"] == theirs["rngs"]
    )
    for _ in range(3):  # new episodes: each copy's next draw from its restored generator
        assert torch.equal(twin.reset()["observation"], env.reset()["observation"])


def test_resume_of_a_crafted_checkpoint_exits_2_with_one_line_and_changes_nothing(run_copy, tmp_path):
    """The recipe's command line, as a user runs it, on a run directory whose config.json is valid (a real run's),
    its checkpoint.pt replaced by one whose unpickling would call ``os.system``."""
    marker = tmp_path / "marker"
    crafted(run_copy / "checkpoint.pt", system_payload(marker))
    before = snapshot(run_copy)
    proc = subprocess.run(
        [sys.executable, "recipes/a2c_cartpole.py", "--resume", str(run_copy)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 2, proc.stderr[-2000:]
    line = one_line(proc.stderr)
    assert line.startswith("error: checkpoint ") and str(run_copy / "checkpoint.pt") in line
    assert "something other than tensors and plain data" in line
    assert not marker.exists() and snapshot(run_copy) == before


def test_a_truncated_or_missing_file_is_refused_in_one_line(run_copy):
    data = (run_copy / "checkpoint.pt").read_bytes()
    (run_copy / "checkpoint.pt").write_bytes(data[: len(data) // 2])
    with pytest.raises(ConfigError, match="is unreadable") as err:
        load_checkpoint(run_copy)
    one_line(str(err.value))
    (run_copy / "empty.pt").write_bytes(b"")
    with pytest.raises(ConfigError, match="is unreadable"):
        safe_load(run_copy / "empty.pt", "model")
    with pytest.raises(ConfigError, match="does not exist"):
        safe_load(run_copy / "absent.pt", "model")


@pytest.mark.parametrize(
    "intruder",
    [
        TrainingRecord(),
        np.zeros(3),
        np.float64(1.5),
        np.random.default_rng(0),
        fractions.Fraction(1, 3),
        pathlib.Path("x"),
    ],
    ids=["project class", "ndarray", "numpy scalar", "numpy generator", "Fraction", "Path"],
)
def test_an_arbitrary_class_inside_a_genuine_checkpoint_is_refused(run_copy, intruder):
    """The allowlist holds only what is needed: a genuine checkpoint loads, and any other class put into it
    (this project's own, NumPy's, the standard library's) is refused."""
    ckpt = load_checkpoint(run_copy)
    ckpt["record"]["extra"] = intruder
    torch.save(ckpt, run_copy / "checkpoint.pt")
    with pytest.raises(ConfigError, match="something other than tensors and plain data"):
        load_checkpoint(run_copy)


def test_this_project_allows_no_global_of_its_own():
    """No ``add_safe_globals`` of NumPy or pipeline types: after importing the loaders and the recipes' modules,
    the extra globals are torch's and tensordict's only."""
    import pipeline.algos.a2c  # noqa: F401

    modules = {getattr(g, "__module__", None) or str(g) for g in torch.serialization.get_safe_globals()}
    assert all(m.split(".")[0] in {"torch", "tensordict"} or "tensordict" in m for m in modules), modules
