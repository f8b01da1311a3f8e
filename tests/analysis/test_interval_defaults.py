"""Every interval reported as "95%" is one at 0.95 by default: each function called without a level against the
percentile bootstrap computed here at 0.95 from the same draws, and shown apart from the one at 0.99."""

import numpy as np
import pytest
import torch
from scipy import stats as sps

from pipeline.analysis import aggregate
from pipeline.analysis.evaluation import plays_summary
from pipeline.analysis.stats import compare, summarize
from pipeline.reproduction.lecture.figures import _std_ci

# skewed, distinct, fixed: 95% and 99% percentile bounds lie far apart
X = [float((7 * k * k) % 23 + k) for k in range(20)]
Y = [float((5 * k * k + 3) % 19 + k) + 0.25 * (k % 3) for k in range(20)]
SEED = 3


def mean(v: np.ndarray) -> np.ndarray:
    return v.mean(-1)


def iqm(v: np.ndarray) -> np.ndarray:
    n = v.shape[-1]
    return np.sort(v, -1)[..., n // 4 : n - n // 4].mean(-1)


def percentile_interval(values, statistic, level: float, resamples: int, seed: int = SEED) -> np.ndarray:
    """``[low, high]``: the ``(1 -+ level) / 2`` quantiles of the statistic over resamples with replacement, the
    resample indices drawn as ``torchrl.collectors.bootstrap_estimate`` draws them (one seeded ``randint``)."""
    v = np.asarray(values, dtype=np.float64)
    idx = torch.randint(v.shape[-1], (resamples, v.shape[-1]), generator=torch.Generator().manual_seed(seed))
    tail = (1 - level) / 2
    return np.quantile(statistic(v[..., idx.numpy()]), [tail, 1 - tail], axis=-1)


def scipy_interval(samples, statistic, level: float, **kw) -> list[float]:
    res = sps.bootstrap(samples, statistic, confidence_level=level, method="percentile", vectorized=True, **kw)
    return [float(res.confidence_interval.low), float(res.confidence_interval.high)]


def check(got, values, statistic, resamples):
    """``got`` is the 0.95 interval, and plainly not the 0.99 one."""
    at_95 = percentile_interval(values, statistic, 0.95, resamples)
    at_99 = percentile_interval(values, statistic, 0.99, resamples)
    assert np.asarray(got, dtype=np.float64) == pytest.approx(at_95, rel=1e-5)
    assert np.abs(at_99 - at_95).min() > 0.1


def test_summaries_of_returns_default_to_95_percent():
    s = summarize(X, seed=SEED)  # 2,000 resamples
    check([s["ci_low"], s["ci_high"]], X, mean, 2000)
    check([s["mean_ci_low"], s["mean_ci_high"]], X, mean, 2000)
    check([s["iqm_ci_low"], s["iqm_ci_high"]], X, iqm, 2000)
    p = plays_summary(torch.tensor(X), None, seed=SEED)  # the "100 plays" table's 95% CI, 1,000 resamples
    check([p["ci_low"], p["ci_high"]], X, mean, 1000)


def test_paired_difference_defaults_to_95_percent():
    c = compare(X, Y, seed=SEED)
    check([c["paired_ci_low"], c["paired_ci_high"]], np.subtract(X, Y), mean, 1000)


def test_across_seeds_intervals_default_to_95_percent():
    r = aggregate.iqm_interval(X, seed=SEED)
    check([r["ci_low"], r["ci_high"]], X, iqm, 2000)
    curves = np.stack([X, Y, np.add(X, Y)], axis=1)  # [20 runs, 3 points]
    c = aggregate.curve_intervals(curves, seed=SEED)
    at_95 = percentile_interval(curves.T, iqm, 0.95, 2000)
    assert np.array([c["ci_low"], c["ci_high"]]) == pytest.approx(at_95, rel=1e-5)
    assert np.abs(percentile_interval(curves.T, iqm, 0.99, 2000) - at_95).min() > 0.1


def test_scipy_bootstraps_default_to_95_percent():
    def p_improve(a, b, axis=-1):
        diff = a[..., :, None] - b[..., None, :]
        return ((diff > 0) + 0.5 * (diff == 0)).mean(axis=(-2, -1))

    pi = aggregate.probability_of_improvement(X, Y, seed=SEED)
    kw = dict(paired=False, n_resamples=2000)
    at_95 = scipy_interval((np.array(X), np.array(Y)), p_improve, 0.95, rng=np.random.default_rng(SEED), **kw)
    at_99 = scipy_interval((np.array(X), np.array(Y)), p_improve, 0.99, rng=np.random.default_rng(SEED), **kw)
    assert [pi["ci_low"], pi["ci_high"]] == pytest.approx(at_95, rel=1e-9)
    assert min(abs(a - b) for a, b in zip(at_95, at_99, strict=True)) > 0.01

    tau = 26.0  # 10 of 20 runs at least 26
    prof = aggregate.performance_profile(X, [tau], seed=SEED)

    def frac(x, axis=-1):
        return (x >= tau).mean(axis=axis)

    at_95 = scipy_interval((np.array(X),), frac, 0.95, n_resamples=2000, rng=np.random.default_rng(SEED))
    at_99 = scipy_interval((np.array(X),), frac, 0.99, n_resamples=2000, rng=np.random.default_rng(SEED))
    assert [prof["ci_low"][0], prof["ci_high"][0]] == pytest.approx(at_95, rel=1e-9)
    assert min(abs(a - b) for a, b in zip(at_95, at_99, strict=True)) > 0.01

    # the lecture claims' "95% bootstrap interval of the standard deviation"
    def std(x, axis=-1):
        return x.std(axis, ddof=1)

    at_95 = scipy_interval((X,), std, 0.95, n_resamples=2000, random_state=SEED)
    at_99 = scipy_interval((X,), std, 0.99, n_resamples=2000, random_state=SEED)
    assert _std_ci(X, SEED) == pytest.approx(at_95, rel=1e-9)
    assert min(abs(a - b) for a, b in zip(at_95, at_99, strict=True)) > 0.1
