import json

import pytest

from tests.conftest import read_json, run_recipe


def test_check_setup_passes(tmp_path):
    proc = run_recipe("check_setup", "--out", str(tmp_path / "cs"))
    assert proc.stdout.strip().endswith("ALL TESTS PASSED")
    assert "[FAIL]" not in proc.stdout
    summary = read_json(tmp_path / "cs" / "summary.json")
    assert summary["passed"] and len(summary["checks"]) >= 10
    config = read_json(tmp_path / "cs" / "config.json")
    assert config["seed"] == 0 and config["versions"]["torchrl"] == "0.15.0"


def test_rl_basics(tmp_path):
    out = tmp_path / "rb"
    run_recipe("rl_basics", "--episodes", "30", "--seed", "3", "--out", str(out))
    s = read_json(out / "summary.json")
    for key in ("mean_return", "std_return", "mean_length", "terminated_fraction", "truncated_fraction"):
        assert key in s
    assert 8 < s["mean_return"] < 45 and s["terminated_fraction"] == 1.0
    assert abs(s["mean_return"] - sum(s["returns"]) / 30) < 1e-4
    episodes = json.loads((out / "episodes.json").read_text())
    assert len(episodes) == 30 and episodes[0]["return"] == s["returns"][0]
    assert (out / "returns_hist.png").read_bytes()[:4] == b"\x89PNG"
    from pipeline.run.logger import read_events

    ev = read_events(out)
    assert [v for _, v in ev["scalars"]["eval/random/episode_return"]] == s["returns"]
    # same seed, same numbers
    run_recipe("rl_basics", "--episodes", "30", "--seed", "3", "--out", str(tmp_path / "again"))
    assert read_json(tmp_path / "again" / "summary.json")["returns"] == s["returns"]
    # another seed, other numbers
    run_recipe("rl_basics", "--episodes", "30", "--seed", "4", "--out", str(tmp_path / "other"))
    assert read_json(tmp_path / "other" / "summary.json")["returns"] != s["returns"]


def test_returns_discounting(tmp_path):
    out = tmp_path / "rd"
    run_recipe("returns_discounting", "--episodes", "5", "--out", str(out))
    s = read_json(out / "summary.json")
    g0 = s["g0_by_gamma"]
    assert set(g0) == {"0.0", "0.5", "0.9", "0.95", "0.99", "1.0"}
    assert g0["0.0"] == 1.0 and g0["1.0"] == s["mean_length"]
    values = [g0[k] for k in ("0.0", "0.5", "0.9", "0.95", "0.99", "1.0")]
    assert values == sorted(values)
    assert abs(s["lecture_five_ones"]["0.9"] - 4.095) < 1e-3
    assert (out / "returns_by_gamma.png").exists()


def test_a_refused_run_keeps_the_earlier_results(tmp_path, capsys):
    from pipeline.run.cli import run_cli
    from tests.conftest import load_recipe as recipe

    config, main = recipe("rl_basics")
    out = tmp_path / "keep"
    run_cli(config, main, ["--episodes", "3", "--out", str(out)])
    before = {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()}
    capsys.readouterr()
    with pytest.raises(SystemExit, match="^2$") as exc:
        run_cli(config, main, ["--episodes", "3", "--out", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert exc.value.code == 2 and len(err) == 1 and "already holds a run" in err[0]
    assert {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()} == before


def test_tune_heuristic_tiny(tmp_path):
    out = tmp_path / "t"
    run_recipe(
        "tune_heuristic",
        "--generations",
        "2",
        "--population",
        "4",
        "--elite",
        "2",
        "--episodes",
        "5",
        "--out",
        str(out),
    )
    s = read_json(out / "summary.json")
    assert len(s["weights"]) == 4 and s["weights"][2] == 1.0 and len(s["history"]) == 2
    proc = run_recipe("tune_heuristic", "--seed-base", "5", "--out", str(tmp_path / "bad"), check=False)
    assert proc.returncode == 2 and "disjoint" in proc.stderr


@pytest.mark.slow
def test_check_setup_with_the_experiments_runs_exp02_to_exp08_and_checks_them(tmp_path):
    proc = run_recipe("check_setup", "--experiments", "--out", str(tmp_path / "cs"), in_process=False)
    lines = [line for line in proc.stdout.splitlines() if line.startswith("[PASS]") or line.startswith("[FAIL]")]
    assert len(lines) == 15 and all(line.startswith("[PASS]") for line in lines)
    assert proc.stdout.strip().endswith("ALL TESTS PASSED")
    assert (tmp_path / "cs" / "experiments" / "policy_comparison_exp04" / "summary.json").exists()
