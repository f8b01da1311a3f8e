"""A recipe run as a command: the flags rebuild the config exactly, and the command gives the same numbers."""

import dataclasses
import sys
from pathlib import Path

import pytest

from pipeline.algos import a2c, reinforce, tabular_td
from pipeline.run.cli import run_cli
from pipeline.run.launch import RecipeFailed, config_argv, recipe_command, run_recipe
from tests.conftest import load_recipe

CONFIGS = [
    ("a2c_cartpole", a2c.Config(seed=3, hidden=(7, 5), episodes=40, loc_bound=None, compile=True)),
    ("a2c_cartpole", a2c.config_for("Pendulum-v1", gamma=0.95, out=Path("/tmp/x"))),  # its env's own defaults
    ("reinforce_linear", reinforce.Config(critic_hidden=(), baseline="with", normalize_advantage=False)),
    ("qmaze_tabular", tabular_td.config_for("coursework", sizes=(7, 9), init=-1.5)),  # the preset's fields
]


@pytest.mark.parametrize("name,cfg", CONFIGS, ids=[f"{n}-{k}" for k, (n, _) in enumerate(CONFIGS)])
def test_the_flags_rebuild_the_config_exactly(name, cfg):
    config, _ = load_recipe(name)
    seen = []
    defaults = getattr(sys.modules[f"_recipe_{name}"], "defaults", None)
    run_cli(config, seen.append, config_argv(cfg), defaults=defaults)
    assert seen == [cfg]
    assert recipe_command(name, cfg)[1].endswith(f"recipes/{name}.py")


def test_the_command_gives_the_numbers_of_the_recipe_run_here(tmp_path):
    cfg = a2c.Config(
        frames=640,
        num_envs=4,
        hidden=(8,),
        eval_every=320,
        eval_episodes=2,
        test_episodes=3,
        progress=False,
        out=tmp_path / "command",
    )
    by_command = run_recipe("a2c_cartpole", cfg)
    here = load_recipe("a2c_cartpole")[1](dataclasses.replace(cfg, out=tmp_path / "here"))
    assert by_command["test"]["returns"] == here["test"]["returns"]
    assert by_command["mean_overall_loss"] == here["mean_overall_loss"] and by_command["frames"] == 640
    assert "recipes/a2c_cartpole.py" in (tmp_path / "command" / "command.log").read_text()


def test_a_refused_config_raises_with_the_recipes_one_line(tmp_path):
    with pytest.raises(RecipeFailed, match="exited 2: error: --eval-every must be >= 0, got -5"):
        run_recipe("a2c_cartpole", a2c.Config(eval_every=-5, out=tmp_path / "bad"))
    assert not (tmp_path / "bad").exists()
