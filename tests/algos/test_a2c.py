import itertools
from pathlib import Path

import pytest
import torch

from pipeline.algos import a2c
from pipeline.algos.record import TrainingRecord
from pipeline.run.errors import ConfigError
from pipeline.run.logger import read_events
from tests.conftest import load_recipe
from tests.recipes.test_tensorboard_tags import check as check_tags
from tests.recipes.test_tensorboard_tags import documented_tags


def train(cfg: a2c.Config) -> dict:
    """The recipe's main (its chain) in this process; returns the summary."""
    return load_recipe("a2c_cartpole")[1](cfg)


@pytest.mark.parametrize("unit", ["frames", "episodes"])
def test_linear_lr_anneals_over_the_budget_in_its_own_unit(unit):
    cfg = a2c.Config(lr=0.01, frames=1000, lr_horizon=0, episodes=50 if unit == "episodes" else None)
    record = TrainingRecord()
    assert a2c.lr_at(cfg, record) == pytest.approx(0.01)
    if unit == "episodes":
        record.frames, record.episodes = 10**6, 25  # frames far past --frames: only episodes count
    else:
        record.frames, record.episodes = 500, 10**6
    assert a2c.lr_at(cfg, record) == pytest.approx(0.005)
    record.frames, record.episodes = 2000, 100
    assert a2c.lr_at(cfg, record) == 0.0
    assert a2c.lr_at(a2c.Config(lr=0.01, lr_schedule="constant"), record) == 0.01


def test_a_frame_budget_shorter_than_the_horizon_anneals_over_the_horizon():
    record = TrainingRecord()
    record.frames = 100_000
    short = a2c.Config(lr=0.01, frames=100_000)  # the default horizon, 500,000 frames
    assert a2c.lr_at(short, record) == pytest.approx(0.008)
    assert a2c.lr_at(a2c.Config(lr=0.01, frames=100_000, lr_horizon=0), record) == 0.0
    long = a2c.Config(lr=0.01, frames=1_000_000)  # a budget past the horizon anneals over itself
    assert a2c.lr_at(long, record) == pytest.approx(0.009)
    # a short budget's rates are a prefix of the horizon-long run's: the same seed learns the same way
    record.frames = 60_000
    assert a2c.lr_at(short, record) == a2c.lr_at(a2c.Config(lr=0.01, frames=500_000), record)
    with pytest.raises(ConfigError, match="lr_horizon must be >= 0 frames, got -1"):
        a2c.validate(a2c.Config(lr_horizon=-1))


def test_an_episode_budget_logs_an_lr_that_ends_near_zero(tmp_path):
    cfg = a2c.Config(
        episodes=60,
        num_envs=4,
        hidden=(8,),
        eval_every=0,
        eval_episodes=2,
        test_episodes=2,
        log_every=1,
        out=Path(tmp_path) / "run",
        progress=False,
    )
    summary = train(cfg)
    scalars = read_events(cfg.out)["scalars"]
    check_tags(set(scalars), documented_tags())  # README's namespace under an episode budget too
    lr = [v for _, v in scalars["train/lr"]]
    assert lr[0] == pytest.approx(cfg.lr) and lr[-1] < 0.1 * cfg.lr
    assert all(a >= b for a, b in itertools.pairwise(lr))
    assert summary["episodes"] >= 60
    for name in ("learning_curve.png", "loss_curves.png", "summary.json", "checkpoint.pt"):
        assert (cfg.out / name).exists()
    # one TensorBoard run per experiment: the hparams entry is in the run's own event file, no nested run
    tb = cfg.out / "tb"
    assert [p for p in tb.iterdir() if p.is_dir()] == [] and len(list(tb.glob("events.out.tfevents.*"))) == 1


def test_continuous_actions_train_and_report_without_solved_plays(tmp_path):
    cfg = a2c.Config(
        env_id="Pendulum-v1",
        frames=1600,
        num_envs=4,
        steps=8,
        hidden=(8,),
        eval_every=800,
        eval_episodes=2,
        test_episodes=2,
        reward_scale=0.1,
        out=Path(tmp_path) / "run",
        progress=False,
    )
    s = train(cfg)
    assert s["frames"] == 1600 and s["reward_threshold"] is None and s["frames_to_solve"] is None
    # the learner saw reward x 0.1; the episodes it reports are Pendulum's own costs (early ones ~ -1,000 or below)
    assert s["episodes"] >= 8 and s["min_reward"] < -300
    assert s["test"]["solved_plays"] is None and s["test"]["mean"] < 0  # Pendulum's returns are costs
    assert "no reward threshold for Pendulum-v1" in a2c.report(s, cfg.out)
    actor, _ = a2c.load_actor(cfg.out)
    assert sum(p.numel() for p in actor.parameters()) > 0


def test_the_logged_window_holds_means_and_the_last_counters():
    record = TrainingRecord()
    for i in range(1, 5):
        record.window_add(
            {"loss/total": float(i), "time/fps": 100.0 * i, **({"train/episode_return": 9.0} if i == 2 else {})}
        )
    assert record.window_flush() == {"loss/total": 2.5, "time/fps": 400.0, "train/episode_return": 9.0}
    assert record.window_flush() == {} and record.log_window == {}


def _tiny(tmp_path, name, **kw):
    return a2c.Config(
        frames=800,
        num_envs=4,
        hidden=(8,),
        eval_every=400,
        eval_episodes=2,
        test_episodes=3,
        out=Path(tmp_path) / name,
        progress=False,
        **kw,
    )


def test_a_failing_compile_warns_and_trains_eager_to_the_same_numbers(tmp_path, monkeypatch):
    eager = train(_tiny(tmp_path, "eager"))

    def broken(*args, **kwargs):
        raise RuntimeError("no C++ compiler here")

    monkeypatch.setattr(torch, "compile", broken)
    with pytest.warns(
        UserWarning, match="--compile: torch.compile failed .RuntimeError: no C\\+\\+ compiler here.; running eager"
    ):
        fallback = train(_tiny(tmp_path, "fallback", compile=True))
    assert fallback["test"]["returns"] == eager["test"]["returns"]
    assert fallback["mean_overall_loss"] == eager["mean_overall_loss"]
    assert not fallback["compiled"] and not eager["compiled"]  # the summary says the compile did not happen


LOSS_MEANS = ("mean_actor_loss", "mean_critic_loss", "mean_entropy_loss", "mean_overall_loss")


def test_a_compiled_run_is_compiled_and_matches_eager(tmp_path):
    """``--compile`` compiles (the summary's ``compiled``) and trains to eager's numbers within a stated tolerance:
    every loss mean within 1e-4 relative (compiled kernels may round differently) and the same episodes and
    test returns (a rounding difference that flipped an action would show there)."""
    eager = train(_tiny(tmp_path, "eager"))
    compiled = train(_tiny(tmp_path, "compiled", compile=True))
    assert compiled["compiled"] and not eager["compiled"]
    for key in LOSS_MEANS:
        assert compiled[key] == pytest.approx(eager[key], rel=1e-4, abs=1e-6), key
    assert compiled["episodes"] == eager["episodes"] and compiled["test"]["returns"] == eager["test"]["returns"]


@pytest.mark.slow
def test_compiled_runs_repeat_their_numbers(tmp_path):
    """Same seed, same numbers with --compile too (its kernels need not match eager's to the last bit)."""
    a = train(_tiny(tmp_path, "a", compile=True))
    b = train(_tiny(tmp_path, "b", compile=True))
    assert a["compiled"] and b["compiled"]
    assert a["test"]["returns"] == b["test"]["returns"]
    assert all(a[k] == b[k] for k in LOSS_MEANS)
    c = train(_tiny(tmp_path, "c", compile=True, seed=1))  # another seed, other numbers
    assert c["compiled"] and c["mean_overall_loss"] != a["mean_overall_loss"]


def test_an_env_id_brings_its_own_defaults_and_flags_still_win():
    import importlib.util

    from pipeline.run.cli import run_cli

    spec = importlib.util.spec_from_file_location(
        "a2c_recipe", Path(__file__).parents[2] / "recipes" / "a2c_cartpole.py"
    )
    recipe = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(recipe)
    seen = []
    run_cli(a2c.Config, seen.append, argv=["--env-id=Pendulum-v1", "--gamma", "0.95"], defaults=recipe.defaults)
    run_cli(a2c.Config, seen.append, argv=["--seed", "4"], defaults=recipe.defaults)
    run_cli(
        a2c.Config, seen.append, argv=["--env_id", "Pendulum-v1"], defaults=recipe.defaults
    )  # tyro's other spelling
    run_cli(
        a2c.Config, seen.append, argv=["--env-id", "Pendulum-v1", "--env-id", "Acrobot-v1"], defaults=recipe.defaults
    )
    pendulum, cartpole, underscored, last_wins = seen
    assert underscored == a2c.config_for("Pendulum-v1")
    assert last_wins == a2c.config_for("Acrobot-v1") == a2c.Config(env_id="Acrobot-v1")
    assert pendulum.env_id == "Pendulum-v1" and pendulum.gamma == 0.95  # the flag
    assert (pendulum.steps, pendulum.lr, pendulum.reward_scale, pendulum.frames) == (8, 1e-3, 0.1, 2_000_000)
    assert cartpole == a2c.Config(seed=4)  # CartPole: Config's own defaults


def test_a_run_of_another_version_is_refused_not_resumed_with_other_behaviour(tmp_path):
    import json

    from pipeline.run.errors import ConfigError
    from pipeline.run.rundir import write_config

    cfg = a2c.Config(frames=100_000, out=tmp_path)
    write_config(tmp_path, cfg, cfg.seed, "cpu")
    assert a2c.resumed_config(tmp_path).lr_horizon == cfg.lr_horizon  # this version's run resumes as stored
    stored = json.loads((tmp_path / "config.json").read_text())
    del stored["config"]["lr_horizon"]  # as a run of the version before wrote it
    stored["config"]["loc_scale"] = 1.0  # and a field this version does not have
    (tmp_path / "config.json").write_text(json.dumps(stored))
    with pytest.raises(ConfigError, match=r"run of another version \(no lr_horizon, an unknown loc_scale\)"):
        a2c.resumed_config(tmp_path)


def test_a_model_file_of_another_layout_is_refused_in_one_line(tmp_path):
    """A model file keyed as TorchRL's functional ``A2CLoss`` keys it (``actor_network_params.*``, the layout of an
    unreleased earlier version) does not fit the recipe's loss: ``load_actor`` refuses it with one line."""
    import dataclasses

    from torchrl.objectives import A2CLoss

    from pipeline.envs import make_env
    from pipeline.run.errors import ConfigError
    from pipeline.run.rundir import save_torch, write_config

    cfg = dataclasses.replace(a2c.config_for("CartPole-v1"), out=tmp_path)
    env = make_env("CartPole-v1", num_envs=2, seed=0)
    old = A2CLoss(*a2c.make_models(env, cfg, torch.device("cpu")))  # TorchRL's default: functional
    assert any(k.startswith("actor_network_params.") for k in old.state_dict())
    write_config(tmp_path, cfg, cfg.seed, "cpu")
    save_torch(tmp_path / "last_model.pt", old.state_dict())
    with pytest.raises(ConfigError, match="does not fit this version's A2C model"):
        a2c.load_actor(tmp_path)
