"""Comparing learning algorithms across training seeds, as the RL evaluation literature asks
(Agarwal et al. 2021, "Deep RL at the edge of the statistical precipice", the rliable library).

One task, so rliable's stratified bootstrap is the plain bootstrap over runs. Intervals come from
well-kept code: ``torchrl.collectors.bootstrap_estimate`` (IQM and mean, batched over evaluation points)
and ``scipy.stats.bootstrap`` (the two-sample probability of improvement, performance profiles);
tests from :func:`pipeline.analysis.stats.compare` and Holm from :func:`pipeline.analysis.stats.adjust`.
"""

from __future__ import annotations

import numpy as np
import torch
from scipy import stats as sps
from torchrl.collectors import bootstrap_estimate

from pipeline.analysis.stats import _as_tensor, adjust, compare

RESAMPLES = 2000


def iqm_interval(scores, seed: int = 0, confidence: float = 0.95) -> dict:
    """IQM of per-run scores with its percentile bootstrap interval over runs."""
    x = _as_tensor(scores, "scores").float()
    est = bootstrap_estimate(
        x,
        statistic="iqm",
        confidence=confidence,
        num_resamples=RESAMPLES,
        generator=torch.Generator().manual_seed(seed),
    )
    return {
        "iqm": est["estimate"].item(),
        "ci_low": est["ci_low"].item(),
        "ci_high": est["ci_high"].item(),
        "runs": x.numel(),
    }


def curve_intervals(curves, seed: int = 0, statistic: str = "iqm") -> dict:
    """Sample-efficiency curves: ``curves[run, point]`` reduced over runs at every point (IQM by default)
    with 95% bootstrap bands."""
    y = torch.as_tensor(curves, dtype=torch.float32)
    if y.ndim != 2 or y.shape[0] < 1 or not torch.isfinite(y).all():
        raise ValueError(f"curves must be a finite [runs, points] array, got shape {tuple(y.shape)}")
    est = bootstrap_estimate(
        y, dim=0, statistic=statistic, num_resamples=RESAMPLES, generator=torch.Generator().manual_seed(seed)
    )
    return {"estimate": est["estimate"].tolist(), "ci_low": est["ci_low"].tolist(), "ci_high": est["ci_high"].tolist()}


def probability_of_improvement(x, y, seed: int = 0) -> dict:
    """P(X > Y) for a run of X against a run of Y (ties count half: the Mann-Whitney U over n m), with a
    two-sample percentile bootstrap interval (``scipy.stats.bootstrap``, each sample resampled on its own)."""
    a, b = _as_tensor(x, "x").numpy(), _as_tensor(y, "y").numpy()

    def p_improve(a, b, axis=-1):
        diff = a[..., :, None] - b[..., None, :]
        return ((diff > 0) + 0.5 * (diff == 0)).mean(axis=(-2, -1))

    estimate = float(p_improve(a, b))
    if np.unique(np.concatenate([a, b])).size == 1:
        return {"estimate": estimate, "ci_low": estimate, "ci_high": estimate}
    res = sps.bootstrap(
        (a, b),
        p_improve,
        paired=False,
        vectorized=True,
        n_resamples=RESAMPLES,
        method="percentile",
        rng=np.random.default_rng(seed),
    )
    return {
        "estimate": estimate,
        "ci_low": float(res.confidence_interval.low),
        "ci_high": float(res.confidence_interval.high),
    }


def performance_profile(scores, taus, seed: int = 0) -> dict:
    """The fraction of runs scoring at least each threshold ``tau`` (a performance profile) with 95% bootstrap
    bands."""
    s = _as_tensor(scores, "scores").numpy()
    t = np.asarray(taus, dtype=float)

    fraction = (s[:, None] >= t).mean(axis=0)
    low, high = fraction.copy(), fraction.copy()
    if np.unique(s).size > 1:
        for k, tau in enumerate(t):
            if 0 < fraction[k] < 1:  # a fraction of 0 or 1 resamples to itself
                res = sps.bootstrap(
                    (s,),
                    lambda x, axis=-1, tau=tau: (x >= tau).mean(axis=axis),
                    vectorized=True,
                    n_resamples=RESAMPLES,
                    method="percentile",
                    rng=np.random.default_rng(seed),
                )
                low[k], high[k] = res.confidence_interval.low, res.confidence_interval.high
    return {"tau": t.tolist(), "fraction": fraction.tolist(), "ci_low": low.tolist(), "ci_high": high.tolist()}


def pairwise(scores: dict, seed: int = 0) -> list[dict]:
    """Every pair of algorithms: probability of improvement with its interval, the difference of means,
    Welch's and Mann-Whitney's p over runs, Welch's p Holm-adjusted over all pairs."""
    names = list(scores)
    rows = []
    for i, a in enumerate(names):
        for b in names[i + 1 :]:
            tests = compare(scores[a], scores[b], seed=seed, paired=False)
            rows.append(
                {
                    "a": a,
                    "b": b,
                    "prob_improvement": probability_of_improvement(scores[a], scores[b], seed),
                    "mean_difference": tests["mean_difference"],
                    "welch_p": tests["welch_p"],
                    "mannwhitney_p": tests["mannwhitney_p"],
                }
            )
    for row, p in zip(rows, adjust([r["welch_p"] for r in rows], "holm"), strict=False):
        row["p_holm"] = p
    return rows
