"""The Monte Carlo's answer as statistics: exceedance, quantiles, influence (numpy and scipy only).

Every function takes plain numbers or arrays, so it is tested against its
oracle without a plant:

:func:`exceedance`
    ``P(Y > threshold)`` from ``k`` exceedances in ``n`` samples, with the exact
    Clopper-Pearson interval (``scipy.stats.binomtest(k, n).proportion_ci(method="exact")``).
    Assumes independent, identically distributed samples.
:func:`quantile_interval`
    The ``q``-quantile and a distribution-free interval for it from two order
    statistics: for any distribution, ``X_(l) <= xi_q`` fails only when fewer
    than ``l`` samples lie at or below ``xi_q``, so ``P(X_(l) <= xi_q <= X_(u))
    >= B(u - 1) - B(l - 1)`` with ``B`` the ``Binomial(n, q)`` CDF. The ranks
    are the tightest with each tail ``<= (1 - confidence) / 2``; a side with no
    such rank (too few samples: the 99 % quantile of 100 samples has no upper
    bound at 95 %) is unbounded (``None``). ``coverage`` is the interval's own
    ``B(u - 1) - B(l - 1)``, at least ``confidence``. Assumes i.i.d. samples.
:func:`spearman`
    The rank correlation of a parameter with the mismatch
    (``scipy.stats.spearmanr``): the sign and strength of a monotone influence.
:func:`first_order_index`
    The first-order (Sobol') sensitivity index ``S_i = Var(E[Y | X_i]) / Var(Y)``
    estimated from the same samples by the binned conditional variance (the
    correlation ratio with the ANOVA bias correction): ``X_i`` cut into ``bins``
    bins of equal counts, ``SSB`` the between-bin and ``SSW`` the within-bin sum of
    squares of ``Y``, ``S_i = (SSB - (bins - 1) SSW / (n - bins)) / SST``, clipped
    to ``[0, 1]``. Without the correction ``SSB / SST`` is biased up by about
    ``(bins - 1) / n`` (pure noise would get an index of ``(bins - 1) / n``);
    with it, the bias left is the within-bin variation of ``E[Y | X_i]``, about
    ``1 / bins**2`` of the index for a smooth ``E[Y | X_i]``. No model of ``Y`` is
    assumed; the inputs must be independent of each other (they are:
    :mod:`twin.validation.sampling`).
:func:`batch_schedule`, :func:`decide`
    A question ``p < limit?`` checked after every batch, valid although it is
    checked repeatedly: one-sided Clopper-Pearson bounds at
    ``(1 - confidence) / looks`` each (the union bound over the batch schedule).
"""

from __future__ import annotations

import math

import numpy as np
from scipy import stats

#: Confidence of the intervals unless told otherwise.
CONFIDENCE = 0.95


def _check_confidence(confidence: float) -> None:
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence = {confidence!r}: expected a number in (0, 1)")


def exceedance(k: int, n: int, *, confidence: float = CONFIDENCE) -> dict:
    """``P(Y > threshold)`` from ``k`` of ``n`` samples above it: ``{exceedances, samples, estimate, low, high}``.

    The interval is Clopper-Pearson's (exact, two-sided at ``confidence``); of
    no sample, every number is ``None``.
    """
    _check_confidence(confidence)
    if not 0 <= k <= n:
        raise ValueError(f"k = {k!r}, n = {n!r}: expected 0 <= k <= n")
    if n == 0:
        return {"exceedances": 0, "samples": 0, "estimate": None, "low": None, "high": None}
    ci = stats.binomtest(k, n).proportion_ci(confidence_level=confidence, method="exact")
    return {"exceedances": int(k), "samples": int(n), "estimate": k / n, "low": float(ci.low),
            "high": float(ci.high)}


def order_statistic_ranks(n: int, q: float, *, confidence: float = CONFIDENCE) -> tuple[int | None, int | None, float]:
    """The 1-based ranks ``(l, u)`` of the distribution-free interval of the ``q``-quantile, and its coverage.

    ``l`` is the largest rank with ``P(Binomial(n, q) <= l - 1) <= (1 - confidence) / 2``,
    ``u`` the smallest with ``P(Binomial(n, q) >= u) <= (1 - confidence) / 2``;
    ``None`` for a side with no such rank (unbounded).
    """
    _check_confidence(confidence)
    if not 0.0 < q < 1.0:
        raise ValueError(f"q = {q!r}: expected a probability in (0, 1)")
    tail = (1.0 - confidence) / 2.0
    cdf = stats.binom.cdf(np.arange(n + 1), n, q)  # cdf[j] = P(Bin <= j)
    lows = [r for r in range(1, n + 1) if cdf[r - 1] <= tail]
    highs = [r for r in range(1, n + 1) if 1.0 - cdf[r - 1] <= tail]
    low, high = (max(lows) if lows else None), (min(highs) if highs else None)
    below = 0.0 if low is None else float(cdf[low - 1])
    at_or_below_high = 1.0 if high is None else float(cdf[high - 1])
    return low, high, at_or_below_high - below


def quantile_interval(values, q: float, *, confidence: float = CONFIDENCE) -> dict:
    """The empirical ``q``-quantile of ``values`` and its order-statistic interval (module docstring).

    The estimate is the smallest value with at least a fraction ``q`` of the
    samples at or below it (``numpy.quantile(..., method="inverted_cdf")``, an
    order statistic like the bounds). ``values`` may hold ``inf`` (a sample whose
    mismatch is unbounded); the interval stays valid. Returns ``{q, estimate, low,
    high, low_rank, high_rank, coverage}``: ``low``/``high`` ``None`` for an
    unbounded side (no rank, or the order statistic is ``inf``), ``estimate``
    ``None`` when it is ``inf``; every number ``None`` of no value.
    """
    a = np.sort(np.asarray(values, dtype=float))
    if a.size == 0:
        return {"q": q, "estimate": None, "low": None, "high": None, "low_rank": None, "high_rank": None,
                "coverage": None}
    low, high, coverage = order_statistic_ranks(a.size, q, confidence=confidence)
    estimate = float(np.quantile(a, q, method="inverted_cdf"))

    def finite(x):
        return None if x is None or not math.isfinite(x) else float(x)

    return {"q": q, "estimate": finite(estimate),
            "low": None if low is None else finite(a[low - 1]),
            "high": None if high is None else finite(a[high - 1]),
            "low_rank": low, "high_rank": high, "coverage": coverage}


def spearman(x, y) -> float | None:
    """Spearman's rank correlation of ``x`` and ``y``; ``None`` for fewer than 3 pairs or a constant input."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    if x.size < 3 or np.ptp(x) == 0.0 or np.ptp(y) == 0.0:
        return None
    return float(stats.spearmanr(x, y).statistic)


def bins_for(n: int, bins: int, *, per_bin: int = 5) -> int | None:
    """The bins :func:`first_order_index` uses for ``n`` samples: ``bins``, fewer so that each holds at least
    ``per_bin`` samples; ``None`` below two bins."""
    used = min(bins, n // per_bin)
    return used if used >= 2 else None


def first_order_index(x, y, *, bins: int) -> float | None:
    """The bias-corrected binned estimate of ``Var(E[Y | X]) / Var(Y)`` (module docstring).

    ``x`` is cut at its empirical quantiles into ``bins`` bins of (nearly) equal
    counts (ties kept in one bin). ``None`` for a constant ``x`` or ``y`` or
    fewer than ``2 bins`` samples.
    """
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    n = x.size
    if bins < 2 or n < 2 * bins or np.ptp(x) == 0.0 or np.ptp(y) == 0.0:
        return None
    order = np.argsort(x, kind="stable")
    ranks = np.empty(n, dtype=int)
    ranks[order] = np.arange(n)
    label = ranks * bins // n  # equal-count bins over the ranks
    xs = x[order]
    for j in range(1, n):  # ties never straddle a bin edge
        if xs[j] == xs[j - 1]:
            label[order[j]] = label[order[j - 1]]
    used = np.unique(label)
    k = used.size
    if k < 2:
        return None
    mean = y.mean()
    sst = float(np.sum((y - mean) ** 2))
    ssb = ssw = 0.0
    for b in used:
        yb = y[label == b]
        ssb += yb.size * (yb.mean() - mean) ** 2
        ssw += float(np.sum((yb - yb.mean()) ** 2))
    s = (ssb - (k - 1) * ssw / (n - k)) / sst
    return float(min(1.0, max(0.0, s)))


# ------------------------------------------------------------------ a question decided by looks over a batch schedule


def batch_schedule(batch: int, cap: int) -> tuple[int, ...]:
    """The sample counts at which a sequential question is looked at: ``batch, 2 batch, ..., cap``."""
    if batch < 1 or cap < 1:
        raise ValueError(f"batch = {batch!r}, cap = {cap!r}: expected whole numbers >= 1")
    return tuple(range(batch, cap, batch)) + (cap,)


def one_sided_bounds(k: int, n: int, level: float) -> tuple[float, float]:
    """The one-sided Clopper-Pearson bounds ``(L, U)`` of ``p`` from ``k`` of ``n``, each missing with
    probability at most ``level``: ``P(p < L) <= level`` and ``P(p > U) <= level`` (the two-sided exact
    interval at ``1 - 2 level``)."""
    if not 0.0 < level < 0.5:
        raise ValueError(f"level = {level!r}: expected a number in (0, 0.5)")
    ci = stats.binomtest(k, n).proportion_ci(confidence_level=1.0 - 2.0 * level, method="exact")
    return float(ci.low), float(ci.high)


def decide(k: int, n: int, *, limit: float, level: float) -> tuple[str, float, float]:
    """Whether ``p < limit`` is decided by ``k`` of ``n``: ``("below" | "above" | "undecided", L, U)``.

    ``below`` when the upper bound ``U < limit``, ``above`` when the lower
    bound ``L > limit``, each bound at ``level`` (:func:`one_sided_bounds`).
    Checked at ``B`` looks with ``level = (1 - confidence) / B`` (the union
    bound over the looks), a decision is wrong with probability at most
    ``1 - confidence``, whenever it is taken: a wrong ``below`` needs ``U`` to
    miss ``p`` from below at some look, ``B`` events of probability ``<= level``
    each, whatever their dependence; likewise a wrong ``above``.
    """
    low, high = one_sided_bounds(k, n, level)
    return ("below" if high < limit else "above" if low > limit else "undecided"), low, high
