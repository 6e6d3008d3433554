"""The question the Monte Carlo stops on: is ``P(mismatch > threshold)`` below a limit, for every design?

``[validation.question]`` (:class:`~twin.scenario.validation_settings.QuestionSettings`)
with ``stop_when_decided = true`` (``belt-twin validate --until-decided``)
runs the Monte Carlo in batches of ``batch_samples`` up to ``max_samples``
(:func:`twin.validation.statistics.batch_schedule`) and looks at the question
after each: per design, ``k`` of the ``n`` samples so far with the metric
above ``[validation.thresholds] mismatch_max_rad`` (an unmeasured mismatch
counts as above, as in :mod:`twin.validation.mismatch_statistics`), decided
``below`` when the one-sided Clopper-Pearson upper bound is below
``exceedance_limit``, ``above`` when the lower bound is above it
(:func:`twin.validation.statistics.decide`), each bound at
``(1 - confidence) / looks``. A design's decision is its first; the run stops
at the first look where every design is decided, or at the last look, where
a design still undecided is reported so.

Valid although checked after every batch: with probability at least
``confidence`` every bound at every look holds (the union bound over the
``looks``, whatever their dependence), and then no decision is wrong. That
is per design; the intervals assume independent samples (``sampling =
"random"``). The looks are a function of the records only, so a resumed run
stops at the same look with the same samples.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from twin.scenario.validation_settings import QuestionSettings
from twin.validation import statistics as st
from twin.validation.mismatch_statistics import metric_values
from twin.validation.thresholds import Verdict


def looks(settings: QuestionSettings) -> tuple[int, ...]:
    """The sample counts at which the question is looked at."""
    return st.batch_schedule(settings.batch_samples, settings.max_samples)


def level(settings: QuestionSettings, confidence: float) -> float:
    """The one-sided level each look spends: ``(1 - confidence) / looks``."""
    return (1.0 - confidence) / len(looks(settings))


def look(records: Sequence[Mapping], controllers: Sequence[str], *, settings: QuestionSettings,
         threshold: float, confidence: float) -> dict:
    """The question at ``len(records)`` samples: per design its exceedances, bounds and decision."""
    a = level(settings, confidence)
    out = {}
    for name in controllers:
        k = int(np.sum(metric_values(records, name, settings.metric) > threshold))
        decision, low, high = st.decide(k, len(records), limit=settings.exceedance_limit, level=a)
        out[name] = {"exceedances": k, "low": low, "high": high, "decision": decision}
    return {"samples": len(records), "controllers": out}


class Question:
    """The looks taken so far and each design's first decision (module docstring)."""

    def __init__(self, controllers: Sequence[str], *, settings: QuestionSettings, threshold: float,
                 confidence: float):
        self.controllers, self.settings = list(controllers), settings
        self.threshold, self.confidence = threshold, confidence
        self.looks: list[dict] = []
        self.first: dict[str, dict] = {}

    def add(self, records: Sequence[Mapping]) -> bool:
        """Look at the question over ``records`` (all samples so far); whether every design is now decided."""
        seen = look(records, self.controllers, settings=self.settings, threshold=self.threshold,
                    confidence=self.confidence)
        self.looks.append(seen)
        for name, c in seen["controllers"].items():
            if name not in self.first and c["decision"] != "undecided":
                self.first[name] = {**c, "samples": seen["samples"]}
        return self.decided

    @property
    def decided(self) -> bool:
        return len(self.first) == len(self.controllers)

    def to_dict(self) -> dict:
        last = self.looks[-1] if self.looks else {"samples": 0, "controllers": {}}
        per = {}
        for name in self.controllers:
            d = self.first.get(name)
            if d is None:
                c = last["controllers"].get(name, {"exceedances": 0, "low": None, "high": None})
                d = {**c, "decision": "undecided", "samples": None}
            per[name] = {"decision": d["decision"], "decided_at": d["samples"], "exceedances": d["exceedances"],
                         "low": d["low"], "high": d["high"]}
        s = self.settings
        return {"metric": s.metric, "threshold_rad": self.threshold, "exceedance_limit": s.exceedance_limit,
                "confidence": self.confidence, "schedule": list(looks(s)),
                "level_per_look": level(s, self.confidence), "stopped_at": last["samples"],
                "decided": self.decided, "controllers": per, "looks": self.looks}


def question_verdicts(question: Mapping, controllers: Sequence[str]) -> list[Verdict]:
    """``question.exceedance`` per design: holds when decided below, fails when above, undecided (neither, and
    not "not run": it ran) when the samples allowed did not decide it."""
    out = []
    for name in controllers:
        q = question["controllers"][name]
        what = (f"P({question['metric']} > {question['threshold_rad']:g} rad) < {question['exceedance_limit']:g} "
                f"at {question['confidence']:.0%}")
        if q["decision"] == "undecided":
            out.append(Verdict("question.exceedance", name, None, question["exceedance_limit"], None,
                               f"{what} undecided after {question['stopped_at']} samples "
                               f"({q['exceedances']} above; bounds [{q['low']:.3g}, {q['high']:.3g}])",
                               undecided=True))
            continue
        below = q["decision"] == "below"
        value = q["high"] if below else q["low"]
        out.append(Verdict("question.exceedance", name, value, question["exceedance_limit"], below,
                           f"{what}: decided {q['decision']} after {q['decided_at']} samples, {q['exceedances']} "
                           f"above; the value is the {'upper' if below else 'lower'} bound at "
                           f"{question['level_per_look']:.3g} per look"))
    return out
