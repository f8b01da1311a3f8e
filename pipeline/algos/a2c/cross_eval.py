"""What the cross-test of A2C models trained on CartPole-v0 and CartPole-v1 reads and reports
(``recipes/cross_eval.py`` trains and tests them): a sweep's selected models, the test matrix with intervals over
training seeds, the paired comparisons, the verdict on the coursework's surprise and the figure."""

from __future__ import annotations

import json
from pathlib import Path

import matplotlib.pyplot as plt
import torch
from torchrl.collectors import bootstrap_estimate

from pipeline.analysis.stats import adjust, compare
from pipeline.envs import time_limit
from pipeline.run.errors import ConfigError
from pipeline.run.rundir import save_figure, write_json

ENVS = ("CartPole-v0", "CartPole-v1")


def sweep_models(sweep: Path, rule: str, env_id: str) -> list[Path]:
    """The run directories of a finished sweep's selected configuration (one per seed), by ``rule``."""
    path = Path(sweep) / "summary.json"
    try:
        summary = json.loads(path.read_text())
        chosen = summary["best_by_report_rule" if rule == "report" else "best"]
        dirs = [Path(d) for d in chosen["trial_dirs"]]
    except (OSError, ValueError, KeyError, TypeError):
        raise ConfigError(
            f"{str(sweep)!r} is not a finished a2c_sweep directory (no readable summary.json with "
            "a selected configuration)"
        ) from None
    if summary.get("env_id", "CartPole-v1") != env_id:
        raise ConfigError(f"{str(sweep)!r} is a sweep on {summary.get('env_id')}, not {env_id}")
    for d in dirs:
        if not (d / "last_model.pt").exists():
            raise ConfigError(f"{str(sweep)!r}: its selected trial {str(d)!r} has no last_model.pt")
    return dirs


def matrix_of(returns: dict, seed: int) -> list[dict]:
    """One entry per (trained on, tested on): the plays' statistics, the mean's 95% interval over training seeds,
    each seed's own (with its plays' returns)."""
    matrix = []
    for (trained_on, tested_on), r in returns.items():
        means = r.mean(1)
        ci = bootstrap_estimate(means, statistic="mean", generator=torch.Generator().manual_seed(seed))
        matrix.append(
            {
                "trained_on": trained_on,
                "tested_on": tested_on,
                "min": r.min().item(),
                "max": r.max().item(),
                "std": r.std().item(),
                "var": r.var().item(),
                "mean": r.mean().item(),
                "ci_low": ci["ci_low"].item(),
                "ci_high": ci["ci_high"].item(),
                "seeds": means.tolist(),
                "per_seed": [
                    {
                        "min": x.min().item(),
                        "max": x.max().item(),
                        "std": x.std().item(),
                        "mean": x.mean().item(),
                        "returns": x.tolist(),
                    }
                    for x in r
                ],
            }
        )
    return matrix


def comparisons_of(returns: dict, seed: int) -> list[dict]:
    """v0-trained against v1-trained models on each env, Holm-adjusted over the two envs."""
    comparisons = []
    for tested_on in ENVS:
        a, b = returns[("CartPole-v0", tested_on)], returns[("CartPole-v1", tested_on)]
        comparisons.append(
            {
                "tested_on": tested_on,
                "a": "trained on CartPole-v0",
                "b": "trained on CartPole-v1",
                **compare(a.flatten(), b.flatten(), seed=seed),
            }
        )
    for c, p in zip(comparisons, adjust([c["welch_p"] for c in comparisons], "holm"), strict=False):
        c["p_holm"] = p
    return comparisons


def judge(returns, runs, converged) -> tuple[str, list]:
    """One sentence on the coursework's surprise (a v0-trained model beats the v1-trained one on v1)."""
    v0, v1 = returns[("CartPole-v0", "CartPole-v1")].mean(1), returns[("CartPole-v1", "CartPole-v1")].mean(1)
    per_seed = []
    for k, (a, b) in enumerate(zip(v0.tolist(), v1.tolist(), strict=False)):
        s1 = converged[("CartPole-v1", str(runs["CartPole-v1"][k]))]
        per_seed.append(
            {
                "seed_index": k,
                "v0_model_on_v1": a,
                "v1_model_on_v1": b,
                "v0_wins": a > b,
                "v1_model_solved_its_env": s1.get("frames_to_solve") is not None and b >= 475,
            }
        )
    wins = [p for p in per_seed if p["v0_wins"]]
    if not wins:
        return (
            f"The surprise does not hold: on CartPole-v1 no v0-trained model beat the v1-trained model of the same "
            f"seed (v0-trained {v0.mean():.1f} against v1-trained {v1.mean():.1f} on average)."
        ), per_seed
    why = [
        ("the v1 model had not converged" if not p["v1_model_solved_its_env"] else "both had converged") for p in wins
    ]
    seeds = ", ".join(f"{p['seed_index']} ({w})" for p, w in zip(wins, why, strict=False))
    return (
        f"The surprise holds for {len(wins)} of {len(per_seed)} training seeds (seed index {seeds}); "
        f"on average v0-trained {v0.mean():.1f} against v1-trained {v1.mean():.1f} on CartPole-v1."
    ), per_seed


def report(s: dict, returns: dict, run_dir: Path, table: str) -> None:
    """Draw every model's plays, write ``summary.json`` (``s``), print ``table`` (the test matrix), the
    comparisons and the verdict."""
    plot(returns, run_dir / "test_rewards.png")
    write_json(run_dir / "summary.json", s)
    print(table)
    for c in s["comparisons"]:
        print(
            f"on {c['tested_on']}: v0-trained minus v1-trained {c['paired_difference']:+.1f} "
            f"[{c['paired_ci_low']:+.1f}, {c['paired_ci_high']:+.1f}], P(v0 better) {c['prob_improvement']:.2f}, "
            f"Holm p {c['p_holm']:.2g}"
        )
    print(s["verdict"])
    print(f"wall time {s['wall_seconds']:.0f} s; run directory: {run_dir}")


def plot(returns: dict, path: Path) -> None:
    fig, axes = plt.subplots(2, 2, figsize=(10, 7), sharey=True)
    for ax, ((trained_on, tested_on), r) in zip(axes.flatten(), returns.items(), strict=False):
        for k, row in enumerate(r):
            ax.plot(row.numpy(), lw=0.8, label=f"seed {k}")
        ax.set_title(f"trained on {trained_on}, tested on {tested_on}")
        ax.set_xlabel("play")
        ax.axhline(time_limit(tested_on), color="gray", ls=":")
    axes[0, 0].set_ylabel("reward")
    axes[1, 0].set_ylabel("reward")
    axes[0, 0].legend(fontsize=7)
    save_figure(fig, path)
