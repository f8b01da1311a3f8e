"""Studies on Ray (pipeline.run.parallel): the same numbers as one run at a time, and a killed study resumed
without rerunning its finished runs."""

from __future__ import annotations

import json

import pytest

from pipeline.run.errors import ConfigError
from pipeline.run.parallel import Job, finished, run_jobs
from tests.conftest import read_json, run_recipe

ECHO = "pipeline.run.parallel:echo"


def test_jobs_run_in_order_store_their_results_and_a_changed_spec_reruns(tmp_path):
    jobs = [Job(k, ECHO, {"x": i}) for i, k in enumerate("abc")]
    seen = []
    assert run_jobs(jobs, tmp_path, cpus=1, on_result=lambda j, r: seen.append(j.key)) == {
        "a": {"x": 0},
        "b": {"x": 1},
        "c": {"x": 2},
    }
    assert seen == ["a", "b", "c"] and finished(tmp_path, jobs[1]) == {"x": 1}
    seen.clear()
    changed = [jobs[0], Job("b", ECHO, {"x": 5}), jobs[2]]  # b's spec changed: only b runs again
    assert run_jobs(changed, tmp_path, cpus=1, on_result=lambda j, r: seen.append(j.key))["b"] == {"x": 5}
    assert seen == ["b"]
    with pytest.raises(ValueError, match="unique"):
        run_jobs([jobs[0], jobs[0]], tmp_path, cpus=1)


@pytest.mark.slow  # 23 s; the default run keeps run_jobs' resume (above) and the sweep's local Ray test
def test_reinforce_seeds_on_ray_equal_one_run_each_and_a_killed_study_resumes(tmp_path):
    small = ["--frames", "1500", "--eval-every", "1000", "--eval-episodes", "2", "--test-episodes", "3"]
    small += ["--batch-episodes", "4", "--baseline", "with", "--no-progress"]
    out = tmp_path / "study"
    run_recipe("reinforce_linear", *small, "--seeds", "2", "--seed", "7", "--cpus", "2", "--out", str(out))
    alone = tmp_path / "alone"
    run_recipe("reinforce_linear", *small, "--seeds", "1", "--seed", "8", "--out", str(alone))
    study = read_json(out / "summary.json")
    one = read_json(alone / "runs" / "with_baseline_seed8" / "summary.json")
    ray_run = read_json(out / "results" / "with_baseline_seed8.json")["result"]
    for key in ("frames", "episode_returns", "test", "test_best"):
        assert ray_run[key] == one[key], key
    untimed = [[{k: v for k, v in e.items() if k != "seconds"} for e in r["evaluations"]] for r in (ray_run, one)]
    assert untimed[0] == untimed[1]
    assert [r["seed"] for r in study["runs"]] == [7, 8]
    # a killed study: one run finished, the other's result missing; --resume runs only that one
    kept = out / "results" / "with_baseline_seed7.json"
    (out / "results" / "with_baseline_seed8.json").unlink()
    before = kept.stat().st_mtime_ns, (out / "jobs" / "with_baseline_seed7" / "summary.json").stat().st_mtime_ns
    proc = run_recipe("reinforce_linear", *small, "--seeds", "2", "--seed", "7", "--cpus", "1", "--resume", str(out))
    after = kept.stat().st_mtime_ns, (out / "jobs" / "with_baseline_seed7" / "summary.json").stat().st_mtime_ns
    assert after == before  # the finished run was not rerun
    assert json.loads((out / "results" / "with_baseline_seed8.json").read_text())["result"]["test"] == one["test"]
    assert "with baseline" in proc.stdout


def test_a_bad_cpu_count_or_resume_directory_is_one_line(tmp_path):
    proc = run_recipe("compare_algorithms", "--cpus", "0", "--out", str(tmp_path / "x"), check=False)
    assert proc.returncode == 2 and proc.stderr.strip() == "error: --cpus must be >= 1, got 0"
    proc = run_recipe("cross_eval", "--resume", str(tmp_path / "nothing"), check=False)
    assert proc.returncode == 2 and "--resume" in proc.stderr and not (tmp_path / "nothing").exists()
    with pytest.raises(ConfigError, match="^cpus must be >= 1, got -1"):
        from pipeline.run.parallel import StudyConfig, validate_study

        validate_study(StudyConfig(cpus=-1))


def test_a_resumed_study_is_the_stored_one_run_where_the_command_line_says(tmp_path):
    from pipeline.algos import reinforce
    from pipeline.run.parallel import resumed
    from pipeline.run.rundir import write_config

    stored = reinforce.Config(seeds=2, frames=1500, baseline="with", cpus=2, out=tmp_path)
    write_config(tmp_path, stored, stored.seed, "cpu")
    cut = resumed(reinforce.Config(resume=tmp_path), reinforce.RECIPE)  # the defaults beside --resume: ignored
    assert (cut.seeds, cut.frames, cut.baseline, cut.cpus, cut.out) == (2, 1500, "with", 2, tmp_path)
    here = resumed(reinforce.Config(resume=tmp_path, cpus=1, seeds=9), reinforce.RECIPE)
    assert (here.cpus, here.seeds) == (1, 2)  # where to run it from the command line, the study as it was
