"""What an A2C run reports: its summary, the printed table, the plots, and its trained actor read back."""

from __future__ import annotations

import json
from pathlib import Path

import matplotlib.pyplot as plt
from torchrl.modules import MLP
from torchrl.objectives import A2CLoss

from pipeline.algos.a2c.config import Config, budget_text, resumed_config
from pipeline.algos.record import TrainingRecord
from pipeline.analysis.plots import learning_curve
from pipeline.envs import make_env
from pipeline.modules.actor_critic import make_actor_critic
from pipeline.run.checkpoint import safe_load
from pipeline.run.errors import ConfigError
from pipeline.run.rundir import save_figure


def networks_compiled(networks) -> bool:
    """Whether every MLP of ``networks`` (the actor and critic) runs compiled: ``nn.Module.compile`` in place, as
    :func:`pipeline.algos.a2c.parts.compile_networks` does; False after its fallback to eager."""
    mlps = [m for net in networks for m in net.modules() if isinstance(m, MLP)]
    return bool(mlps) and all(getattr(m, "_compiled_call_impl", None) is not None for m in mlps)


def summarize(cfg: Config, record: TrainingRecord, test_last: dict, test_best: dict, networks=()) -> dict:
    """The run's ``summary.json``: the budget, the record's figures and the 100-play tests; ``compiled``: whether
    ``networks`` (the actor and critic) ran compiled (a ``--compile`` that fell back to eager reads False)."""
    return {
        "env_id": cfg.env_id,
        "preset": cfg.preset,
        "reward_threshold": record.threshold,
        "budget": budget_text(cfg),
        "compiled": networks_compiled(networks),
        **record.summary(),
        "test": test_last,
        "test_best": test_best,
    }


def plot_curves(record: TrainingRecord, run_dir: Path) -> None:
    """``learning_curve.png`` (training episode returns and greedy evaluations against frames) and
    ``loss_curves.png`` (actor, critic, entropy and total loss per update)."""
    save_figure(learning_curve(record, "A2C learning curve"), run_dir / "learning_curve.png")
    fig, axes = plt.subplots(1, 4, figsize=(16, 3.5))
    for ax, name in zip(axes, ("actor", "critic", "entropy", "total"), strict=False):
        ax.plot(record.losses.get(name, []), lw=0.6)
        ax.set(xlabel="update", title=f"{name} loss")
    save_figure(fig, run_dir / "loss_curves.png")


def read_summary(run_dir: Path) -> dict:
    """``summary.json`` of a finished run."""
    return json.loads((Path(run_dir) / "summary.json").read_text())


def load_actor(run_dir: Path, which: str = "last", env_id: str | None = None):
    """The trained actor of a run directory (``which``: ``"last"`` or ``"best"``), for ``env_id``'s specs."""
    cfg = resumed_config(run_dir)
    path = Path(run_dir) / f"{which}_model.pt"
    if not path.exists():
        raise ConfigError(f"{str(run_dir)!r} has no {path.name}; is it a finished a2c_cartpole run?")
    env = make_env(env_id or cfg.env_id)
    actor, critic = make_actor_critic(
        env, cfg.hidden, cfg.activation, cfg.shared, log_std_init=cfg.log_std_init, loc_bound=cfg.loc_bound
    )
    loss_module = A2CLoss(actor, critic, functional=False)  # as the recipe keys its files
    try:
        loss_module.load_state_dict(safe_load(path, "model"))  # tensors only: a crafted file cannot run code
    except RuntimeError as err:
        first = (str(err).splitlines() or [""])[0][:160]
        raise ConfigError(f"{str(path)!r} does not fit this version's A2C model ({first})") from None
    env.close()
    return actor, cfg


def report(s: dict, run_dir: Path) -> str:
    """The printed report: training figures and the 100-play test table of the last and best model."""
    if s["reward_threshold"] is None:
        solve = f"no reward threshold for {s['env_id']}: the test's mean return is the measure"
    elif s["frames_to_solve"] is not None:
        solve = (
            f"first reached {s['reward_threshold']:.0f} after {s['frames_to_solve']:,} frames "
            f"({s['seconds_to_solve']:.1f} s)"
        )
    else:
        solve = "never reached the threshold"
    lines = [
        f"{s['env_id']}: {s['frames']:,} frames in {s['train_seconds']:.1f} s of training "
        f"({s['frames'] / max(s['train_seconds'], 1e-9):,.0f} frames/s); evaluation {solve}",
        f"{'model':<6} {'plays':>5} {'mean':>8} {'std':>7} {'min':>6} {'max':>6} {'var':>9} {'95% CI':>17} "
        f"{'solved':>6}",
    ]
    for name, t in (("last", s["test"]), ("best", s["test_best"])):
        lines.append(
            f"{name:<6} {t['episodes']:>5} {t['mean']:>8.1f} {t['std']:>7.1f} {t['min']:>6.0f} "
            f"{t['max']:>6.0f} {t['var']:>9.1f} [{t['ci_low']:>7.1f}, {t['ci_high']:>7.1f}] "
            f"{str(t['solved_plays']) if t['solved_plays'] is not None else '-':>6}"
        )
    lines.append(f"run directory: {run_dir}")
    return "\n".join(lines)
