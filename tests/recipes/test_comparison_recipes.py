import pytest

from pipeline.run.logger import read_events
from tests.conftest import read_json, run_recipe

NAMES = [
    "random",
    "angle",
    "angle_velocity",
    "full_state",
    "cart_velocity",
    "tuned",
    *[
        f"egreedy_{b}_{e}"
        for b in ("angle_velocity", "full_state", "cart_velocity")
        for e in (0.0, 0.05, 0.1, 0.2, 0.4)
    ],
    "decay_angle_velocity",
    "decay_full_state",
    "decay_cart_velocity",
]


def test_policy_comparison_and_tensorboard_readback(tmp_path):
    out = tmp_path / "pc"
    run_recipe("policy_comparison", "--episodes", "12", "--out", str(out))
    s = read_json(out / "summary.json")
    assert sorted(s["policies"]) == sorted(NAMES)
    for name, p in s["policies"].items():
        for key in ("mean", "std", "iqm", "ci_low", "ci_high", "success_rate", "returns"):
            assert key in p, (name, key)
        assert len(p["returns"]) == 12 and p["ci_low"] <= p["mean"] + 1e-4 <= p["ci_high"] + 2e-4
    for c in s["comparisons"]:
        for key in ("a", "b", "welch_p", "p_holm", "p_bonferroni", "cohens_d", "prob_improvement"):
            assert key in c
        assert c["p_holm"] <= c["p_bonferroni"] + 1e-12 and c["welch_p"] <= c["p_holm"] + 1e-12
    assert len(s["power"]) == len(NAMES) - 1
    assert s["policies"]["angle_velocity"]["mean"] > s["policies"]["random"]["mean"]
    # the TensorBoard events hold exactly the numbers of summary.json
    ev = read_events(out)
    for name, p in s["policies"].items():
        assert [v for _, v in ev["scalars"][f"eval/{name}/episode_return"]] == pytest.approx(p["returns"])
        assert ev["scalars"][f"eval/{name}/mean_return"][0][1] == pytest.approx(p["mean"], rel=1e-6)
        step, count, total = ev["histograms"][f"eval/{name}/return_distribution"][0]
        assert count == 12 and total == pytest.approx(sum(p["returns"]), rel=1e-5)
    assert any('"seed": 0' in t for texts in ev["texts"].values() for t in texts)
    for png in ("return_distributions.png", "return_vs_epsilon.png"):
        assert (out / png).read_bytes()[:4] == b"\x89PNG"


@pytest.mark.parametrize("env_id,threshold", [("MountainCar-v0", "-110"), ("Acrobot-v1", "-100")])
def test_other_envs(tmp_path, env_id, threshold):
    out = tmp_path / env_id
    proc = run_recipe("policy_comparison", "--env-id", env_id, "--episodes", "6", "--out", str(out))
    s = read_json(out / "summary.json")
    assert threshold in s["success"] and threshold in proc.stdout
    assert s["policies"]["velocity"]["mean"] > s["policies"]["random"]["mean"]


def test_epsilon_decay_and_sample_size(tmp_path):
    run_recipe("epsilon_decay", "--episodes", "40", "--out", str(tmp_path / "ed"))
    s = read_json(tmp_path / "ed" / "summary.json")
    assert set(s["schedules"]) == {"constant", "linear", "exponential"}
    assert s["schedules"]["exponential"]["mean_epsilon"] < s["schedules"]["constant"]["mean_epsilon"]
    assert (tmp_path / "ed" / "returns_and_epsilon.png").exists()
    run_recipe("sample_size", "--pilot", "20", "--out", str(tmp_path / "ss"))
    s = read_json(tmp_path / "ss" / "summary.json")
    assert s["episodes_needed"] >= 2 and s["pilot_n"] == [20, 20]
    powers = [p for _, p in s["power_curve"]]
    assert powers == sorted(powers) and (tmp_path / "ss" / "power_curve.png").exists()
    proc = run_recipe("sample_size", "--a", "nope", "--out", str(tmp_path / "x"), check=False)
    assert proc.returncode == 2 and "unknown policy 'nope'" in proc.stderr


def test_a_lecture_figure_is_judged_by_the_interval_of_the_mean_not_the_episode_spread():
    from pipeline.analysis.policy_comparison import LECTURE as lec
    from pipeline.analysis.policy_comparison import lecture_check as check

    def row(mean, ci, std, rate):
        return {"mean": mean, "ci_low": ci[0], "ci_high": ci[1], "std": std, "success_rate": rate}

    table = {name: row(m, (m - 5, m + 5), pm, s) for name, (m, pm, s) in lec.items()}
    # the case: epsilon 0.1 measured 473.6 [460.9, 484.2], lecture 430 +- 60, within the +- yet far outside
    table["egreedy_angle_velocity_0.1"] = row(473.6, (460.9, 484.2), 57.1, 0.74)
    out = check(table, 100)
    assert not out["egreedy_angle_velocity_0.1"]["reproduced"]
    assert out["egreedy_angle_velocity_0.1"]["mean_miss"] == pytest.approx(30.9)
    assert out["egreedy_angle_velocity_0.1"]["checks"] == {"mean": False, "spread": True, "success": True}
    assert out["random"]["reproduced"] and out["random"]["mean_miss"] == 0.0
    # a spread of 0 is not "+- 45", and a success rate far from the lecture's fails on its own
    table["angle_velocity"] = row(480, (470, 490), 0.0, 0.85)
    table["random"] = row(22, (20, 24), 18, 0.3)
    out = check(table, 100)
    assert out["angle_velocity"]["checks"] == {"mean": True, "spread": False, "success": True}
    assert out["random"]["checks"]["success"] is False


def test_the_lecture_presets_run_their_own_policies_under_the_lectures_tags(tmp_path):
    from pipeline.run.logger import read_events

    out = tmp_path / "exp04"
    run_recipe("policy_comparison", "--preset", "exp04", "--episodes", "6", "--tags", "lecture", "--out", str(out))
    s = read_json(out / "summary.json")
    assert list(s["policies"]) == [
        "random",
        "angle_velocity",
        "egreedy_angle_velocity_0.0",
        "egreedy_angle_velocity_0.1",
        "egreedy_angle_velocity_0.2",
        "egreedy_angle_velocity_0.4",
    ]
    events = read_events(out)
    assert {"EpisodeReturn/random", "MeanReturn/egreedy_angle_velocity_0.4"} <= set(events["scalars"])
    assert "ReturnDistribution/angle_velocity" in events["histograms"] and not any(
        t.startswith("eval/") for t in events["scalars"]
    )
    run_recipe("policy_comparison", "--preset", "exp06", "--episodes", "4", "--out", str(tmp_path / "exp06"))
    assert set(read_json(tmp_path / "exp06" / "summary.json")["policies"]) == {
        "random",
        "angle",
        "angle_velocity",
        "full_state",
        "tuned",
    }


def test_unknown_policies_and_a_preset_off_cartpole_are_one_line(tmp_path):
    for args, message in (
        (["--policies", "random", "nope"], "--policies nope: unknown for CartPole-v1"),
        (["--preset", "exp04", "--env-id", "Acrobot-v1"], "--preset exp04 is the lecture's CartPole"),
        (["--preset", "exp04", "--policies", "random", "angle"], "not both"),
    ):
        proc = run_recipe("policy_comparison", *args, "--out", str(tmp_path / "x"), check=False)
        assert proc.returncode == 2 and len(proc.stderr.strip().splitlines()) == 1 and message in proc.stderr
    assert not (tmp_path / "x").exists()
