"""Bring your own controller: a user's linear law, checked like a stored design and run like any design.

A :class:`UserDesign` is a :class:`~controllers.linear_law.StateSpaceLaw` (a
python-control ``StateSpace``, or ``A, B, C, D`` with its input names) under a
name of the user's. It is checked before anything runs, exactly like a stored
design (:mod:`twin.design.stored_designs`): its sample time must be the
scenario's control period, its sizes those its input names say, and its loop
certificate is computed on the dense grid of the inertia box
(:func:`controllers.loop_certificate.certify_realization`, the law its own
realization at every point): a law whose loop with the plant's friction is
not certified stable is refused (``ParameterError``, exit code 2 on the
command line) unless ``allow_uncertified``. It has no design model, so its
design-model check is "not run" and it is never "certified"
(:func:`twin.design.design_set.design_checks`).

Python API::

    design = user_design(scenario, "mine", control.ss(A, B, C, D, T, inputs=["theta_l", "reference"]))
    run_closed_loop(scenario=scenario, design=design, plant_kind="twin", case=scenario.box.paper_case())

In a ``controllers.json`` its entry is ``{"law": "state_space", "A": ..., "B": ...,
"C": ..., "D": ..., "inputs": [...], "outputs": ["torque"], "sample_time": ...}``
(:meth:`UserDesign.to_dict` writes it, ``--design FILE`` reads it back bit for bit).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from controllers.errors import SpecError
from controllers.linear_law import StateSpaceController, StateSpaceLaw, law_from_statespace
from controllers.loop_certificate import LoopCertificate, certify_realization
from twin.errors import ParameterError
from twin.design.loop_models import dense_grid, linearized_plant, operating_points
from twin.scenario import Scenario


@dataclass(frozen=True, eq=False)
class UserDesign:
    """A user's linear law under a name, with its loop certificate (module docstring)."""

    name: str
    law: StateSpaceLaw
    loop_certificate: LoopCertificate | None = None
    stored: bool = False  # read from a controllers.json (its stored loop certificate compared)
    disagreement: str | None = None  # how a stored loop certificate disagrees with the recomputed one
    certificate = None  # no design model: its check is "not run"
    bristle_poles = None
    velocity_filter_time_constant = 0.0
    bound_name = None
    bound = None
    synthesis_record = None

    @property
    def spec(self) -> dict:
        return {}  # no weights: no W_e

    @property
    def sample_time(self) -> float:
        return self.law.sample_time

    @property
    def state_names(self) -> tuple[str, ...]:
        return self.law.realization().memory

    def runtime_controller(self, *, torque_limit: float | None, sample_time: float | None = None,
                           **_) -> StateSpaceController:
        """A fresh runtime controller of the law (the velocity source and observer do not apply: it reads angles)."""
        if sample_time is not None and sample_time != self.law.sample_time:
            raise SpecError("sample_time", sample_time, f"the law's own period {self.law.sample_time:g} s "
                                                        f"(a user's law runs at the period it was made for)")
        return StateSpaceController(self.law, torque_limit=torque_limit)

    def to_statespace(self):
        """The law as a python-control ``StateSpace``."""
        return self.law.to_statespace()

    def to_dict(self) -> dict:
        """The ``controllers.json`` entry: the law, its loop certificate, ``certified`` (never: no design model)."""
        from twin.design.design_set import design_checks, is_certified

        return {"name": self.name, **self.law.to_dict(), "state_names": list(self.state_names), "objective": None,
                "solver_status": "not run (a user's law)", "certificate": None,
                "certified": is_certified(design_checks(self)),
                "loop_certificate": None if self.loop_certificate is None else self.loop_certificate.to_dict()}


def law_certificate(scenario: Scenario, law: StateSpaceLaw) -> LoopCertificate:
    """The loop certificate of ``law`` on the scenario's dense grid, with and without the friction."""
    points, ops = dense_grid(scenario), operating_points(scenario)
    realization = law.realization()
    return certify_realization(
        law_at=lambda speeds: realization, observer="none", sample_time=law.sample_time, velocity="angles",
        operating_points=ops, plants={op.name: [linearized_plant(scenario.plant, c, op.speeds) for c in points]
                                      for op in ops},
        friction_free=[linearized_plant(scenario.plant, c, None) for c in points],
        min_decay_rate=scenario.design.loop.min_decay_rate)


def loop_statespace(scenario: Scenario, design, case, *, friction: bool = True):
    """The sampled loop of ``design`` (a design, a stored one or a user's law) at ``case`` as python-control
    ``StateSpace``: the plant linearized at rest (with the friction's pre-sliding spring, or without the
    friction), the law as it runs with the scenario's velocity source; reference in, ``theta_l`` and torque out."""
    from controllers.export import closed_loop_statespace
    from controllers.runtime import VelocitySource, linear_realization

    if isinstance(design, UserDesign):
        law = design.law.realization()
    else:
        velocity = VelocitySource.ESTIMATED if scenario.effects.encoder_quantization else VelocitySource.EXACT
        law = linear_realization(design.runtime_controller(torque_limit=None, velocity=velocity))
    plant = linearized_plant(scenario.plant, case, (0.0, 0.0) if friction else None)
    return closed_loop_statespace(plant, law, design.sample_time)


def refused(where: str, field: str, value, expected: str) -> ParameterError:
    """The one line that refuses a user's law: ``where`` (its name, or the file and its name), the field."""
    return ParameterError(f"{where}.{field}", value, expected)


def checked_law(scenario: Scenario, name: str, law: StateSpaceLaw, *, where: str, allow_uncertified: bool,
                stored: bool = False, stored_certificate=None) -> UserDesign:
    """``law`` as a :class:`UserDesign`, its loop certificate computed; refused if the loop is not stable."""
    from twin.design.stored_designs import ALLOW_OPTION, disagreement

    if abs(law.sample_time - scenario.control_period) > 1e-12 * scenario.control_period:
        raise refused(where, "sample_time", law.sample_time,
                      f"the scenario's control_period = {scenario.control_period:g} s")
    loop = law_certificate(scenario, law)
    why = disagreement(stored_certificate, loop)
    design = UserDesign(name, law, loop, stored=stored, disagreement=why)
    if allow_uncertified:
        return design
    failing = [c for c in loop.checks if c.friction and not c.ok]
    if failing:
        worst = max(failing, key=lambda c: c.spectral_radius)
        raise refused(where, "loop_certificate", f"sampled spectral radius {worst.spectral_radius:.6g} at "
                                                 f"{worst.worst_point}",
                      f"a loop certified stable with the plant's friction (at {worst.operating_point}, delay "
                      f"{worst.delay}: the radius must be <= {loop.radius_bound:.6g}); {ALLOW_OPTION} runs it "
                      f"flagged as not certified")
    if why is not None:
        raise refused(where, "loop_certificate", "the stored certificate",
                      f"the certificate recomputed from the stored law ({why}); {ALLOW_OPTION} runs it "
                      f"flagged as not certified")
    return design


def user_design(scenario: Scenario, name: str, system, *, inputs: Sequence[str] | None = None,
                allow_uncertified: bool = False) -> UserDesign:
    """A user's law ``system`` (a python-control ``StateSpace`` or ``(A, B, C, D)``) checked for ``scenario``.

    Raises
    ------
    ParameterError
        ``<name>.<field>``: wrong sizes or names, a sample time that is not
        the control period, a loop not certified stable (unless ``allow_uncertified``).
    """
    if not isinstance(name, str) or not name.isidentifier():
        raise ParameterError("name", name, "a name made of letters, digits and underscores")
    try:
        law = law_from_statespace(system, sample_time=scenario.control_period, inputs=inputs)
    except SpecError as err:
        raise refused(name, err.name, err.value, err.expected) from None
    return checked_law(scenario, name, law, where=name, allow_uncertified=allow_uncertified)


def load_user_entry(path, name: str, entry: dict, scenario: Scenario, *, allow_uncertified: bool) -> UserDesign:
    """The user's law of a ``controllers.json`` entry (``"law": "state_space"``), checked like a stored design."""
    from twin.design.stored_designs import DESIGN_OPTION

    where = f"{DESIGN_OPTION} {path}: {name}"
    try:
        law = StateSpaceLaw.from_dict(entry)
    except SpecError as err:
        raise refused(where, err.name, err.value, err.expected) from None
    return checked_law(scenario, name, law, where=where, allow_uncertified=allow_uncertified, stored=True,
                       stored_certificate=entry.get("loop_certificate"))
