"""The coursework report's claims: each verdict follows from its entry's numbers, and flips when they do."""

import json
import os
import uuid

import pytest

from pipeline.algos import tabular_td
from pipeline.analysis.claims import counts, verdict
from pipeline.reproduction import coursework
from pipeline.reproduction.page import render
from tests.conftest import processes_with_token, read_json, run_recipe


def _maze_runs(steps_scale=1.0, seeds=5):
    """Summaries as the maze recipe writes them: ``seeds`` seeds of each preset, every size, spread 0.9x-1.1x."""
    runs = {}
    for preset, figures in tabular_td.REPORT_FIGURES.items():
        runs[preset] = []
        for k in range(seeds):
            f = 0.9 + 0.2 * k / max(seeds - 1, 1)
            runs[preset].append(
                [
                    {
                        "size": s,
                        "avg_steps_per_episode": steps * steps_scale * f,
                        "avg_reward_per_episode": reward * f,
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


def _judged(measurements, budget="full"):
    return {e["id"]: e for e in coursework.coursework_claims(measurements, budget)}


def test_the_maze_claims_follow_their_numbers():
    by_id = _judged(coursework.maze_measurements(_maze_runs()))
    # five seeds straddle every number of Fig 2.1 and 2.2: each inside the prediction interval
    assert by_id["Fig 2.1-40-steps"]["verdict"] == "reproduced" and by_id["Fig 2.1-40-steps"]["document"] == 113.7745
    assert by_id["Fig 2.1-40-steps"]["n"] == 5 and by_id["Fig 2.2-40-reward"]["verdict"] == "reproduced"
    assert by_id["Fig 2.1-15-time"]["verdict"] == "not testable"
    assert by_id["T1-solvable"]["verdict"] == "by construction"
    shifted = _judged(coursework.maze_measurements(_maze_runs(steps_scale=2.0)))
    assert shifted["Fig 2.1-40-steps"]["verdict"] == "not reproduced"
    few = _judged(coursework.maze_measurements(_maze_runs(seeds=3)))
    assert few["Fig 2.1-40-steps"]["verdict"] == "inconclusive"  # three seeds: no verdict either way
    for e in by_id.values():  # every stored verdict is the one its rule gives
        assert verdict(e) == e["verdict"]
        json.dumps(e)


def test_the_fig22_claims_use_every_seed():
    runs = _maze_runs()
    for k, seed_runs in enumerate(runs["fig2.2"]):  # only the last seed explodes
        for r in seed_runs:
            r["avg_steps_per_episode"] *= 100.0 if k == 4 else 1.0
    m = coursework.maze_measurements(runs)
    assert len(m["maze/explodes"]["values"]) == 5 and len(m["maze/negative"]["values"]) == 5
    by_id = _judged(m)
    assert by_id["T2-fig2.2-explodes"]["n"] == 5 and by_id["T2-fig2.2-explodes"]["verdict"] != "reproduced"


def _cross(shift=1.0, seeds=5):
    matrix = [
        {
            "trained_on": a,
            "tested_on": b,
            "per_seed": [
                {"min": lo + k - 2, "max": hi, "std": sd * (0.8 + 0.1 * k), "mean": mean * shift * (0.9 + 0.05 * k)}
                for k in range(seeds)
            ],
        }
        for (a, b), (_, lo, hi, sd, mean) in coursework.FIG9.items()
    ]
    return {"matrix": matrix}


def test_fig9_claims_and_the_surprise_flip_with_the_measurement():
    by_id = _judged(coursework.a2c_measurements(cross=_cross()))
    assert by_id["Fig9-1-std"]["document"] == 75.21 and by_id["Fig9-1-std"]["verdict"] == "reproduced"
    assert by_id["Fig9-4-max"]["verdict"] == "reproduced"  # 500 on every seed: a point interval that holds 500
    # Fig 9's v0-trained mean on v1 is 271 against 120: the paired differences are all positive
    assert by_id["T4-v0-beats-v1"]["verdict"] == "reproduced" and by_id["T4-v0-beats-v1"]["n"] == 5
    assert _judged(coursework.a2c_measurements(cross=_cross(shift=2.0)))["Fig9-1-mean"]["verdict"] == "not reproduced"
    one = _judged(coursework.a2c_measurements(cross=_cross(seeds=1)))
    assert one["Fig9-1-mean"]["verdict"] == "inconclusive" and one["T4-v0-beats-v1"]["verdict"] == "inconclusive"


def _run(**metrics):
    base = {"mean_reward": 150.0, "min_reward": 9.0, "max_reward": 500.0, "reward_variance": 2500.0}
    return {**base, "mean_overall_loss": 1.0, "wall_time": 1.0, "test": {"mean": 100.0}, **metrics}


def test_fig5_rows_the_optimisers_and_the_grid_trends():
    fig5 = {k: [_run(mean_reward=row["mean_reward"] + d) for d in (-20, -10, 0, 10, 20)] for k, row in
            enumerate(coursework.FIG5, 1)}  # fmt: skip
    adam = [_run(reward_variance=3000.0 + k, test={"mean": 150.0 + k}) for k in range(5)]
    rmsprop = [_run(reward_variance=1000.0 - k, test={"mean": 150.0 + k + 3 * (-1) ** k}) for k in range(5)]
    table = [
        {"num_envs": e, "lr": lr, "hidden": 128, "episodes": 100_000, "mean_reward": e * 10 + lr * 1e3,
         "max_reward": 100 + e, "reward_variance": 1000.0 / e + lr, "mean_overall_loss": e / 10}
        for e in (6, 12, 24) for lr in (0.001, 0.002, 0.003)
    ]  # fmt: skip
    by_id = _judged(coursework.a2c_measurements(fig5=fig5, adam=adam, rmsprop=rmsprop, table=table))
    assert by_id["Fig5-1-mean_reward"]["verdict"] == "reproduced" and by_id["Fig5-1-mean_reward"]["n"] == 5
    assert by_id["Fig5-1-min_reward"]["verdict"] == "not comparable"  # the report's are of smoothed returns
    assert by_id["T3-rmsprop-variance"]["verdict"] == "reproduced"
    assert by_id["T3-rmsprop-test"]["verdict"] == "inconclusive"  # differences -3, 3, -3, 3, -3
    assert by_id["T3-envs-mean"]["verdict"] == "reproduced" and by_id["T3-envs-mean"]["n"] == 9
    assert by_id["T3-lr-variance"]["verdict"] == "inconclusive"  # rho 0.26 over 9 configurations
    assert by_id["T3-hidden-loss"]["verdict"] == "not comparable"
    quick = coursework.coursework_claims(coursework.a2c_measurements(fig5=fig5), "quick")
    assert {e["budget"] for e in quick} == {"quick"} and counts(quick)["reproduced"] == 0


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
    payload = read_json(out / "claims.json")
    entries = payload["entries"]
    assert len(entries) >= 90 and all(verdict(e) == e["verdict"] for e in entries)
    assert {"id", "where", "claim", "document", "measured", "interval", "n", "budget", "verdict"} <= set(entries[0])
    assert {e["budget"] for e in entries} == {"smoke"} and counts(entries)["reproduced"] == 0
    text = (out / "report.md").read_text()
    assert text == render(payload) and "### Provisional (smoke budget): not counted" in text
    assert "## Every claim" in text and "75.21)" in text and "python recipes/a2c_sweep.py" in text
    assert processes_with_token(token) == set(), "Ray processes left behind"
    assert os.path.exists(out / "cross" / "summary.json")
