"""The session's resume reader: a checkpoint is refused in one line unless it holds every part its learner needs."""

from types import SimpleNamespace

import pytest

from pipeline.algos.session import CHECKPOINT_KEYS, prepare
from pipeline.run.checkpoint import CHECKPOINT
from pipeline.run.errors import ConfigError
from pipeline.run.rundir import save_torch


def resume_from(run_dir, parts=()):
    cfg = SimpleNamespace(resume=run_dir)
    checked = []
    out = prepare(cfg, lambda d: cfg, checked.append, "an A2C", parts)
    return out, checked


def test_a_checkpoint_holding_every_part_resumes(tmp_path):
    save_torch(tmp_path / CHECKPOINT, {k: {"x": 1} for k in (*CHECKPOINT_KEYS, "replay")})
    (cfg, ckpt), checked = resume_from(tmp_path, ("replay",))
    assert set(ckpt) >= set(CHECKPOINT_KEYS) and checked == [cfg]


@pytest.mark.parametrize("missing", [*CHECKPOINT_KEYS, "replay"])
def test_a_checkpoint_missing_a_part_is_refused_before_any_work(tmp_path, missing):
    save_torch(tmp_path / CHECKPOINT, {k: {"x": 1} for k in (*CHECKPOINT_KEYS, "replay") if k != missing})
    with pytest.raises(ConfigError, match="checkpoint.pt is not an A2C checkpoint"):
        resume_from(tmp_path, ("replay",))
