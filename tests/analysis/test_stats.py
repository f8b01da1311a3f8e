import math

import numpy as np
import pytest
from scipy import stats as sps

from pipeline.analysis.stats import (
    adjust,
    cohens_d,
    compare,
    episodes_needed,
    episodes_needed_from_pilot,
    hedges_g,
    iqm,
    power_of,
    summarize,
)

A = [12.0, 15.0, 11.0, 18.0, 14.0, 16.0, 13.0, 17.0]
B = [10.0, 11.0, 9.0, 14.0, 12.0, 10.0, 13.0, 11.0]


def test_welch_and_mann_whitney_match_scipy():
    out = compare(A, B)
    t, p = sps.ttest_ind(A, B, equal_var=False)
    assert out["welch_t"] == pytest.approx(t) and out["welch_p"] == pytest.approx(p)
    assert out["mannwhitney_p"] == pytest.approx(sps.mannwhitneyu(A, B, alternative="two-sided").pvalue)


def test_cohens_d_by_hand():
    # means 14.5 and 11.25; sample variances 6.0 and 2.7857...; pooled sd = sqrt((7*6 + 7*2.7857)/14)
    pooled = math.sqrt((7 * np.var(A, ddof=1) + 7 * np.var(B, ddof=1)) / 14)
    d, sd = cohens_d(A, B)
    assert sd == pytest.approx(pooled) and d == pytest.approx((14.5 - 11.25) / pooled)
    assert hedges_g(A, B) == pytest.approx(d * (1 - 3 / (4 * 16 - 9)))


def test_paired_difference_and_probability_of_improvement():
    out = compare(A, B)
    assert out["paired_difference"] == pytest.approx(3.25, abs=1e-5)
    wins = sum(a > b for a, b in zip(A, B, strict=True)) + 0.5 * sum(a == b for a, b in zip(A, B, strict=False))
    assert out["prob_improvement"] == pytest.approx(wins / 8)
    assert out["paired_ci_low"] <= 3.25 <= out["paired_ci_high"]


def _coverage_and_width(confidence: float, trials: int = 200, n: int = 200) -> tuple[float, float]:
    rng = np.random.default_rng(0)
    hits, widths = 0, []
    for k in range(trials):
        x = rng.normal(5.0, 2.0, size=n)
        s = summarize(x, seed=k, resamples=1000, confidence=confidence)
        hits += s["ci_low"] <= 5.0 <= s["ci_high"]
        widths.append(s["ci_high"] - s["ci_low"])
    return hits / trials, float(np.mean(widths))


def test_bootstrap_interval_covers_the_true_mean_at_about_nominal_rate_and_normal_width():
    """95%: coverage within 4 binomial sd (1.5% at 200 trials) and the mean width within 4% of the normal
    theory's 2 z sigma / sqrt(n) (a 90% interval is 16% narrower, a 99% one 31% wider); 50%: coverage about
    half, and the width scales by z(0.75) / z(0.975)."""
    rate, width = _coverage_and_width(0.95)
    theory = 2 * sps.norm.ppf(0.975) * 2.0 / math.sqrt(200)
    assert 0.89 <= rate <= 0.99, rate  # the percentile bootstrap runs slightly narrow
    assert width == pytest.approx(theory, rel=0.04), (width, theory)
    rate_50, width_50 = _coverage_and_width(0.5, trials=100)
    assert 0.33 <= rate_50 <= 0.67, rate_50  # binomial sd 5% at 100 trials
    assert width_50 == pytest.approx(width * sps.norm.ppf(0.75) / sps.norm.ppf(0.975), rel=0.06)


def test_summary_fields_and_iqm():
    x = [1.0, 2.0, 3.0, 4.0, 100.0, 5.0, 6.0, 7.0]
    s = summarize(x, success_at=6.0)
    assert s["iqm"] == pytest.approx(np.mean(sorted(x)[2:6])) == iqm(x)
    assert s["success_rate"] == pytest.approx(3 / 8) and s["median"] == 4.0
    assert s["min"] == 1.0 and s["max"] == 100.0 and s["iqm_ci_low"] <= s["iqm"] <= s["iqm_ci_high"]
    assert summarize(x, seed=3) == summarize(x, seed=3)


def test_degenerate_data():
    same = compare([500.0] * 20, [500.0] * 20)
    assert same["welch_p"] == 1.0 and same["cohens_d"] == 0.0 and same["prob_improvement"] == 0.5
    diff = compare([500.0] * 20, [400.0] * 20)
    assert diff["welch_p"] == 0.0 and diff["cohens_d"] == math.inf
    one = summarize([42.0])
    assert one["std"] == 0.0 and one["ci_low"] == one["ci_high"] == 42.0
    with pytest.raises(ValueError, match="1 non-finite"):
        summarize([1.0, float("nan"), 3.0])
    with pytest.raises(ValueError, match="at least 2 episodes"):
        compare([1.0], [2.0, 3.0])
    with pytest.raises(ValueError, match="empty"):
        summarize([])
    assert episodes_needed(0.0) is None and episodes_needed(math.inf) == 2


def test_multiple_comparisons():
    p = [0.01, 0.04, 0.03, 0.005]
    assert adjust(p, "bonferroni") == pytest.approx([0.04, 0.16, 0.12, 0.02])
    # Holm: sorted 0.005*4, 0.01*3, 0.03*2, 0.04*1, made monotone
    assert adjust(p, "holm") == pytest.approx([0.03, 0.06, 0.06, 0.02])
    with pytest.raises(ValueError, match="holm"):
        adjust(p, "fdr")


def test_power_analysis_matches_the_textbook_and_the_noncentral_t():
    assert episodes_needed(0.5, 0.05, 0.8) == 64  # the classic table value for d = 0.5
    assert episodes_needed(0.8) == 26 and episodes_needed(0.2) == 394
    n, d = 64, 0.5
    df, nc = 2 * n - 2, d * math.sqrt(n / 2)
    crit = sps.t.ppf(0.975, df)
    manual = 1 - sps.nct.cdf(crit, df, nc) + sps.nct.cdf(-crit, df, nc)
    assert power_of(n, d) == pytest.approx(manual, abs=1e-6)
    pilot = episodes_needed_from_pilot(A, B)
    assert pilot["episodes_needed"] == episodes_needed(pilot["pilot_d"])
