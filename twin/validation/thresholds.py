"""The verdicts of a validation against its thresholds, and the exit code.

Thresholds live in the scenario (:class:`twin.scenario.validation_settings.Thresholds`,
documented defaults there). One verdict per check:

``consistency.linearization``
    Worst relative error of the twin's linearization (``A``, ``B2``, belt
    mode) over the cases, against ``linearization_rel_error``.
``consistency.closed_loop``
    Worst closed-loop mismatch of the consistent pair over the compared
    controllers and cases, against ``consistency_mismatch_rad``; fails when only
    one plant of a pair diverged or when nothing could be compared.
``mismatch.max`` (per controller)
    Largest ``max |theta_l twin - reduced|`` with every effect on, the reduced
    linear model driven by the same controller under the same loop: the
    budget's ``all_same_loop`` entry at every case and every Monte Carlo
    sample, against ``mismatch_max_rad``. A completed twin run whose prediction does
    not converge counts as an unbounded mismatch (``inf``).
``monte_carlo.failed`` (per controller)
    Fraction of the Monte Carlo samples whose twin run is not ``ok``, against
    ``failed_fraction``.
``question.exceedance`` (per controller, only when the Monte Carlo stops once decided)
    The question of ``[validation.question]``: holds when decided below
    ``exceedance_limit``, fails when decided above, not run when undecided
    after ``max_samples`` (:func:`twin.validation.question.question_verdicts`).

A check that did not run is "not run" (``holds`` is ``None``), never "holds":
the Monte Carlo with no samples (``--samples 0``), and, when the consistency
fails, the budget and the Monte Carlo sweep (``mismatch.max`` and
``monte_carlo.failed`` of every controller; the exit code is then 1).

Exit code (usable as a CI gate): 0 no verdict fails (every check that ran
holds; the summary names those not run), 1 one fails; bad input is exit code
2 before any verdict (:class:`~twin.errors.ParameterError`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from twin.scenario.validation_settings import Thresholds
from twin.validation.consistency import ConsistencyResult, PairStatus
from twin.presentation.summary import NOT_RUN, UNDECIDED  # the outcome words, one source for file and terminal
from twin.validation.montecarlo import worst_mismatch

EXIT_OK, EXIT_EXCEEDED = 0, 1


@dataclass(frozen=True)
class Verdict:
    """One threshold check: the measured value, the limit, whether it holds, in words."""

    check: str
    subject: str  # a controller name, or "all"
    value: float | None
    limit: float
    holds: bool | None  # None: not run, or (undecided) run without an answer
    detail: str
    undecided: bool = False  # ran, and its answer is not decided at the stated confidence (holds None)

    def __post_init__(self):
        if self.undecided and self.holds is not None:
            raise ValueError("an undecided verdict neither holds nor fails")

    @property
    def outcome(self) -> str:
        return UNDECIDED if self.undecided else {True: "holds", False: "FAILS", None: NOT_RUN}[self.holds]

    def to_dict(self) -> dict:
        return {"check": self.check, "subject": self.subject,
                "value": None if self.value is None or not math.isfinite(self.value) else self.value,
                "unbounded": self.value is not None and math.isinf(self.value),
                "limit": self.limit, "holds": self.holds, "outcome": self.outcome, "detail": self.detail}


def not_run_verdicts(controllers: Sequence[str], thresholds: Thresholds, why: str) -> list[Verdict]:
    """``mismatch.max`` and ``monte_carlo.failed`` per controller, not run for the reason ``why``."""
    return [Verdict(check, name, None, limit, None, f"not run: {why}")
            for check, limit in (("mismatch.max", thresholds.mismatch_max_rad),
                                 ("monte_carlo.failed", thresholds.failed_fraction)) for name in controllers]


def consistency_verdicts(result: ConsistencyResult, thresholds: Thresholds) -> list[Verdict]:
    """The two consistency verdicts."""
    lin = result.linearization_worst
    problems = result.problems
    loop_problems = [p for p in problems if p.startswith("closed loop")]
    worst = result.worst_mismatch
    pairs = result.closed_loop
    compared = [p for p in pairs if p.status is PairStatus.COMPARED]
    skipped = [p for p in pairs if p.status is PairStatus.NOT_COMPARABLE]
    controllers = list(dict.fromkeys(p.controller for p in pairs))
    unrun = [c for c in controllers if not any(p.controller == c for p in compared)
             and all(p.status is PairStatus.NOT_COMPARABLE for p in pairs if p.controller == c)]
    detail = (f"worst max |theta_l mismatch| over {len(compared)} of {len(pairs)} controller x case pairs, "
              f"those compared ({', '.join(c for c in controllers if c not in unrun) or 'none'})")
    if skipped:
        detail += "; not comparable (both plants diverged): " + ", ".join(f"{p.controller} at {p.case}"
                                                                          for p in skipped)
    return [
        Verdict("consistency.linearization", "all", lin, thresholds.linearization_rel_error,
                lin <= thresholds.linearization_rel_error,
                f"worst relative error of the twin's A, B2 and belt mode over {len(result.linearization)} cases"),
        Verdict("consistency.closed_loop", "all", worst, thresholds.consistency_mismatch_rad, not loop_problems,
                "; ".join(loop_problems) if loop_problems else detail),  # nothing compared is a problem
        *(Verdict("consistency.closed_loop", c, None, thresholds.consistency_mismatch_rad, None,
                  f"not run: no pair of {c} comparable, both plants diverged at "
                  + ", ".join(p.case for p in pairs if p.controller == c)) for c in unrun),
    ]


def mismatch_verdicts(*, budget: Mapping, records: Sequence[dict], controllers: Sequence[str],
                      thresholds: Thresholds) -> list[Verdict]:
    """``mismatch.max`` per controller, over the budget's ``all`` entry and the Monte Carlo samples."""
    entry = next(e for e in budget["entries"] if e["name"] == "all_same_loop")
    out = []
    for name in controllers:
        worst = worst_mismatch(records, name)
        for cell in entry["results"][name].values():
            if cell["on"] is not None:
                worst = max(worst, cell["on"]["max_rad"])
            elif cell["twin_status"] != "diverged":
                worst = math.inf
        limit = thresholds.mismatch_max_rad
        detail = ("a completed twin run whose reduced-model prediction does not converge"
                  if math.isinf(worst) else
                  f"largest max |theta_l twin - reduced| (same loop), every effect on, over the cases and "
                  f"{len(records)} samples")
        out.append(Verdict("mismatch.max", name, worst, limit, worst <= limit, detail))
    return out


def failure_verdicts(summary: Mapping, controllers: Sequence[str], thresholds: Thresholds) -> list[Verdict]:
    """``monte_carlo.failed`` per controller."""
    out = []
    for name in controllers:
        s = summary["controllers"][name]
        if not s["samples"]:
            out.append(Verdict("monte_carlo.failed", name, None, thresholds.failed_fraction, None,
                               "not run: 0 samples (validation.monte_carlo.samples, --samples)"))
            continue
        frac = s["failed_fraction"]
        counts = ", ".join(f"{k} {v}" for k, v in s["statuses"].items() if v)
        out.append(Verdict("monte_carlo.failed", name, frac, thresholds.failed_fraction,
                           frac <= thresholds.failed_fraction,
                           f"{s['failed']} of {s['samples']} samples not ok ({counts or 'no samples'})"))
    return out


def exit_code(verdicts: Sequence[Verdict]) -> int:
    """0 when no verdict fails (those not run do not hold, nor fail), 1 otherwise."""
    return EXIT_OK if all(v.holds is not False for v in verdicts) else EXIT_EXCEEDED
