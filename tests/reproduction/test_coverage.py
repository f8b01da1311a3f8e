"""Every number of both documents is in a judged entry or in the reasoned list of numbers that are not claims."""

import json

import pytest

from pipeline.analysis.claims import verdict
from pipeline.reproduction.coursework import ROWS, coursework_claims
from pipeline.reproduction.coursework.covers import COVERS as COURSEWORK
from pipeline.reproduction.coverage import Cover, numbers, problems, source
from pipeline.reproduction.facts import fact_measurements
from pipeline.reproduction.lecture import fact_claims
from pipeline.reproduction.lecture.covers import COVERS as LECTURE
from tests.conftest import ROOT

SEEDS = ROOT.parent / "shared" / "seeds"
COMMITTED = ROOT / "docs" / "reproduction"


def committed_ids(document: str) -> set[str]:
    return {e["id"] for e in json.loads((COMMITTED / f"{document}.claims.json").read_text())["entries"]}


@pytest.mark.parametrize(
    "document, seed", [("lecture", "000_661a1180ca9a967f.txt"), ("coursework", "001_16d2dcf78ba1fdd8.txt")]
)
def test_the_committed_sources_are_the_documents(document, seed):
    if not (SEEDS / seed).exists():
        pytest.skip("the specification's documents are not beside this checkout")
    assert source(document) == (SEEDS / seed).read_text(encoding="utf-8")


def test_every_number_of_the_lecture_is_judged_or_not_a_claim():
    ids = committed_ids("lecture")
    assert problems(source("lecture"), LECTURE, ids) == []
    assert len(ids) >= 53 and len(numbers(source("lecture"))) > 200


def test_every_number_of_the_coursework_report_is_judged_or_not_a_claim():
    ids = {row.id for row in ROWS}
    assert problems(source("coursework"), COURSEWORK, ids) == []
    assert len(ids) >= 130
    committed = COMMITTED / "coursework.claims.json"
    if committed.exists():  # the committed run judged exactly these rows
        assert committed_ids("coursework") == ids


def test_numbers_are_read_as_a_reader_would():
    text = r"gets $22\pm18$ (exp01, CartPole-v1) at 50000,10000 or 1,500 steps, eps 1e-08 and 0.5*theta"
    assert [n.text for n in numbers(text)] == ["22", "18", "50000", "10000", "1,500", "1e-08", "0.5"]


def test_the_coverage_check_finds_what_is_missing():
    text = "Random gets 22 on average.\nTruncated at 500 steps.\n"
    covers = [Cover("Random gets 22", ids=("random",)), Cover("at 600", reason="a setting")]
    found = problems(text, covers, {"random", "orphan"})
    assert any("500 is in no cover" in p for p in found)
    assert any("quote not in the document: 'at 600'" in p for p in found)
    assert any("entry 'orphan' is named by no cover" in p for p in found)
    assert problems(text, [*covers[:1], Cover(r"at \d+ steps", reason="a setting", pattern=True)], {"random"}) == []
    assert any("no entry 'gone'" in p for p in problems(text, [Cover("Random gets 22", ids=("gone",))], set()))
    assert any("not both" in p for p in problems(text, [Cover("22", ids=("x",), reason="y")], {"x"}))


def test_the_documents_own_numbers_against_gymnasium_and_our_modules():
    lecture = {e["id"]: e for e in fact_claims(fact_measurements("lecture"))}
    for e in lecture.values():
        assert e["verdict"] == verdict(e)
    assert lecture["env-angle"]["verdict"] == lecture["env-v0-limit"]["verdict"] == "reproduced"
    assert lecture["overview-minutes"]["verdict"] == "check passed"  # 5 + 8 + 8 + 10 + 5 + 8 + 8 + 8 + 10
    # the lecture's formula gives the greedy action 1 - eps + eps/2 = 0.95, not its text's 90%
    assert lecture["eps-share-0.1"]["verdict"] == "not reproduced"
    assert 0.945 < lecture["eps-share-0.1"]["measured"] < 0.955
    course = {e["id"]: e for e in coursework_claims(fact_measurements("coursework"))}
    assert course["T3-env-angle"]["verdict"] == "not reproduced" and course["T3-env-angle"]["measured"] == 12.0
    assert course["T3-env-force"]["verdict"] == course["T3-env-terminations"]["verdict"] == "not reproduced"
    assert course["T3-env-threshold"]["verdict"] == course["T4-env-limit"]["verdict"] == "reproduced"
    assert course["T2-third"]["verdict"] == "check failed" and course["T3-8000"]["verdict"] == "check passed"
    assert course["T1-size500-fast"]["verdict"] == "check passed"
    assert course["T3-range"]["verdict"] == "not testable"  # no run measured it here


def test_the_play_counts_come_from_each_seeds_plays():
    from pipeline.reproduction.coursework import a2c_measurements

    plays = [[200.0] * 5 + [150.0] * 95, [200.0] * 2 + [120.0] * 98]
    per_seed = [{"min": 0, "max": 0, "std": 0, "mean": 0, "returns": r} for r in plays]
    cross = {"matrix": [{"trained_on": "CartPole-v0", "tested_on": "CartPole-v0", "per_seed": per_seed}]}
    m = a2c_measurements(cross=cross)
    assert m["fig9/2/at_limit"]["values"] == [5, 2]
    assert m["fig9/2/in_100_200"]["values"] == [1.0, 1.0]
    assert m["fig9/2/above_300"]["values"] == [0, 0]
