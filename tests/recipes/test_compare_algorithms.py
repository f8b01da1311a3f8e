import numpy as np
import pytest

from pipeline.analysis import aggregate
from pipeline.run.logger import read_events
from tests.conftest import read_json, run_recipe

# the default run compares two learners and the heuristic (one pair); the slow run the default four (three pairs,
# Holm over them: stats.adjust itself is tested by hand in tests/analysis/test_stats.py)
SHORT = ("a2c", "reinforce", "heuristic")
FULL = ("a2c", "reinforce", "reinforce_baseline", "heuristic")


@pytest.mark.parametrize("algorithms", [SHORT, pytest.param(FULL, marks=pytest.mark.slow)], ids=["short", "full"])
def test_quick_comparison_writes_curves_intervals_pairs_and_profiles(tmp_path, algorithms):
    out = tmp_path / "cmp"
    proc = run_recipe(
        "compare_algorithms",
        *(["--algorithms", *algorithms] if algorithms != FULL else []),  # FULL: the recipe's default list
        "--seeds",
        "2",
        "--frames",
        "2000",
        "--eval-every",
        "1000",
        "--eval-episodes",
        "2",
        "--test-episodes",
        "5",
        "--cpus",
        "1",  # one after another (tests/run/test_studies.py runs a study on Ray)
        "--out",
        str(out),
    )
    s = read_json(out / "summary.json")
    algorithms = list(algorithms)
    assert list(s["scores"]) == algorithms and all(len(v) == 2 for v in s["scores"].values())
    assert s["heuristic"] == "angle_velocity" and s["scores"]["heuristic"] == [500.0] * 2
    for a in algorithms:
        f = s["final"][a]
        assert f["ci_low"] <= f["iqm"] <= f["ci_high"] and f["runs"] == 2
        assert len(s["curves"][a]["estimate"]) == len(s["curves"]["frames"]) == 2
        prof, x = s["profiles"][a], np.asarray(s["scores"][a])
        # the profile is the fraction of runs at tau or above
        for tau, frac in zip(prof["tau"], prof["fraction"], strict=True):
            assert frac == pytest.approx((x >= tau).mean())
    # tests between the learners only (the heuristic is one measurement), Holm over those pairs
    learners = algorithms[:-1]
    pairs = [(a, b) for i, a in enumerate(learners) for b in learners[i + 1 :]]
    assert [(p["a"], p["b"]) for p in s["pairs"]] == pairs
    ranked = sorted(p["welch_p"] for p in s["pairs"])
    smallest = min(s["pairs"], key=lambda p: p["welch_p"])
    assert smallest["p_holm"] == pytest.approx(min(1.0, len(pairs) * ranked[0]))
    assert set(s["versus_heuristic"]) == set(learners)
    assert "P(a > b)" in proc.stdout and "IQM" in proc.stdout
    tags = read_events(out)["scalars"]
    assert [v for _, v in tags["eval/a2c/iqm_return"]] == pytest.approx(s["curves"]["a2c"]["estimate"])
    for png in ("sample_efficiency.png", "final_iqm.png", "performance_profiles.png"):
        assert (out / png).read_bytes()[:4] == b"\x89PNG"
    for k in range(2):  # every learner run has its own TensorBoard run, and its result stored for --resume
        assert (out / "runs" / f"reinforce_seed{k}" / "tb").is_dir() and (out / "runs" / f"a2c_seed{k}" / "tb").is_dir()
        assert read_json(out / "results" / f"a2c_seed{k}.json")["result"]["test"]["mean"] == s["scores"]["a2c"][k]


def test_probability_of_improvement_and_profiles_by_hand():
    x, y = [3.0, 4.0, 5.0], [1.0, 4.0, 2.0]
    # pairs x > y: 3>1,3>2, 4>1,4>2, tie 4=4, 5>1,5>4,5>2 -> (7 + 0.5) / 9
    p = aggregate.probability_of_improvement(x, y)
    assert p["estimate"] == pytest.approx(7.5 / 9) and p["ci_low"] <= p["estimate"] <= p["ci_high"]
    assert aggregate.probability_of_improvement(y, x)["estimate"] == pytest.approx(1.5 / 9)
    prof = aggregate.performance_profile([1.0, 2.0, 3.0, 4.0], [0.0, 2.0, 4.0, 5.0])
    assert prof["fraction"] == [1.0, 0.75, 0.25, 0.0]
    assert all(lo <= f <= hi for lo, f, hi in zip(prof["ci_low"], prof["fraction"], prof["ci_high"], strict=True))
    iq = aggregate.iqm_interval([0.0, 10.0, 10.0, 10.0, 10.0, 10.0, 10.0, 100.0])
    assert iq["iqm"] == pytest.approx(10.0)
    with pytest.raises(ValueError, match="non-finite"):
        aggregate.iqm_interval([1.0, np.nan])


def test_dqn_and_double_dqn_are_jobs_of_the_dqn_recipe_under_the_same_protocol(tmp_path):
    import sys

    from tests.conftest import load_recipe

    load_recipe("compare_algorithms")
    compare = sys.modules["_recipe_compare_algorithms"]
    cfg = compare.Config(algorithms=("a2c", "dqn", "double_dqn"), seeds=2, frames=3000, eval_every=1000)
    compare.validate(cfg)
    jobs = {a: compare.train_job(cfg, a, 5, tmp_path / a) for a in ("a2c", "dqn", "double_dqn")}
    assert jobs["dqn"].kwargs["recipe"] == jobs["double_dqn"].kwargs["recipe"] == "dqn_cartpole"
    argv = {a: jobs[a].kwargs["argv"] for a in jobs}
    assert "--double" in argv["double_dqn"] and "--no-double" in argv["dqn"]
    for a in jobs:  # one protocol: the budget, the cadence, no early stop, the seed
        flags = dict(zip(argv[a][::2], argv[a][1::2], strict=False))
        assert argv[a][argv[a].index("--frames") + 1] == "3000" and argv[a][argv[a].index("--seed") + 1] == "5"
        assert argv[a][argv[a].index("--eval-every") + 1] == "1000"
        assert argv[a][argv[a].index("--early-stop") + 1] == "0", flags
