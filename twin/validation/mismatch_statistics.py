"""The ``statistics`` section of ``validation.json``: the Monte Carlo's mismatch as an answer with its confidence.

Per design and mismatch metric (:data:`METRICS`: the max and the RMS of
``theta_l`` twin minus reduced over a run), from the Monte Carlo records
(:func:`twin.validation.montecarlo.run_chunk`), with the functions of
:mod:`twin.validation.statistics` at ``[validation.statistics] confidence``:

``exceedance``
    ``P(mismatch > threshold)`` and its exact Clopper-Pearson interval; the
    threshold is ``[validation.thresholds] mismatch_max_rad`` for both metrics
    (RMS <= max, so the RMS one is the weaker question: a run whose mismatch is
    that large on average).
``quantiles``
    ``[validation.statistics] quantiles`` of the metric with their
    distribution-free (order-statistic) intervals.
``influence``
    Per drawn parameter (:data:`INFLUENCE_PARAMETERS`), its Spearman rank
    correlation with the metric and its first-order sensitivity index (the
    binned conditional variance, ``sensitivity_bins`` bins; over the samples
    with a finite mismatch).

A sample whose mismatch was not measured (its twin run diverged, or the
reduced model's prediction does not converge) counts as an unbounded mismatch
(``unmeasured``): it exceeds every threshold and sits above every quantile,
the conservative reading; the influence leaves it out. The intervals assume
independent, identically distributed samples (``sampling = "random"``; with
``"sobol"`` they are computed as if the points were, :mod:`twin.validation.sampling`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

from twin.scenario.validation_settings import StatisticsSettings
from twin.validation import statistics as st

#: The mismatch metrics the statistics are about, by their key in a record's ``mismatch``.
METRICS = ("max_rad", "rms_rad")
#: The drawn parameters whose influence is estimated: one per drawn uniform (each disc's static
#: LuGre level moves with its Coulomb level, by the same factor: the same influence).
INFLUENCE_PARAMETERS = ("J_d_star", "J_l", "backlash", "coulomb_drive", "coulomb_load", "K_L", "K_drive_belt")


def metric_values(records: Sequence[Mapping], name: str, metric: str) -> np.ndarray:
    """Design ``name``'s ``metric`` over the records, ``inf`` where the mismatch was not measured."""
    return np.array([math.inf if rec["controllers"][name]["mismatch"] is None
                     else rec["controllers"][name]["mismatch"][metric] for rec in records], dtype=float)


def influence(records: Sequence[Mapping], values: np.ndarray, *, bins: int) -> dict:
    """Per :data:`INFLUENCE_PARAMETERS` name: ``{spearman, first_order}`` over the finite ``values``."""
    finite = np.isfinite(values)
    y = values[finite]
    used = st.bins_for(int(y.size), bins)
    out = {}
    for p in INFLUENCE_PARAMETERS:
        x = np.array([rec["parameters"][p] for rec, f in zip(records, finite) if f], dtype=float)
        out[p] = {"spearman": st.spearman(x, y),
                  "first_order": None if used is None else st.first_order_index(x, y, bins=used)}
    return {"samples": int(y.size), "bins": used, "parameters": out}


def metric_statistics(records: Sequence[Mapping], name: str, metric: str, *, threshold: float,
                      settings: StatisticsSettings) -> dict:
    """The exceedance, quantiles and influence of one design's metric (module docstring)."""
    values = metric_values(records, name, metric)
    k = int(np.sum(values > threshold))
    return {"unmeasured": int(np.sum(~np.isfinite(values))),
            "exceedance": st.exceedance(k, int(values.size), confidence=settings.confidence),
            "quantiles": [st.quantile_interval(values, q, confidence=settings.confidence) for q in settings.quantiles],
            "influence": influence(records, values, bins=settings.sensitivity_bins)}


def dominant_parameter(metric: Mapping) -> str | None:
    """The parameter with the largest first-order index of a metric's statistics (``None`` if none is estimated)."""
    indices = {p: v["first_order"] for p, v in metric["influence"]["parameters"].items()
               if v["first_order"] is not None}
    return max(indices, key=indices.get) if indices else None


def mismatch_statistics(records: Sequence[Mapping], controllers: Sequence[str], *, threshold: float,
                        settings: StatisticsSettings, sampling: str) -> dict:
    """The whole ``statistics`` section: the settings it used and, per design and metric, its statistics."""
    return {"confidence": settings.confidence, "threshold_rad": threshold, "samples": len(records),
            "sampling": sampling, "metrics": list(METRICS),
            "controllers": {name: {m: metric_statistics(records, name, m, threshold=threshold, settings=settings)
                                   for m in METRICS} for name in controllers}}
