"""The designs a command runs, as one set: where they come from, their ``W_e``, whether each is certified.

Every command that runs designs runs one :class:`DesignSet`
(docs/designs.md), made by one resolver,
:func:`twin.paper.design_set.resolve_designs`, from one of three sources:

- ``matched``: the effort-matched designs of the fair comparison
  (``[comparison] reproduce_designs = "matched"``, the default);
- ``hand``: the hand-weighted designs of ``[design]``
  (``reproduce_designs = "hand"``; :func:`hand_designs` here);
- ``stored``: ``--design FILE`` (:func:`twin.design.stored_designs.load_designs`,
  the loop certificate recomputed from the stored gains).

**Certified** means every certificate the design has holds
(:func:`design_checks`): the design model's (:mod:`controllers.certificate`),
the loop that runs with the plant's friction, and the same loop with the
friction removed (:mod:`controllers.loop_certificate`). A certificate that
was not computed is "not run", and a design with a check not run is not
certified.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field

from controllers.registry import default_names
from twin.design.designs import design_all
from twin.scenario import Scenario

MATCHED, HAND, STORED = "matched", "hand", "stored"
SOURCE_WORDS = {
    MATCHED: 'the effort-matched designs of the fair comparison ([comparison] reproduce_designs = "matched")',
    HAND: 'the hand-weighted designs of [design] ([comparison] reproduce_designs = "hand"; not at equal effort)',
    STORED: "stored designs (--design {file})",
}
DESIGN_MODEL, LOOP_WITH_FRICTION, LOOP_WITHOUT_FRICTION = "design_model", "loop_with_friction", "loop_without_friction"
STORED_LOOP, LOOP_OTHER = "stored_loop_certificate", "loop_other"
CHECK_WORDS = {DESIGN_MODEL: "design-model certificate", LOOP_WITH_FRICTION: "loop certificate with friction",
               LOOP_WITHOUT_FRICTION: "loop certificate with the friction removed",
               STORED_LOOP: "stored loop certificate agrees with the recomputed one",
               LOOP_OTHER: "loop certificate, its other checks"}
OUTCOME = {True: "holds", False: "FAILS", None: "not run"}
CERTIFIED_WORDS = {True: "certified", False: "NOT CERTIFIED"}


@dataclass(frozen=True)
class DesignCheck:
    """One certificate of a design: whether it holds (``None``: not run) and why, in a line."""

    name: str  # one of CHECK_WORDS
    holds: bool | None
    detail: str

    @property
    def line(self) -> str:
        return f"{CHECK_WORDS[self.name]} {OUTCOME[self.holds]}: {self.detail}"

    def to_dict(self) -> dict:
        return {"check": self.name, "holds": self.holds, "outcome": OUTCOME[self.holds], "detail": self.detail}


def _loop_check(loop, friction: bool) -> DesignCheck:
    name = LOOP_WITH_FRICTION if friction else LOOP_WITHOUT_FRICTION
    pool = [] if loop is None else [c for c in loop.checks if c.friction is friction]
    if not pool:
        return DesignCheck(name, None, "not computed")
    worst = max(pool, key=lambda c: c.spectral_radius)
    ok = all(c.ok for c in pool)
    return DesignCheck(name, ok, f"sampled spectral radius {worst.spectral_radius:.6g} at {worst.worst_point} "
                                 f"({worst.operating_point}, delay {worst.delay}) {'<=' if worst.ok else '>'} "
                                 f"{loop.radius_bound:.6g}, the bound of a decay of {loop.min_decay_rate:g} 1/s")


def design_checks(design) -> tuple[DesignCheck, ...]:
    """The design-model certificate and the loop certificate (with and without friction) of ``design``.

    ``design`` is a :class:`~controllers.design.Design` or a
    :class:`~twin.design.stored_designs.StoredDesign`, whose design-model
    certificate is not recomputed (its check "not run", the file's word in
    its detail: so a stored design is not certified) and whose loop
    certificate was recomputed: a fourth check says whether the stored loop
    certificate agrees with it.
    """
    cert = design.certificate
    stored = getattr(design, "stored", False)
    if stored:
        model = DesignCheck(DESIGN_MODEL, None, stored_model_word(cert))
    elif cert is None:
        model = DesignCheck(DESIGN_MODEL, None, "not computed")
    else:
        model = DesignCheck(DESIGN_MODEL, bool(cert.ok), cert.failures[0] if cert.failures else "every check")
    loop = design.loop_certificate
    checks = (model, _loop_check(loop, True), _loop_check(loop, False))
    if loop is not None and not loop.ok and all(c.holds for c in checks[1:]):  # a failure of no spectral check
        checks = (*checks, DesignCheck(LOOP_OTHER, False, loop.failures[0]))
    if not stored:
        return checks
    why = design.disagreement
    return (*checks, DesignCheck(STORED_LOOP, why is None, why or "recomputed from the stored gains"))


def stored_model_word(cert) -> str:
    """What a stored design-model certificate said, never checked here (its check is "not run")."""
    if cert is None:
        return "not recomputed; the file records no certificate"
    said = "ok" if cert.ok else "not ok" + (f" ({cert.failures[0]})" if cert.failures else ", no failure named")
    return f"not recomputed; the file's word was {said}"


def is_certified(checks: Sequence[DesignCheck]) -> bool:
    """Every check ran and holds."""
    return all(c.holds is True for c in checks)


def design_W_e(design) -> float | None:
    """The tracking weight ``W_e`` the design was synthesized with (``None``: a user's law has none)."""
    W_e = design.spec.get("W_e") if isinstance(design.spec, Mapping) else design.spec.W_e
    return None if W_e is None else float(W_e)


def _W_e_text(design) -> str:
    W_e = design_W_e(design)
    return "none (a user's law)" if W_e is None else f"{W_e:.4g}"


@dataclass(frozen=True, eq=False)
class DesignSet:
    """The designs one command runs, with where they come from (module docstring)."""

    source: str  # MATCHED, HAND or STORED
    designs: Mapping[str, object]  # name -> Design or StoredDesign, in the order asked
    origin: str | None = None  # the stored file
    allow_uncertified: bool = False  # --allow-uncertified was given
    checks: Mapping[str, tuple[DesignCheck, ...]] = field(init=False)

    def __post_init__(self):
        object.__setattr__(self, "checks", {n: design_checks(d) for n, d in self.designs.items()})

    def certified(self, name: str) -> bool:
        return is_certified(self.checks[name])

    @property
    def uncertified(self) -> list[str]:
        """The designs of the set that are not certified."""
        return [n for n in self.designs if not self.certified(n)]

    @property
    def description(self) -> str:
        return SOURCE_WORDS[self.source].format(file=self.origin)

    def failed_checks(self, name: str) -> list[DesignCheck]:
        return [c for c in self.checks[name] if c.holds is not True]

    def design_line(self, name: str) -> str:
        """``hinf: W_e = 49.09, certified`` or ``..., NOT CERTIFIED: <the first check that does not hold>``."""
        head = f"{name}: W_e = {_W_e_text(self.designs[name])}, {CERTIFIED_WORDS[self.certified(name)]}"
        failed = self.failed_checks(name)
        return head if not failed else f"{head}: " + "; ".join(c.line for c in failed)

    def lines(self) -> tuple[str, ...]:
        """What a summary says of the set: its source, then one line per design."""
        flag = " (--allow-uncertified)" if self.allow_uncertified and self.uncertified else ""
        return (f"design set: {self.source}{flag}, {self.description}",
                *(self.design_line(n) for n in self.designs))

    def report_section(self) -> list[str]:
        """Markdown lines of ``report.md``: the source and, per design, ``W_e`` and each check."""
        lines = ["## Designs", "", f"Design set `{self.source}`: {self.description}."
                 + (" Run with `--allow-uncertified`." if self.allow_uncertified else ""), "",
                 "| design | W_e | certified | check | outcome |", "|---|---|---|---|---|"]
        for name, checks in self.checks.items():
            for i, c in enumerate(checks):
                head = (f"{name} | {_W_e_text(self.designs[name])} | {CERTIFIED_WORDS[self.certified(name)]}"
                        if i == 0 else " | | ")
                lines.append(f"| {head} | {CHECK_WORDS[c.name]} | {OUTCOME[c.holds]}: {c.detail} |")
        return lines + [""]

    def to_dict(self) -> dict:
        """The ``design_set`` entry of ``metrics.json`` and ``validation.json``."""
        return {"source": self.source, "file": self.origin, "allow_uncertified": self.allow_uncertified,
                "certified": not self.uncertified,
                "designs": {n: {"W_e": design_W_e(d), "certified": self.certified(n),
                                "checks": [c.to_dict() for c in self.checks[n]]}
                            for n, d in self.designs.items()}}


def hand_designs(scenario: Scenario, names: Sequence[str] | None = None, *,
                 on_design: Callable[[str, object, float], None] | None = None) -> DesignSet:
    """The hand-weighted designs of ``scenario``'s ``[design]`` section (both certificates each).

    ``names`` defaults to the registry's default controllers; ``on_design(name, design, seconds)``
    after each design, e.g. for a progress line.
    """
    return DesignSet(HAND, design_all(scenario, default_names() if names is None else names, on_design=on_design))
