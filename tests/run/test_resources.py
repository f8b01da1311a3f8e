"""Memory checked before it is taken: the estimator and the refusals (pipeline.run.resources)."""

from __future__ import annotations

import sys

import pytest

from pipeline.algos import a2c, reinforce
from pipeline.envs.memory import frame_bytes, rollout_needs
from pipeline.run.errors import ConfigError
from pipeline.run.resources import Need, available_bytes, human, require
from tests.conftest import load_recipe, run_recipe


def test_require_passes_what_fits_and_names_the_largest_need():
    require([Need("small", ("a",), 10)], available=100)
    with pytest.raises(ConfigError) as err:
        require([Need("small", ("a",), 10), Need("big", ("b", "c"), 200, "b 3 x c 4")], available=100)
    assert err.value.fields == ("b", "c")
    assert (
        str(err.value)
        == "b 3 x c 4 needs ~210 B of memory (big 200 B, small 10 B), but 100 B is available in this machine's memory"
    )
    assert err.value.as_flags().startswith("--b 3 x --c 4 needs")


def test_estimates_scale_with_the_sizes():
    assert human(2.5e9) == "2.5 GB" and human(999) == "999 B"
    assert available_bytes("cpu") > 10**8
    small, wide = frame_bytes("CartPole-v1", (64, 64)), frame_bytes("CartPole-v1", (256, 256))
    assert 1_000 < small < wide < 10_000
    needs = rollout_needs(
        "CartPole-v1",
        envs=("num_envs", 10),
        batch=(("num_envs", "steps"), 50, "num_envs 10 x steps 5"),
        hidden=(64,),
        backend="auto",
        eval_episodes=5,
        test_episodes=3,
    )
    assert [n.fields for n in needs] == [("num_envs",), ("num_envs", "steps"), ("eval_episodes", "test_episodes")]
    assert needs[1].bytes == 50 * frame_bytes("CartPole-v1", (64,))


def test_a2c_refuses_a_batch_out_of_reach_and_accepts_the_defaults():
    a2c.validate(a2c.Config())
    with pytest.raises(ConfigError) as err:
        a2c.validate(a2c.Config(num_envs=100_000_000))
    assert err.value.fields == ("num_envs", "steps")
    assert "num_envs 100000000 x steps 5 (500,000,000 frames a batch) needs ~" in str(err.value)
    assert "is available" in str(err.value)


def test_reinforce_refuses_episodes_out_of_reach():
    load_recipe("reinforce_linear")
    check_memory = sys.modules["_recipe_reinforce_linear"].check_memory
    check_memory(reinforce.Config())
    with pytest.raises(ConfigError) as err:
        check_memory(reinforce.Config(batch_episodes=50_000_000))
    assert err.value.fields == ("batch_episodes",)


def test_the_command_refuses_with_one_line_before_any_run_directory(tmp_path):
    out = tmp_path / "run"
    proc = run_recipe("a2c_cartpole", "--num-envs", "100000000", "--out", str(out), check=False)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: --num-envs 100000000 x --steps 5")
    assert "available" in lines[0] and not out.exists()
