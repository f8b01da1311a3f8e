from tests.conftest import read_json, run_recipe


def test_cross_eval_short(tmp_path):
    out = tmp_path / "ce"
    run_recipe("cross_eval", "--seeds", "1", "--frames", "3000", "--plays", "10", "--cpus", "1", "--out", str(out))
    s = read_json(out / "summary.json")
    combos = {(m["trained_on"], m["tested_on"]) for m in s["matrix"]}
    assert combos == {(a, b) for a in ("CartPole-v0", "CartPole-v1") for b in ("CartPole-v0", "CartPole-v1")}
    for m in s["matrix"]:
        for key in ("min", "max", "var", "mean", "ci_low", "ci_high", "seeds"):
            assert key in m
        assert len(m["seeds"]) == 1 and m["min"] <= m["mean"] <= m["max"]
        if m["tested_on"] == "CartPole-v0":
            assert m["max"] <= 200
    # the verdict follows from the per-seed comparison it reports
    wins = sum(p["v0_wins"] for p in s["per_seed"])
    assert ("does not hold" in s["verdict"]) == (wins == 0)
    assert (f"holds for {wins} of 1" in s["verdict"]) == (wins > 0)
    assert len(s["comparisons"]) == 2 and all("p_holm" in c for c in s["comparisons"])
    assert (out / "test_rewards.png").exists()
    # the same models, loaded instead of trained, give the same matrix
    runs = s["runs"]
    out2 = tmp_path / "ce2"
    run_recipe(
        "cross_eval",
        "--plays",
        "10",
        "--v0-runs",
        *runs["CartPole-v0"],
        "--v1-runs",
        *runs["CartPole-v1"],
        "--out",
        str(out2),
    )
    assert read_json(out2 / "summary.json")["matrix"] == s["matrix"]
