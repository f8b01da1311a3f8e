"""The coursework report's claims: each verdict follows from its entry's numbers, and flips when they do."""

import copy
import json
import os
import uuid

import pytest

from pipeline.algos import tabular
from pipeline.analysis.claims import claim, counts, markdown, verdict
from pipeline.reproduction import coursework
from tests.conftest import processes_with_token, read_json, run_recipe


def test_each_rule_can_fail_and_flips_with_its_number():
    within = claim("a", "Fig", "x", 10.0, 9.0, "within", [8.0, 9.5], why="range")
    assert within["verdict"] == "not reproduced" and verdict({**within, "interval": [8.0, 10.0]}) == "reproduced"
    sign = claim("b", "Fig", "x", +1, -0.3, "sign")
    assert sign["verdict"] == "not reproduced" and verdict({**sign, "measured": 0.3}) == "reproduced"
    assert claim("c", "Fig", "x", 1.1, 1.05, "at_most")["verdict"] == "reproduced"
    assert claim("d", "Fig", "x", 0.999, 0.5, "at_least")["verdict"] == "not reproduced"
    assert claim("e", "Fig", "x", 3.0, None, "untestable", why="another machine")["verdict"] == "not testable"
    assert claim("f", "Fig", "x", +1, None, "sign")["verdict"] == "not testable"  # nothing measured
    with pytest.raises(ValueError, match="rule must be one of"):
        verdict({**sign, "rule": "close enough"})


def _maze_runs(steps_scale=1.0):
    """Summaries as the maze recipe writes them: two seeds of each preset, every size."""
    runs = {}
    for preset, figures in tabular.REPORT_FIGURES.items():
        runs[preset] = []
        for k in range(2):
            runs[preset].append(
                [
                    {
                        "size": s,
                        "avg_steps_per_episode": steps * steps_scale * (0.9 + 0.2 * k),
                        "avg_reward_per_episode": reward * (0.9 + 0.2 * k),
                        "train_seconds": 1.0,
                        "capped_episodes": 0,
                        "episode_cap": 10 * s * s,
                        "greedy_expected_steps": 2.0 * s,
                        "optimal_expected_steps": 2.0 * s,
                        "optimal_success": 1.0,
                    }
                    for s, (steps, reward, _) in figures.items()
                ]
            )
    return runs


def test_the_maze_claims_follow_their_numbers():
    entries = coursework.maze_claims(_maze_runs(), tabular.REPORT_FIGURES)
    by_id = {e["id"]: e for e in entries}
    # our seeds straddle every number of Fig 2.1 and 2.2 (0.9x and 1.1x): all of them inside the range
    assert by_id["Fig 2.1-40-steps"]["verdict"] == "reproduced" and by_id["Fig 2.1-40-steps"]["document"] == 113.7745
    assert by_id["Fig 2.2-40-reward"]["verdict"] == "reproduced"
    assert by_id["Fig 2.1-15-time"]["verdict"] == "not testable"
    shifted = coursework.maze_claims(_maze_runs(steps_scale=2.0), tabular.REPORT_FIGURES)
    assert {e["id"]: e for e in shifted}["Fig 2.1-40-steps"]["verdict"] == "not reproduced"
    assert len(entries) >= 24 + 3
    for e in entries:  # every stored verdict is the one its rule gives
        assert verdict(e) == e["verdict"]
        json.dumps(e)


def test_fig9_claims_and_the_surprise_flip_with_the_measurement():
    matrix = [
        {
            "trained_on": a,
            "tested_on": b,
            "per_seed": [
                {"min": lo - 1, "max": hi + 1, "std": sd * 0.8, "mean": mean * 0.9},
                {"min": lo + 1, "max": hi - 1, "std": sd * 1.2, "mean": mean * 1.1},
            ],
        }
        for (a, b), (_, lo, hi, sd, mean) in coursework.FIG9.items()
    ]
    comparisons = [
        {"tested_on": "CartPole-v1", "paired_ci_low": 12.0},
        {"tested_on": "CartPole-v0", "paired_ci_low": -3.0},
    ]
    entries = coursework.cross_claims({"matrix": matrix, "comparisons": comparisons}, coursework.FIG9)
    by_id = {e["id"]: e for e in entries}
    assert by_id["Fig9-1-std"]["document"] == 75.21 and by_id["Fig9-1-std"]["verdict"] == "reproduced"
    assert (
        by_id["T4-v0-beats-v1"]["verdict"] == "reproduced" and by_id["T4-v1-under-on-v0"]["verdict"] == "not reproduced"
    )
    flipped = copy.deepcopy(by_id["Fig9-1-mean"])
    flipped["interval"] = [200.0, 300.0]
    assert verdict(flipped) == "not reproduced"
    assert "| Fig9-1-std |" in markdown(entries) and counts(entries)["reproduced"] >= 16


def test_the_grid_claims_read_the_sweeps_table():
    table = [
        {
            "num_envs": e,
            "lr": lr,
            "hidden": 128,
            "episodes": 100_000,
            "mean_reward": e * lr * 1e4,
            "max_reward": 100 + e,
            "reward_variance": 1000.0 / e,
            "mean_overall_loss": e / 10,
            "min_reward": 9.0,
            "wall_time": 1.0,
        }
        for e in (12, 24)
        for lr in (0.001, 0.002, 0.003)
    ]
    entries = {e["id"]: e for e in coursework.sweep_claims(table, at_report_budget=True)}
    assert entries["T3-envs-mean"]["verdict"] == "reproduced" and entries["T3-variance-loss"]["verdict"] == "reproduced"
    assert entries["Fig5-1-mean_reward"]["measured"] == pytest.approx(24 * 0.003 * 1e4)
    assert entries["T3-hidden-max"]["verdict"] == "not testable"  # one width: no correlation to take
    quick = {e["id"]: e for e in coursework.sweep_claims(table, at_report_budget=False)}
    assert quick["Fig5-1-mean_reward"]["verdict"] == "not testable"


@pytest.mark.slow
def test_reproduce_coursework_smoke_writes_claims_that_follow_from_its_numbers(tmp_path):
    token = uuid.uuid4().hex
    out = tmp_path / "repro"
    run_recipe(
        "reproduce",
        "coursework",
        "--smoke",
        "--seeds",
        "1",
        "--out",
        str(out),
        env_extra={"PIPELINE_TEST_TOKEN": token},
        timeout=900,
    )
    entries = read_json(out / "claims.json")
    assert len(entries) >= 60 and all(verdict(e) == e["verdict"] for e in entries)
    assert {"id", "where", "claim", "document", "measured", "interval", "verdict", "why"} <= set(entries[0])
    text = (out / "report.md").read_text()
    assert "## Every claim" in text and "75.21)" in text and "python recipes/a2c_sweep.py" in text
    assert processes_with_token(token) == set(), "Ray processes left behind"
    assert os.path.exists(out / "cross" / "summary.json")
