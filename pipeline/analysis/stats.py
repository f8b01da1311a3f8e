"""Statistics for comparing policies from per-episode returns.

Intervals from ``torchrl.collectors.bootstrap_estimate`` and ``paired_comparison`` (seeded);
tests from ``scipy.stats``; multiple-comparison corrections and power from ``statsmodels``.
Degenerate samples get defined answers: one episode has std 0 and a point interval; two
samples with zero variance are "equal" (p = 1, d = 0) or "different" (p = 0, d = +-inf).
NaN is refused with an error naming how many values were NaN.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import torch
from scipy import stats as sps
from statsmodels.stats.multitest import multipletests
from statsmodels.stats.power import TTestIndPower
from torchrl.collectors import bootstrap_estimate, paired_comparison

MIN_EPISODES_FOR_TESTS = 2


def _as_tensor(values, name: str = "returns") -> torch.Tensor:
    x = torch.as_tensor(values, dtype=torch.float64).flatten()
    if x.numel() == 0:
        raise ValueError(f"{name} is empty; need at least one episode")
    bad = int((~torch.isfinite(x)).sum())
    if bad:
        raise ValueError(
            f"{name} holds {bad} non-finite value(s) (NaN or inf) out of {x.numel()}; returns must be finite"
        )
    return x


def _generator(seed: int) -> torch.Generator:
    return torch.Generator().manual_seed(seed)


def iqm(values) -> float:
    """Interquartile mean: the mean of the middle 50% (``scipy.stats.trim_mean(x, 0.25)``, rliable's IQM)."""
    return float(sps.trim_mean(_as_tensor(values).double().numpy(), 0.25))


def summarize(
    values, success_at: float | None = None, seed: int = 0, confidence: float = 0.95, resamples: int = 2000
) -> dict:
    """Mean, std, median, IQM, min, max, success rate, and bootstrap intervals for mean and IQM.

    Args:
        values: per-episode returns.
        success_at: an episode succeeds when its return is at least this (e.g. the time limit).
        seed: seed of the bootstrap generator.
    """
    x = _as_tensor(values)
    n = x.numel()
    out: dict[str, float | None] = {
        "n": n,
        "mean": x.mean().item(),
        "std": x.std().item() if n > 1 else 0.0,
        "median": x.median().item(),
        "iqm": iqm(x),
        "min": x.min().item(),
        "max": x.max().item(),
    }
    for stat in ("mean", "iqm"):
        ci = bootstrap_estimate(
            x.float(), statistic=stat, confidence=confidence, num_resamples=resamples, generator=_generator(seed)
        )
        out[f"{stat}_ci_low"], out[f"{stat}_ci_high"] = ci["ci_low"].item(), ci["ci_high"].item()
    out["ci_low"], out["ci_high"] = out["mean_ci_low"], out["mean_ci_high"]
    out["success_rate"] = (x >= success_at).double().mean().item() if success_at is not None else None
    return out


def cohens_d(a, b) -> tuple[float, float]:
    """Cohen's d of ``a - b`` with the pooled standard deviation, and that pooled sd."""
    a, b = _as_tensor(a, "a").numpy(), _as_tensor(b, "b").numpy()
    n1, n2 = len(a), len(b)
    if n1 + n2 < 3:
        raise ValueError(f"Cohen's d needs at least 3 episodes in all, got {n1} + {n2}")
    pooled = math.sqrt(
        ((n1 - 1) * a.var(ddof=1 if n1 > 1 else 0) + (n2 - 1) * b.var(ddof=1 if n2 > 1 else 0)) / (n1 + n2 - 2)
    )
    diff = a.mean() - b.mean()
    if pooled == 0.0:
        return (0.0 if diff == 0 else math.copysign(math.inf, float(diff))), 0.0
    return diff / pooled, pooled


def hedges_g(a, b) -> float:
    """Cohen's d with the small-sample correction ``J = 1 - 3 / (4 (n1 + n2) - 9)``."""
    d, _ = cohens_d(a, b)
    n = len(_as_tensor(a)) + len(_as_tensor(b))
    return float(d * (1 - 3 / (4 * n - 9)))


def compare(a, b, seed: int = 0, paired: bool | None = None) -> dict:
    """Welch's t, Mann-Whitney U, Cohen's d / Hedges' g, and (for paired samples) the paired
    difference with its bootstrap interval and the probability of improvement of ``a`` over ``b``.

    Args:
        paired: samples share seeds episode by episode (default: when their lengths match).
    """
    ta, tb = _as_tensor(a, "a"), _as_tensor(b, "b")
    if min(ta.numel(), tb.numel()) < MIN_EPISODES_FOR_TESTS:
        raise ValueError(
            f"tests need at least {MIN_EPISODES_FOR_TESTS} episodes per policy, got {ta.numel()} and {tb.numel()}"
        )
    na, nb = ta.numpy(), tb.numpy()
    d, pooled = cohens_d(na, nb)
    if na.var() == 0 and nb.var() == 0:
        welch_p = 1.0 if na.mean() == nb.mean() else 0.0
        welch_t = 0.0 if na.mean() == nb.mean() else math.copysign(math.inf, na.mean() - nb.mean())
    else:
        with warnings.catch_warnings():  # near-identical samples: scipy warns of precision, the p-value stands
            warnings.simplefilter("ignore", RuntimeWarning)
            welch_t, welch_p = sps.ttest_ind(na, nb, equal_var=False)
    if np.unique(np.concatenate([na, nb])).size == 1:
        mw_u, mw_p = 0.5 * na.size * nb.size, 1.0  # all values identical: no evidence of a difference
    else:
        mw_u, mw_p = sps.mannwhitneyu(na, nb, alternative="two-sided")
    out: dict[str, float | None] = {
        "welch_t": float(welch_t),
        "welch_p": float(welch_p),
        "mannwhitney_p": float(mw_p),
        "cohens_d": d,
        "pooled_sd": pooled,
        "hedges_g": hedges_g(na, nb),
        "mean_difference": float(na.mean() - nb.mean()),
    }
    paired = (ta.numel() == tb.numel()) if paired is None else paired
    if paired:
        pc = paired_comparison(ta.float(), tb.float(), statistic="mean", generator=_generator(seed))
        out.update(
            paired_difference=pc["estimate"].item(),
            paired_ci_low=pc["ci_low"].item(),
            paired_ci_high=pc["ci_high"].item(),
            prob_improvement=pc["probability_of_improvement"].item(),
        )
    else:
        out.update(
            paired_difference=None,
            paired_ci_low=None,
            paired_ci_high=None,
            prob_improvement=float(mw_u) / (na.size * nb.size),
        )  # U / (n_a n_b), as rliable
    return out


def adjust(pvalues, method: str) -> list[float]:
    """Multiple-comparison adjustment (``"bonferroni"`` or ``"holm"``) by statsmodels."""
    if method not in ("bonferroni", "holm"):
        raise ValueError(f"method must be 'bonferroni' or 'holm', got {method!r}")
    p = np.asarray(pvalues, dtype=float)
    if p.size == 0:
        return []
    if not np.all((p >= 0) & (p <= 1)):
        raise ValueError(f"p-values must be in [0, 1], got {p[~((p >= 0) & (p <= 1))].tolist()}")
    return multipletests(p, alpha=0.05, method=method)[1].tolist()


def episodes_needed(effect_size: float, alpha: float = 0.05, power: float = 0.8) -> int | None:
    """Episodes per policy for a two-sided two-sample t-test to detect ``effect_size`` (Cohen's d).

    ``None`` when the effect is 0 (never detectable); 2 when it is infinite (zero variance).
    """
    if not 0 < alpha < 1 or not 0 < power < 1:
        raise ValueError(f"alpha and power must be in (0, 1), got {alpha}, {power}")
    d = abs(effect_size)
    if d == 0 or math.isnan(d):
        return None
    if math.isinf(d):
        return MIN_EPISODES_FOR_TESTS
    with warnings.catch_warnings():  # the root finder fails for tiny effects: the normal limit below answers
        warnings.simplefilter("ignore")
        n = TTestIndPower().solve_power(effect_size=d, alpha=alpha, power=power, ratio=1.0, alternative="two-sided")
    if n is None or not math.isfinite(n):
        n = 2 * ((sps.norm.ppf(1 - alpha / 2) + sps.norm.ppf(power)) / d) ** 2  # large n: t is normal
    if n > 10**9:
        return None
    return max(MIN_EPISODES_FOR_TESTS, math.ceil(n - 1e-9))


def power_of(n: int, effect_size: float, alpha: float = 0.05) -> float:
    """Power of a two-sided two-sample t-test with ``n`` episodes per policy at ``effect_size``."""
    if not 0 < alpha < 1:
        raise ValueError(f"alpha must be in (0, 1), got {alpha}")
    if math.isnan(effect_size):
        raise ValueError("effect_size must be a number, got NaN")
    d = abs(effect_size)
    if math.isinf(d):
        return 1.0
    if n < MIN_EPISODES_FOR_TESTS:
        raise ValueError(f"n must be >= {MIN_EPISODES_FOR_TESTS}, got {n}")
    p = float(TTestIndPower().power(effect_size=d, nobs1=n, alpha=alpha, ratio=1.0, alternative="two-sided"))
    if math.isnan(p):  # the non-central t loses precision far in the tail: use its normal limit there
        nc, z = d * math.sqrt(n / 2), sps.norm.ppf(1 - alpha / 2)
        p = float(sps.norm.cdf(nc - z) + sps.norm.cdf(-nc - z))
    return p


def episodes_needed_from_pilot(a, b, alpha: float = 0.05, power: float = 0.8) -> dict:
    """ "How many episodes do I need to tell A from B": the pilot's d, and the episodes it implies."""
    d, pooled = cohens_d(a, b)
    return {
        "pilot_d": d,
        "pilot_pooled_sd": pooled,
        "pilot_n": [len(_as_tensor(a)), len(_as_tensor(b))],
        "episodes_needed": episodes_needed(d, alpha, power),
        "alpha": alpha,
        "power": power,
    }
