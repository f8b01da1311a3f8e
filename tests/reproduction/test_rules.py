"""Every rule of pipeline.analysis.claims gives each of its verdicts on made-up numbers, from the entry alone."""

import json

import pytest

from pipeline.analysis.claims import (
    MIN_RUNS,
    claim,
    counts,
    headline,
    prediction_interval,
    tagged,
    verdict,
)
from pipeline.reproduction.page import markdown

FIVE = [9.0, 9.5, 10.0, 10.5, 11.0]


def test_predict_is_the_normal_prediction_interval_and_needs_five_runs():
    lo, hi = prediction_interval(FIVE)  # mean 10, s 0.79, t(0.975, 4) 2.776, sqrt(1.2)
    assert (lo, hi) == pytest.approx((10 - 2.7764 * 0.7906 * 1.0954, 10 + 2.7764 * 0.7906 * 1.0954), abs=1e-3)
    assert claim("a", "w", "t", 12.0, rule="predict", values=FIVE)["verdict"] == "reproduced"
    assert claim("a", "w", "t", 13.0, rule="predict", values=FIVE)["verdict"] == "not reproduced"
    few = claim("a", "w", "t", 10.0, rule="predict", values=FIVE[: MIN_RUNS - 1])
    assert few["verdict"] == "inconclusive" and few["n"] == MIN_RUNS - 1
    assert claim("a", "w", "t", 10.0, rule="predict", values=[])["verdict"] == "not testable"


def test_within_and_in_range():
    assert claim("b", "w", "t", 5.0, 5.1, "within", [4.0, 6.0], n=100)["verdict"] == "reproduced"
    assert claim("b", "w", "t", 7.0, 5.1, "within", [4.0, 6.0], n=100)["verdict"] == "not reproduced"
    assert claim("b", "w", "t", 5.0, 5.1, "within", [4.0, 6.0], n=3)["verdict"] == "inconclusive"
    r = {"document": [15, 30], "measured": 22.0, "n": 100}
    assert claim("c", "w", "t", rule="in_range", interval=[20, 24], **r)["verdict"] == "reproduced"
    assert claim("c", "w", "t", rule="in_range", interval=[31, 33], **r)["verdict"] == "not reproduced"
    assert claim("c", "w", "t", rule="in_range", interval=[28, 33], **r)["verdict"] == "inconclusive"


def test_bounds_judge_the_whole_interval():
    kw = {"measured": 1.0, "n": 10}
    assert claim("d", "w", "t", 0.5, rule="at_least", interval=[0.6, 0.9], **kw)["verdict"] == "reproduced"
    assert claim("d", "w", "t", 0.5, rule="at_least", interval=[0.1, 0.4], **kw)["verdict"] == "not reproduced"
    assert claim("d", "w", "t", 0.5, rule="at_least", interval=[0.4, 0.6], **kw)["verdict"] == "inconclusive"
    assert claim("d", "w", "t", 0.5, rule="at_most", interval=[0.1, 0.4], **kw)["verdict"] == "reproduced"
    assert claim("d", "w", "t", 0.5, rule="at_most", interval=[0.6, 0.9], **kw)["verdict"] == "not reproduced"
    assert claim("d", "w", "t", 2.0, rule="at_most", values=[1.0, 1.1, 0.9, 1.0, 1.2])["verdict"] == "reproduced"


def test_direction_is_a_test_at_005_from_values_or_an_interval():
    up = [1.0, 1.2, 0.9, 1.1, 1.3]
    assert claim("e", "w", "t", +1, rule="direction", values=up)["verdict"] == "reproduced"
    assert claim("e", "w", "t", -1, rule="direction", values=up)["verdict"] == "not reproduced"
    noise = [1.0, -1.2, 0.9, -1.1, 0.3]
    assert claim("e", "w", "t", +1, rule="direction", values=noise)["verdict"] == "inconclusive"
    assert claim("e", "w", "t", +1, rule="direction", values=up[:3])["verdict"] == "inconclusive"  # too few runs
    kw = {"measured": 1.0, "n": 100}
    assert claim("e", "w", "t", +1, rule="direction", interval=[0.2, 1.5], **kw)["verdict"] == "reproduced"
    assert claim("e", "w", "t", +1, rule="direction", interval=[-2.0, -0.1], **kw)["verdict"] == "not reproduced"
    assert claim("e", "w", "t", +1, rule="direction", interval=[-0.5, 1.5], **kw)["verdict"] == "inconclusive"


def test_trend_recomputes_spearman_and_its_p_value():
    x = [1, 2, 3, 4, 5, 6, 7, 8]
    rising = claim("f", "w", "t", +1, rule="trend", x=x, y=[1, 3, 2, 4, 6, 5, 7, 8])
    assert rising["verdict"] == "reproduced" and rising["measured"] > 0.9 and rising["p"] < 0.05
    assert verdict({**rising, "document": -1}) == "not reproduced"
    flat = {**rising, "y": [3, 1, 4, 1, 5, 9, 2, 6]}
    assert verdict(flat) == "inconclusive"  # rho 0.33, p 0.42: the sign alone does not pass
    assert verdict({**rising, "x": x[:4], "y": [1, 2, 3, 4]}) == "inconclusive"  # four configurations
    assert verdict({**rising, "x": [1] * 8}) == "inconclusive"  # one value of x: no correlation to take


def test_rules_without_a_statistical_verdict():
    assert claim("g", "w", "t", 4.095, 4.0951, "exact", [4.0945, 4.0955], n=1)["verdict"] == "reproduced"
    assert claim("g", "w", "t", 4.095, 4.2, "exact", [4.0945, 4.0955], n=1)["verdict"] == "not reproduced"
    assert claim("h", "w", "t", 0.01, 0.0, "check", [0.0, 0.01], n=1)["verdict"] == "check passed"
    assert claim("h", "w", "t", 0.01, 0.05, "check", [0.0, 0.01], n=1)["verdict"] == "check failed"
    assert claim("i", "w", "t", 37.9, 9.0, "not_comparable", why="smoothed")["verdict"] == "not comparable"
    assert claim("j", "w", "t", 1.0, 1.0, "by_construction", why="validator")["verdict"] == "by construction"
    assert claim("k", "w", "t", 3.0, None, "untestable", why="another machine")["verdict"] == "not testable"
    with pytest.raises(ValueError, match="rule must be one of"):
        verdict({"rule": "close enough"})


def test_only_full_budget_entries_count_and_the_rest_print_apart():
    full = [claim("a", "w", "t", 12.0, rule="predict", values=FIVE), claim("b", "w", "t", 1, None, "by_construction")]
    quick = tagged([claim("c", "w", "t", 13.0, rule="predict", values=FIVE)], "quick")
    c = counts(full + quick)
    assert c["reproduced"] == 1 and c["not reproduced"] == 0 and c["by construction"] == 1
    assert "2 claims at the document's budget" in headline(full + quick) and "1 provisional" in headline(full + quick)
    text = markdown(full + quick)
    main, provisional = text.split("### Provisional (quick budget): not counted")
    assert "| a |" in main and "| c |" not in main and "| c |" in provisional
    json.dumps(full + quick)
    with pytest.raises(ValueError, match="budget must be one of"):
        tagged(full, "half")


def test_the_level_is_005_a_p_between_005_and_010_is_not_enough():
    borderline = [1.0, 0.3, 1.1, -0.2, 0.9]  # t-test against 0: p 0.067
    entry = claim("g", "w", "t", +1, rule="direction", values=borderline)
    assert 0.05 < entry["p"] < 0.10 and entry["verdict"] == "inconclusive"
    trend = claim("h", "w", "t", +1, rule="trend", x=[1, 2, 3, 4, 5, 6, 7, 8], y=[1, 3, 2, 5, 4, 3, 8, 4])
    assert 0.05 < trend["p"] < 0.10 and trend["verdict"] == "inconclusive"  # rho 0.69, p 0.060


def test_a_prediction_interval_beyond_what_the_statistic_can_take_judges_nothing():
    """Five runs whose returns scatter so widely that the interval reaches below 0 (a CartPole return cannot) would
    "reproduce" nearly any number: with the statistic's support the entry is inconclusive instead, and says why; a
    number beyond even the clipped interval is still not reproduced."""
    from pipeline.analysis.claims import claim, verdict

    wide = [10.0, 480.0, 15.0, 470.0, 20.0]
    free = claim("r", "Fig", "a mean return", 120.0, rule="predict", values=wide)
    bounded = claim("r", "Fig", "a mean return", 120.0, rule="predict", values=wide, support=(0, 500))
    assert free["interval"][0] < 0 and free["verdict"] == "reproduced"
    assert bounded["verdict"] == "inconclusive" and "possible range" in bounded["why"]
    assert verdict(bounded) == "inconclusive"  # the entry alone decides it
    far = claim(
        "r", "Fig", "a mean return", 120.0, rule="predict", values=[500.0, 500.0, 400.0, 500.0, 480.0], support=(0, 500)
    )
    assert far["interval"][1] > 500 and far["verdict"] == "not reproduced"  # beyond even the clipped spread
    tight = claim("r", "Fig", "a mean return", 120.0, rule="predict", values=[110.0, 118.0, 121.0, 125.0, 131.0])
    assert claim("r", "Fig", "x", 120.0, rule="predict", values=tight["values"], support=(0, 500))["verdict"] == (
        "reproduced"
    )
