"""What a tabular run reports: the pictures and text of the maze, the printed tables beside the coursework
report's (the exact cost of exploration: ``exploration.py``)."""

from __future__ import annotations

from pathlib import Path

import torch

from pipeline.algos.tabular_td.config import Config
from pipeline.algos.tabular_td.presets import REPORT_FIGURE_NAMES, REPORT_FIGURES
from pipeline.algos.tabular_td.task import Task
from pipeline.analysis.video import maze_frames, write_gif
from pipeline.envs.maze.layout import save_layout
from pipeline.envs.maze.render import draw_maze
from pipeline.envs.maze.table import render_text
from pipeline.run.config import config_dict
from pipeline.run.rundir import save_figure, save_torch, write_text
from pipeline.tabular.scoring import JUDGE_STEPS_MIN, JUDGE_STEPS_PER_FEWEST, Optimum, greedy_path

MAX_FRAMES = 600  # of a maze's video


def save_outputs(cfg: Config, task: Task, opt: Optimum, qmodule, greedy: torch.Tensor, out: Path) -> None:
    save_torch(out / "q_table.pt", qmodule.module.tables.detach())
    size, starts = task.size, task.mdp.starts
    if task.layout is None or size is None:
        return
    save_layout(task.layout, out / "layout.txt")
    cap = min(4 * size * size, int(5 * opt.optimal_expected_steps) + 50)  # the picture's episode, bounded
    path = greedy_path(task.mdp, greedy, cap, seed=cfg.seed + 1)
    write_text(out / "maze.txt", render_path(task.layout, path) + "\n")
    if cfg.video:
        every = -(-len(path) // MAX_FRAMES)  # a long episode shown every k-th cell: at most MAX_FRAMES frames
        write_gif(maze_frames(task.layout, path[::every], cell=max(1, 300 // size)), out / "video.gif", fps=20)
    values = qmodule.module.values.max(-1).values
    save_figure(
        draw_maze(task.layout, values=values, policy=greedy, entrances=starts, title=f"learned (size {size})"),
        out / "learned_policy.png",
    )
    save_figure(
        draw_maze(
            task.layout,
            values=opt.V_star,
            policy=opt.fewest_policy,
            entrances=starts,
            title=f"optimum: V* and fewest-steps policy (size {size})",
        ),
        out / "optimal_policy.png",
    )
    save_figure(
        draw_maze(task.layout, path=path, title=f"a greedy episode ({len(path) - 1} steps)"), out / "greedy_path.png"
    )


def render_path(layout: torch.Tensor, path: list[int]) -> str:
    """The maze as text with the episode's cells as ``*``, its start ``I`` and its end ``A``."""
    return render_text(layout.numpy(), ((path[1:-1], "*"), (path[:1], "I"), (path[-1:], "A")))


def why_gamma(r: dict, gamma: float) -> str:
    """One sentence, with the numbers, on whether the discount heads for the exit."""
    if r["size"] is None:
        return ""
    worth = r["size"] ** 2 * gamma ** r["optimal_expected_steps"]
    vg = r["vstar_greedy_expected_steps"]
    if vg is not None and vg <= 1.01 * r["optimal_expected_steps"]:
        return (
            f"size {r['size']}: at gamma {gamma} V*'s own greedy policy is the fewest-steps path "
            f"({vg:,.1f} expected steps), so learning V* solves the maze."
        )
    return (
        f"size {r['size']}: at gamma {gamma} the exit's {r['size'] ** 2:,} points, {r['optimal_expected_steps']:.0f} "
        f"expected steps away, are worth {r['size'] ** 2:,} x {gamma}^{r['optimal_expected_steps']:.0f} = "
        f"{worth:.1e} at the entrance, so V* barely points at the exit: its own greedy policy needs "
        f"{'inf' if vg is None else f'{vg:,.0f}'} expected steps against {r['optimal_expected_steps']:.1f} "
        f"for the fewest-steps policy and reaches the exit within the cap with probability "
        f"{r['optimal_success']:.1%} (the solve preset's gamma 1 is the shortest path)."
    )


def steps_text(x) -> str:
    return "inf" if x is None else f"{x:,.1f}"


def why_steps(r: dict, preset: str) -> str:
    """One sentence, with the exact numbers, on what the exploration costs per episode, beside the report's."""
    x = r["exploration"]
    fin, mean, rnd = x["fewest_at_final_epsilon"], x["fewest_at_mean_epsilon"], x["random"]
    theirs = REPORT_FIGURES[preset].get(r["size"])
    said = (
        f"; the report's {REPORT_FIGURE_NAMES[preset]}: {theirs[0]:,.1f} steps and {theirs[1]:,.1f} reward per episode"
        if theirs
        else ""
    )
    reward = "" if rnd["reward"] is None else f", reward {rnd['reward']:,.0f}"
    return (
        f"size {r['size']}: epsilon ends at {x['final_epsilon']:.2f} ({x['mean_epsilon']:.2f} "
        f"on average over the {r['episodes']:,} episodes); with no cap the epsilon-greedy episodes of the "
        f"fewest-steps policy take {steps_text(fin['steps'])} expected steps at {x['final_epsilon']:.2f} and "
        f"{steps_text(mean['steps'])} at {x['mean_epsilon']:.2f} (the policy itself "
        f"{r['optimal_expected_steps']:,.1f}), our learned table's {steps_text(x['learned_at_final_epsilon']['steps'])}"
        f" at {x['final_epsilon']:.2f}, the uniform random walk's {steps_text(rnd['steps'])}{reward}; within "
        f"our cap of {r['episode_cap']:,} steps the random walk reaches the exit with probability "
        f"{rnd['capped_success']:.1%} in {rnd['capped_steps']:,.0f} expected steps{said}."
    )


def objective_of(gamma: float, r: dict) -> str:
    """What the objective at ``gamma`` is for task ``r``: the shortest path, or not (and by how much)."""
    if gamma == 1.0:
        return "shortest path (undiscounted)"
    vg = r["vstar_greedy_expected_steps"]
    if vg is not None and vg <= 1.01 * r["optimal_expected_steps"]:
        return f"discounted {gamma}: its optimum is the shortest path here"
    return (
        f"discounted {gamma}: not the shortest path (V*'s own greedy policy needs "
        f"{steps_text(vg)} expected steps against {r['optimal_expected_steps']:,.1f})"
    )


def judge_of(gamma: float, runs: list[dict]) -> list[dict]:
    """The judge's lead, per task: success within the cap and expected steps against the fewest possible,
    then the value gap at the objective's own discount."""
    return [
        {
            "task": r["size"] or r["env_id"],
            "success": r["greedy_success_rate"],
            "steps_ratio": r["steps_ratio"],
            "expected_steps": r["greedy_expected_steps"],
            "fewest_steps": r["optimal_expected_steps"],
            "gamma": gamma,
            "value_gap": r["value_gap"],
            "normalised_gap": r["normalised_gap"],
            "objective": objective_of(gamma, r),
            "bounds": r.get("bounds"),
        }
        for r in runs
    ]


def bounds_text(r: dict) -> str:
    """Where the judge stopped before every episode of the greedy policy had ended: the exact intervals."""
    b = r["bounds"]
    (s0, s1), (e0, e1) = b["success"], b["expected_steps"]
    return (
        f"{r['size'] or r['env_id']}: after {b['judged_steps']:,} steps of the greedy policy's chain {b['alive']:.1%} "
        f"of its episodes were still going (the judge's limit, max({JUDGE_STEPS_MIN:,}, {JUDGE_STEPS_PER_FEWEST} x "
        "fewest)): success within the cap of "
        f"{r['episode_cap']:,} steps is in [{s0:.1%}, {s1:.1%}], expected steps in [{e0:,.1f}, {e1:,.1f}]; the >= "
        "figures are the lower ends"
    )


def ratio_text(x, unit: str = "x") -> str:
    return "-" if x is None else f"{x:.3f}{unit}"


def report(summary: dict) -> str:
    """The printed table: the greedy policy's success and steps against the fewest first, then the value gap
    and the training figures."""
    c = summary["config"]
    lines = [
        f"preset {c['preset']}: {summary['runs'][0]['learner']}; alpha {c['alpha']}, gamma {c['gamma']}, "
        f"epsilon decay {c['eps_decay']} per episode, {c['num_envs']} envs",
        f"{'task':>14} {'success':>8} {'steps ratio':>11} {'E[steps]':>9} {'fewest':>8} | {'value gap':>9} "
        f"{'norm gap':>8} | {'episodes':>8} {'avg steps':>10} {'train s':>8} {'compile s':>9}",
    ]
    for r in summary["runs"]:
        at_least = ">=" if r.get("bounds") else ""  # the judge stopped before every episode ended: lower bounds
        lines.append(
            f"{r['size'] or r['env_id']:>14} {at_least + format(r['greedy_success_rate'], '.1%'):>8} "
            f"{at_least + ratio_text(r['steps_ratio']):>11} "
            f"{at_least + steps_text(r['greedy_expected_steps']):>9} {r['optimal_expected_steps']:>8.1f} | "
            f"{steps_text(r['value_gap']):>9} {ratio_text(r['normalised_gap'], ''):>8} | {r['episodes']:>8} "
            f"{r['avg_steps_per_episode']:>10.1f} {r['train_seconds']:>8.1f} {r['compile_seconds']:>9.1f}"
        )
    lines.append(
        "success, E[steps]: exact, for the greedy policy within the episode cap; steps ratio: E[steps] over "
        "fewest, the fewest expected steps any policy needs; value gap: V* - V of the greedy policy from the "
        f"start at the objective's gamma {c['gamma']} (norm gap: over V* - V of the uniform random walk)"
    )
    lines += [bounds_text(r) for r in summary["runs"] if r.get("bounds")]
    notes = {j["objective"] for j in summary.get("judge", []) if "not the shortest path" in j["objective"]}
    if notes:
        lines.append(
            f"note: at gamma {c['gamma']} the objective is not the shortest path on "
            f"{sum('not the shortest path' in j['objective'] for j in summary['judge'])} of the tasks, so a small "
            "value gap does not mean few steps (why below)"
        )
    if c["preset"] in REPORT_FIGURES:
        lines += report_beside(summary)
    lines += summary["why_gamma"] + summary.get("why_steps", [])
    lines.append(f"run directory: {summary['run_dir']}")
    return "\n".join(lines)


def report_beside(summary: dict) -> list[str]:
    """The coursework report's columns (its Fig 2.1 or 2.2) beside ours and the exact judge's, per size."""
    c = summary["config"]
    theirs = REPORT_FIGURES[c["preset"]]
    lines = [
        f"the coursework report's {REPORT_FIGURE_NAMES[c['preset']]} (one agent, no episode cap) beside ours "
        f"({c['num_envs']} agent{'s sharing' if c['num_envs'] > 1 else ' with'} one table, episodes capped at "
        f"{c['max_steps_factor']} x size^2 steps) "
        f"and the exact judge's (our greedy policy)",
        f"{'size':>5} {'episodes':>8} | {'avg steps per episode':>21} | {'avg reward per episode':>23} | "
        f"{'training time s':>15} | {'hit the cap':>20} | {'success':>8} {'E[steps]':>9} {'fewest':>8}",
        f"{'':>14} | {'report':>10} {'ours':>10} | {'report':>11} {'ours':>11} | {'report':>7} {'ours':>7} | "
        f"{'ours (cap)':>20} |",
    ]
    for r in summary["runs"]:
        t = theirs.get(r["size"])
        rs, rr, rt = (f"{t[0]:,.1f}", f"{t[1]:,.1f}", f"{t[2]:,.1f}") if t else ("-", "-", "-")
        lines.append(
            f"{r['size']:>5} {r['episodes']:>8} | {rs:>10} {r['avg_steps_per_episode']:>10,.1f} | "
            f"{rr:>11} {r['avg_reward_per_episode']:>11,.1f} | {rt:>7} {r['train_seconds']:>7.1f} | "
            f"{capped_text(r):>20} | {r['greedy_success_rate']:>8.1%} "
            f"{steps_text(r['greedy_expected_steps']):>9} {r['optimal_expected_steps']:>8.1f}"
        )
    capped = sum(r["capped_episodes"] for r in summary["runs"])
    lines.append(
        f"hit the cap: {capped:,} of our {sum(r['episodes'] for r in summary['runs']):,} training episodes "
        f"were cut at the cap, so where that count is not 0 the cap bounds our average steps and reward "
        f"(--max-steps-factor lifts it); success, E[steps]: exact, for the greedy policy within the cap; "
        f"fewest: the fewest expected steps any policy needs"
    )
    return lines


def capped_text(r: dict) -> str:
    return f"{r['capped_episodes']:,} of {r['episodes']:,} ({r['episode_cap']:,})"


def summarize(cfg: Config, runs: list[dict]) -> dict:
    summary = {
        "judge": judge_of(cfg.gamma, runs),
        "config": config_dict(cfg),
        "runs": runs,
        "why_gamma": [s for s in (why_gamma(r, cfg.gamma) for r in runs) if s],
    }
    if cfg.preset in REPORT_FIGURES:
        summary["why_steps"] = [why_steps(r, cfg.preset) for r in runs if "exploration" in r]
    return summary
