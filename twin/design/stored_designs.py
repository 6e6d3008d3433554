"""Designs read back from a ``controllers.json``: ``--design DIR/controllers.json``.

A :class:`StoredDesign` runs exactly the law that was written (its gains, its
sample time, its bristle-filter poles and velocity filter), so a run from a
stored design is bit-identical to a run from the design that wrote it. It is
checked against the scenario before anything runs: the state names must be
those of the named design, the sample time the scenario's control period, a
friction design's bristle poles the scenario's linearization gains; anything
else is refused with one line naming the file, the design and the field (exit
code 2 on the command line).

The stored certificates are checked, not trusted: the loop certificate is
recomputed from the stored gains and settings
(:func:`twin.design.loop_models.loop_certificate`). A design whose loop, with
the plant's friction, is not certified stable is refused (the design, the
check, the spectral radius), and so is a stored loop certificate that
disagrees with the recomputed one; ``allow_uncertified`` (``--allow-uncertified``)
runs either, flagged as not certified (:mod:`twin.design.design_set`). The
design-model certificate is not recomputed: its check is "not run" (the
file's word shown beside it), so a stored design is never "certified".
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from controllers.augmentation import servo_state_names
from controllers.design import runtime_controller_from_dict
from controllers.errors import SpecError
from controllers.linear_law import LAW
from controllers.loop_certificate import LoopCertificate
from controllers.registry import controller_kind, controller_names, default_names
from controllers.runtime import BristleCurve, RuntimeController, VelocitySource
from twin.design.loop_models import loop_certificate
from twin.errors import ParameterError
from twin.scenario import Scenario

DESIGN_OPTION = "--design"
ALLOW_OPTION = "--allow-uncertified"
RADIUS_RTOL = 1e-6  # a stored spectral radius this close to the recomputed one agrees with it


@dataclass(frozen=True)
class StoredCertificate:
    """The design-model certificate as the file records it (``ok`` and its failures; not recomputed)."""

    ok: bool
    failures: tuple[str, ...]


@dataclass(frozen=True, eq=False)
class StoredDesign:
    """One ``controllers.json`` entry, runnable like a :class:`~controllers.design.Design`."""

    name: str
    entry: dict
    loop_certificate: LoopCertificate | None = None  # recomputed from the stored gains
    disagreement: str | None = None  # how the stored loop certificate disagrees with the recomputed one
    stored = True

    @property
    def certificate(self) -> StoredCertificate | None:
        cert = self.entry.get("certificate")
        if not isinstance(cert, dict) or not isinstance(cert.get("ok"), bool):
            return None
        return StoredCertificate(cert["ok"], tuple(str(f) for f in cert.get("failures", ())))

    @property
    def spec(self) -> dict:
        return self.entry.get("spec") or {}

    @property
    def bristle_poles(self) -> tuple[float, float] | None:
        poles = self.entry.get("bristle_poles")
        return None if poles is None else tuple(float(p) for p in poles)

    @property
    def velocity_filter_time_constant(self) -> float:
        return float(self.entry.get("velocity_filter_time_constant", 0.0))

    @property
    def state_names(self) -> tuple[str, ...]:
        return tuple(self.entry["state_names"])

    @property
    def K(self) -> np.ndarray:
        return np.asarray(self.entry["K"], dtype=float).ravel()

    @property
    def sample_time(self) -> float:
        return float(self.entry["sample_time"])

    @property
    def bound_name(self) -> str:
        return self.entry.get("objective", "gamma")

    @property
    def bound(self) -> float:
        return self.entry.get(self.bound_name)

    def runtime_controller(self, *, torque_limit: float | None,
                           velocity: VelocitySource | str = VelocitySource.ESTIMATED,
                           sample_time: float | None = None, anti_windup: bool = True,
                           bristle_friction: Sequence[BristleCurve] | None = None) -> RuntimeController:
        """A fresh runtime controller of this entry (:func:`controllers.design.runtime_controller_from_dict`)."""
        return runtime_controller_from_dict(self.entry, torque_limit=torque_limit, velocity=velocity,
                                            sample_time=sample_time, anti_windup=anti_windup,
                                            bristle_friction=bristle_friction)

    def to_dict(self) -> dict:
        """The entry as it was read, its loop certificate and ``certified`` the recomputed ones."""
        if self.loop_certificate is None:
            return self.entry
        from twin.design.design_set import design_checks, is_certified

        return {**self.entry, "certified": is_certified(design_checks(self)),
                "loop_certificate": self.loop_certificate.to_dict()}


def disagreement(stored, recomputed: LoopCertificate) -> str | None:
    """How the stored loop certificate ``stored`` (a dict or ``None``) differs from ``recomputed``."""
    if stored is None:
        return None
    if not isinstance(stored, dict) or stored.get("ok") is not recomputed.ok:
        got = stored.get("ok") if isinstance(stored, dict) else stored
        return f"the file says ok = {got}, the recomputed certificate ok = {recomputed.ok}"
    same = all(stored.get(k) == v for k, v in (("points", recomputed.points), ("velocity", recomputed.velocity),
                                               ("min_decay_rate", recomputed.min_decay_rate)))
    if not same:
        return None  # made with other settings: only its verdict is comparable
    radii = {(c.get("observer"), c.get("operating_point"), c.get("friction"), c.get("delay")): c.get("spectral_radius")
             for c in stored.get("checks", ()) if isinstance(c, dict)}
    for c in recomputed.checks:
        got = radii.get((c.observer, c.operating_point, c.friction, c.delay))
        if not isinstance(got, (int, float)) or not math.isclose(got, c.spectral_radius, rel_tol=RADIUS_RTOL):
            return (f"the file's spectral radius {got} ({'with' if c.friction else 'without'} friction at "
                    f"{c.operating_point}, delay {c.delay}), recomputed {c.spectral_radius:.6g}")
    return None


def checked(path, design: StoredDesign, scenario: Scenario, *, allow_uncertified: bool) -> StoredDesign:
    """``design`` with its loop certificate recomputed; refused if its loop is not certified stable.

    Raises
    ------
    ParameterError
        ``--design FILE: NAME.loop_certificate``: the loop with the plant's
        friction fails its bound (the check and the spectral radius), or the
        stored certificate disagrees with the recomputed one; not raised with
        ``allow_uncertified``.
    """
    loop = loop_certificate(scenario, design)
    out = StoredDesign(design.name, design.entry, loop, disagreement(design.entry.get("loop_certificate"), loop))
    if allow_uncertified:
        return out
    failing = [c for c in loop.checks if c.friction and not c.ok]
    if failing:
        worst = max(failing, key=lambda c: c.spectral_radius)
        raise _refuse(path, f"{design.name}.loop_certificate",
                      f"sampled spectral radius {worst.spectral_radius:.6g} at {worst.worst_point}",
                      f"a loop certified stable with the plant's friction (at {worst.operating_point}, delay "
                      f"{worst.delay}: the radius must be <= {loop.radius_bound:.6g}, recomputed from the stored "
                      f"gains); {ALLOW_OPTION} runs it flagged as not certified")
    if out.disagreement is not None:
        raise _refuse(path, f"{design.name}.loop_certificate", "the stored certificate",
                      f"the certificate recomputed from the stored gains ({out.disagreement}); "
                      f"{ALLOW_OPTION} runs it flagged as not certified")
    return out


def _refuse(path, field: str, value, expected: str) -> ParameterError:
    return ParameterError(f"{DESIGN_OPTION} {path}: {field}", value, expected)


def _is_number(x) -> bool:
    return not isinstance(x, bool) and isinstance(x, (int, float)) and math.isfinite(x)


def _check_numbers(path, name: str, entry: dict) -> None:
    """The entry's gains, ``spec.W_e`` and velocity filter are finite numbers (one line naming the field if not)."""
    K = entry.get("K")
    rows = K if isinstance(K, list) and all(isinstance(r, list) for r in K) else [K]
    if not all(isinstance(r, list) and r and all(_is_number(k) for k in r) for r in rows):
        raise _refuse(path, f"{name}.K", K, "a list of finite gains, one per state ([[k1, k2, ...]])")
    spec = entry.get("spec")
    if not isinstance(spec, dict):
        raise _refuse(path, f"{name}.spec", None if spec is None else type(spec).__name__,
                      "the design's specification, an object with its W_e")
    if not _is_number(spec.get("W_e")) or spec["W_e"] <= 0:
        raise _refuse(path, f"{name}.spec.W_e", spec.get("W_e"), "the tracking weight, a finite number > 0")
    tau = entry.get("velocity_filter_time_constant", 0.0)
    if not _is_number(tau) or tau < 0:
        raise _refuse(path, f"{name}.velocity_filter_time_constant", tau, "a finite time constant >= 0 s")


def load_designs(path: str | Path, scenario: Scenario, *, names: Sequence[str] | None = None,
                 allow_uncertified: bool = False) -> dict[str, StoredDesign]:
    """The designs of ``path`` (a ``controllers.json``), checked against ``scenario``.

    Parameters
    ----------
    names
        The designs needed (the registry's default controllers by default);
        each must be in the file.
    allow_uncertified
        Run a design whose recomputed loop certificate fails, or disagrees
        with the stored one (:func:`checked`), instead of refusing it.

    Raises
    ------
    ParameterError
        A missing or unreadable file, a missing design, or state names, sample
        time or bristle poles that do not fit the scenario; a loop that is
        not certified (:func:`checked`).
    """
    path = Path(path)
    try:
        data = json.loads(path.read_text())
    except FileNotFoundError:
        raise ParameterError(DESIGN_OPTION, str(path), "an existing controllers.json") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
        raise ParameterError(DESIGN_OPTION, str(path), f"a readable controllers.json ({err})") from None
    if not isinstance(data, dict):
        raise ParameterError(DESIGN_OPTION, str(path), "a JSON object with one entry per design")
    out = {}
    for name in default_names() if names is None else names:
        entry = data.get(name)
        if not isinstance(entry, dict):
            raise _refuse(path, name, None if entry is None else type(entry).__name__,
                          f"an entry for design {name!r} (the file has {', '.join(map(str, data)) or 'none'})")
        if entry.get("law") == LAW:  # a user's own linear law (twin.design.user_designs)
            from twin.design.user_designs import load_user_entry

            out[name] = load_user_entry(path, name, entry, scenario, allow_uncertified=allow_uncertified)
            continue
        if name not in controller_names():
            raise _refuse(path, name, name, "a registered controller (" + ", ".join(controller_names())
                          + ') or a user\'s law ("law": "state_space")')
        kind = controller_kind(name)
        expected = servo_state_names(kind.plant_states)
        if tuple(entry.get("state_names", ())) != expected:
            raise _refuse(path, f"{name}.state_names", entry.get("state_names"),
                          f"{list(expected)}, the states of {name} in this scenario")
        T = entry.get("sample_time")
        if (isinstance(T, bool) or not isinstance(T, (int, float))
                or not math.isclose(T, scenario.control_period, rel_tol=1e-12, abs_tol=0.0)):
            raise _refuse(path, f"{name}.sample_time", T,
                          f"the scenario's control_period = {scenario.control_period:g} s")
        if kind.friction_states:
            poles = (scenario.plant.linearization_gain_drive, scenario.plant.linearization_gain_load)
            got = entry.get("bristle_poles")
            if (not isinstance(got, list) or len(got) != 2
                    or not all(math.isclose(a, b, rel_tol=1e-9) for a, b in zip(got, poles))):
                raise _refuse(path, f"{name}.bristle_poles", got,
                              f"the scenario's linearization gains {[round(p, 6) for p in poles]} 1/s")
        _check_numbers(path, name, entry)
        design = StoredDesign(name=name, entry=entry)
        try:
            design.runtime_controller(torque_limit=None)  # the gains and the rest, checked by the law itself
        except SpecError as err:
            raise _refuse(path, f"{name}.{err.name}", err.value, err.expected) from None
        out[name] = checked(path, design, scenario, allow_uncertified=allow_uncertified)
    return out
