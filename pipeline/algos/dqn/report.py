"""What a DQN run reports: its summary, the printed table (A2C's: the same protocol), the plots, and its trained
Q network read back."""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt

from pipeline.algos.a2c.report import report as plays_report
from pipeline.algos.dqn.config import Config, resumed_config
from pipeline.algos.dqn.parts import make_loss, make_q_actor
from pipeline.algos.record import TrainingRecord
from pipeline.analysis.plots import learning_curve
from pipeline.envs import make_env
from pipeline.run.checkpoint import safe_load
from pipeline.run.errors import ConfigError
from pipeline.run.rundir import save_figure


def algorithm(cfg: Config) -> str:
    return "Double DQN" if cfg.double else "DQN"


def summarize(cfg: Config, record: TrainingRecord, test_last: dict, test_best: dict, gradient_steps: int) -> dict:
    """The run's ``summary.json``: the algorithm, the budget, the record's figures (``updates``: batches, each
    followed by ``cfg.gradient_steps`` gradient steps once learning has started) and the 100-play tests."""
    return {
        "env_id": cfg.env_id,
        "algorithm": algorithm(cfg),
        "reward_threshold": record.threshold,
        "budget": f"{cfg.frames:,} frames",
        "gradient_steps": gradient_steps,
        **record.summary(),
        "test": test_last,
        "test_best": test_best,
    }


def plot_curves(record: TrainingRecord, run_dir: Path, title: str = "DQN") -> None:
    """``learning_curve.png`` (training episode returns and greedy evaluations against frames) and
    ``loss_curves.png`` (the TD loss per batch, a mean over its gradient steps)."""
    save_figure(learning_curve(record, f"{title} learning curve"), run_dir / "learning_curve.png")
    fig, ax = plt.subplots(figsize=(7, 3.5))
    ax.plot(record.losses.get("td", []), lw=0.6)
    ax.set(xlabel="batch (after learning starts)", ylabel="TD loss", yscale="log", title=f"{title} TD loss")
    save_figure(fig, run_dir / "loss_curves.png")


def report(s: dict, run_dir: Path) -> str:
    """The printed report: the algorithm, training figures and the 100-play test table of the last and best
    model."""
    return f"{s['algorithm']}, {s['gradient_steps']:,} gradient steps\n" + plays_report(s, run_dir)


def load_actor(run_dir: Path, which: str = "last", env_id: str | None = None):
    """The trained greedy Q actor of a run directory (``which``: ``"last"`` or ``"best"``) and its config."""
    cfg = resumed_config(run_dir)
    path = Path(run_dir) / f"{which}_model.pt"
    if not path.exists():
        raise ConfigError(f"{str(run_dir)!r} has no {path.name}; is it a finished dqn_cartpole run?")
    env = make_env(env_id or cfg.env_id)
    actor = make_q_actor(env, cfg.hidden, cfg.activation)
    try:
        make_loss(actor, cfg).load_state_dict(safe_load(path, "model"))  # tensors only: no code runs
    except RuntimeError as err:
        first = (str(err).splitlines() or [""])[0][:160]
        raise ConfigError(f"{str(path)!r} does not fit this version's DQN model ({first})") from None
    env.close()
    return actor, cfg
