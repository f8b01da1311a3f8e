"""The coursework report's A2C claims (the sweep, the optimisers, the cross-test), judged on the runs'
summaries."""

from __future__ import annotations

import statistics

from scipy.stats import spearmanr

from pipeline.analysis.claims import claim
from pipeline.reproduction.coursework.figures import FIG5, within_seed_range


def _rank_corr(rows: list[dict], x: str, y: str) -> float | None:
    xs, ys = [r[x] for r in rows], [r[y] for r in rows]
    if len(set(xs)) < 2 or len(set(ys)) < 2:
        return None
    return float(spearmanr(xs, ys).statistic)


def sweep_claims(table: list[dict], at_report_budget: bool) -> list[dict]:
    """Fig 5's rows against the same configurations of our sweep (``table``: its per-configuration entries, means
    over seeds), then the text's claims about the grid as rank correlations over its configurations."""
    out = []
    for k, row in enumerate(FIG5, 1):
        key = {h: row[h] for h in ("num_envs", "episodes", "lr", "hidden")}
        ours = [e for e in table if all(e[h] == v for h, v in key.items())]
        label = f"{row['num_envs']} envs, lr {row['lr']}, 128 wide, 100,000"
        for metric, ours_metric in (
            ("mean_reward", "mean_reward"),
            ("min_reward", "min_reward"),
            ("max_reward", "max_reward"),
            ("reward_std", "reward_variance"),
            ("mean_overall_loss", "mean_overall_loss"),
        ):
            text = f"{metric.replace('_', ' ')} of training ({label})"
            if not ours or not at_report_budget:
                why = "the grid ran at reduced budgets (--quick): not this row's 100,000 vector steps"
                out.append(claim(f"Fig5-{k}-{metric}", "Task 3, Fig 5", text, row[metric], None, "untestable", why=why))
                continue
            value = ours[0][ours_metric] ** 0.5 if metric == "reward_std" else ours[0][ours_metric]
            why = {
                "reward_std": "ours: the standard deviation of all training episode returns",
                "min_reward": "ours: of raw episode returns; the report's are of smoothed ones (37.9 is no return)",
                "max_reward": "ours: of raw episode returns; the report's of smoothed ones",
                "mean_overall_loss": "A2CLoss's terms; the report's loss scale is its own code's",
            }.get(metric, "")
            out.append(within_seed_range(f"Fig5-{k}-{metric}", "Task 3, Fig 5", text, row[metric], [value], why=why))
        out.append(
            claim(
                f"Fig5-{k}-wall_time",
                "Task 3, Fig 5",
                f"wall time s ({label})",
                row["wall_time"],
                ours[0]["wall_time"] if ours and at_report_budget else None,
                "untestable",
                why="a wall time of another machine",
            )
        )
    grid_claims = [
        ("T3-envs-mean", "more environments: sizeable increases in mean reward", "num_envs", "mean_reward", +1),
        ("T3-envs-max", "more environments: sizeable increases in max reward", "num_envs", "max_reward", +1),
        ("T3-lr-max", "a higher learning rate: a higher max reward", "lr", "max_reward", +1),
        ("T3-lr-variance", "a higher learning rate: an increase in reward variance", "lr", "reward_variance", +1),
        ("T3-hidden-max", "a larger hidden layer: the highest max reward", "hidden", "max_reward", +1),
        ("T3-hidden-loss", "a larger hidden layer: the lowest mean overall loss", "hidden", "mean_overall_loss", -1),
        ("T3-budget-variance", "more episodes: a lower reward variance", "episodes", "reward_variance", -1),
        (
            "T3-variance-loss",
            "reward variance decreases as mean overall loss increases",
            "mean_overall_loss",
            "reward_variance",
            -1,
        ),
        ("T3-max-mean", "max and mean reward are positively correlated", "max_reward", "mean_reward", +1),
    ]
    for id, text, x, y, sign in grid_claims:
        out.append(
            claim(
                id,
                "Task 3",
                text,
                sign,
                _rank_corr(table, x, y),
                "sign",
                why=f"the sign of Spearman's rank correlation of {x} and {y} over the {len(table)} "
                "configurations of our grid (means over seeds)",
            )
        )
    return out


def optimizer_claims(adam: list[dict], rmsprop: list[dict]) -> list[dict]:
    """ "RMSProp clearly stabilised the reward variance ... but the max reward also remained very low": the report's
    A2C with Adam and with RMSprop on the same seeds (run summaries)."""
    var = statistics.mean(a["reward_variance"] - r["reward_variance"] for a, r in zip(adam, rmsprop, strict=False))
    top = statistics.mean(a["max_reward"] - r["max_reward"] for a, r in zip(adam, rmsprop, strict=False))
    test = statistics.mean(a["test"]["mean"] - r["test"]["mean"] for a, r in zip(adam, rmsprop, strict=False))
    n = f"{len(adam)} seeds"
    return [
        claim(
            "T3-rmsprop-variance",
            "Task 3",
            "RMSProp clearly stabilised the reward variance (against Adam)",
            +1,
            var,
            "sign",
            why=f"Adam's training reward variance minus RMSprop's, mean over {n}, must be positive",
        ),
        claim(
            "T3-rmsprop-max",
            "Task 3",
            "with RMSProp the max reward remained very low",
            +1,
            top,
            "sign",
            why=f"Adam's max training reward minus RMSprop's, mean over {n}, must be positive",
        ),
        claim(
            "T3-rmsprop-test",
            "Task 3",
            "with RMSProp performance was unsatisfying",
            +1,
            test,
            "sign",
            why=f"Adam's 100-play test mean minus RMSprop's, mean over {n}, must be positive",
        ),
    ]


def cross_claims(cross: dict, fig9: dict) -> list[dict]:
    """Fig 9 (Task 4, and its row 1: Task 3's best model in 100 plays) against the cross-test's per-seed models,
    and the surprise of its text."""
    out = []
    for m in cross["matrix"]:
        ref, lo, hi, sd, mean = fig9[(m["trained_on"], m["tested_on"])]
        where = "Task 3 (100 plays), Fig 9 row 1" if ref == 1 else f"Task 4, Fig 9 row {ref}"
        label = f"A2C-{m['trained_on'][-2:]} on {m['tested_on']}"
        for stat, doc in (("min", lo), ("max", hi), ("std", sd), ("mean", mean)):
            name = "reward variance (a standard deviation)" if stat == "std" else f"{stat} reward"
            out.append(
                within_seed_range(
                    f"Fig9-{ref}-{stat}", where, f"{name}, {label}", doc, [p[stat] for p in m["per_seed"]]
                )
            )
    comp = {c["tested_on"]: c for c in cross["comparisons"]}
    for env_id, id, text in (
        ("CartPole-v1", "T4-v0-beats-v1", "A2C-v0 significantly surpassed A2C-v1 on CartPole-v1"),
        ("CartPole-v0", "T4-v1-under-on-v0", "A2C-v1 on CartPole-v0 clearly underperformed A2C-v0"),
    ):
        c = comp[env_id]
        out.append(
            claim(
                id,
                "Task 4",
                text,
                +1,
                c["paired_ci_low"],
                "sign",
                why=f"the lower end of the 95% interval of the paired difference v0-trained minus "
                f"v1-trained on {env_id} (over seeds) must be positive",
            )
        )
    return out


def variance_growth_claim(evaluations: list[dict]) -> dict:
    """ "A pattern of reward variance markedly increasing as episodes were accumulated" (Task 4's opening): the spread
    of the greedy evaluations over the second half of training against the first half, for the best model's run."""
    half = len(evaluations) // 2
    if half < 2:
        return claim(
            "T4-variance-grows",
            "Task 4",
            "reward variance markedly increases as episodes accumulate",
            +1,
            None,
            "untestable",
            why="fewer than 4 evaluations in the run",
        )
    first = statistics.pvariance([e["mean"] for e in evaluations[:half]])
    second = statistics.pvariance([e["mean"] for e in evaluations[half:]])
    return claim(
        "T4-variance-grows",
        "Task 4",
        "reward variance markedly increases as episodes accumulate",
        +1,
        second - first,
        "sign",
        why="the variance of the greedy evaluations in the second half of the "
        "chosen v1 model's training minus the first half's must be positive",
    )
