"""The lecture's claims from the recipes' own summaries: verdicts that follow from their numbers."""

import copy

import pytest

from pipeline.analysis.claims import verdict
from pipeline.reproduction import lecture
from tests.conftest import read_json, run_recipe


@pytest.fixture(scope="module")
def summaries(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("lecture")
    out = {}
    for name, args in (
        ("check_setup", []),
        ("rl_basics", ["--episodes", "40"]),
        ("returns_discounting", []),
        ("policy_comparison", ["--episodes", "30"]),
    ):
        run_recipe(name, *args, "--out", str(tmp / name))
        out[name] = read_json(tmp / name / "summary.json")
    return out


def test_every_lecture_claim_has_a_verdict_its_rule_gives(summaries):
    s = summaries
    entries = [
        *lecture.setup_claims(s["check_setup"]),
        *lecture.returns_claims(s["returns_discounting"]),
        *lecture.random_policy_claims(s["rl_basics"]),
        *lecture.comparison_claims(s["policy_comparison"], s["policy_comparison"], seed=0),
    ]
    by_id = {e["id"]: e for e in entries}
    assert len(entries) >= 35 and all(verdict(e) == e["verdict"] for e in entries)
    assert by_id["exp03-0.9"]["verdict"] == "reproduced" and by_id["exp03-0.99"]["verdict"] == "reproduced"
    assert by_id["crit-repro"]["measured"] == 0.0 and by_id["crit-repro"]["verdict"] == "check passed"
    assert by_id["exp04-small-helps"]["verdict"] == "not testable"  # epsilon 0 at the cap: nothing to help
    assert by_id["crit-random"]["n"] == 30
    # the heuristic never fails on these starts: the lecture's 480 lies outside its interval, and the verdict says so
    assert by_id["bench-angle_velocity-mean"]["verdict"] == "not reproduced"
    moved = copy.deepcopy(by_id["bench-angle_velocity-mean"])
    moved["interval"] = [470.0, 500.0]
    assert verdict(moved) == "reproduced"


def test_a_second_run_that_differs_fails_the_reproducibility_criterion(summaries):
    comp = summaries["policy_comparison"]
    other = copy.deepcopy(comp)
    other["policies"]["random"]["mean"] *= 1.05
    entry = {e["id"]: e for e in lecture.comparison_claims(comp, other, seed=0)}["crit-repro"]
    assert entry["verdict"] == "check failed" and entry["measured"] == pytest.approx(0.05)


@pytest.mark.slow
def test_reproduce_lecture_smoke(tmp_path):
    out = tmp_path / "lecture"
    proc = run_recipe("reproduce", "lecture", "--smoke", "--out", str(out))
    entries = read_json(out / "claims.json")["entries"]
    assert {e["budget"] for e in entries} == {"smoke"}
    assert len(entries) >= 35 and all(verdict(e) == e["verdict"] for e in entries)
    assert "## Every claim" in (out / "report.md").read_text() and "claims at the document's budget" in proc.stdout
