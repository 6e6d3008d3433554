"""Designs read back from a ``controllers.json``: ``--design DIR/controllers.json``.

A :class:`StoredDesign` runs exactly the law that was written (its gains, its
sample time, its bristle-filter poles and velocity filter), so a run from a
stored design is bit-identical to a run from the design that wrote it. It is
checked against the scenario before anything runs: the state names must be
those of the named design, the sample time the scenario's control period, a
friction design's bristle poles the scenario's linearization gains; anything
else is refused with one line naming the file, the design and the field (exit
code 2 on the command line).
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from controllers.augmentation import servo_state_names
from controllers.design import DESIGNS, HINF, runtime_controller_from_dict
from controllers.errors import SpecError
from controllers.runtime import FRICTION_NAMES, RIGID_NAMES, BristleCurve, RuntimeController, VelocitySource
from twin.errors import ParameterError
from twin.scenario import Scenario

DESIGN_OPTION = "--design"


@dataclass(frozen=True, eq=False)
class StoredDesign:
    """One ``controllers.json`` entry, runnable like a :class:`~controllers.design.Design`."""

    name: str
    entry: dict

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
        """The entry as it was read (written back unchanged)."""
        return self.entry


def _refuse(path, field: str, value, expected: str) -> ParameterError:
    return ParameterError(f"{DESIGN_OPTION} {path}: {field}", value, expected)


def load_designs(path: str | Path, scenario: Scenario, *,
                 names: Sequence[str] | None = None) -> dict[str, StoredDesign]:
    """The designs of ``path`` (a ``controllers.json``), checked against ``scenario``.

    Parameters
    ----------
    names
        The designs needed (all of :data:`~controllers.design.DESIGNS` by
        default); each must be in the file.

    Raises
    ------
    ParameterError
        A missing or unreadable file, a missing design, or state names, sample
        time or bristle poles that do not fit the scenario.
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
    for name in DESIGNS if names is None else names:
        entry = data.get(name)
        if not isinstance(entry, dict):
            raise _refuse(path, name, None if entry is None else type(entry).__name__,
                          f"an entry for design {name!r} (the file has {', '.join(map(str, data)) or 'none'})")
        expected = servo_state_names((*RIGID_NAMES, *FRICTION_NAMES) if name == HINF else RIGID_NAMES)
        if tuple(entry.get("state_names", ())) != expected:
            raise _refuse(path, f"{name}.state_names", entry.get("state_names"),
                          f"{list(expected)}, the states of {name} in this scenario")
        T = entry.get("sample_time")
        if (isinstance(T, bool) or not isinstance(T, (int, float))
                or not math.isclose(T, scenario.control_period, rel_tol=1e-12, abs_tol=0.0)):
            raise _refuse(path, f"{name}.sample_time", T,
                          f"the scenario's control_period = {scenario.control_period:g} s")
        if name == HINF:
            poles = (scenario.plant.linearization_gain_drive, scenario.plant.linearization_gain_load)
            got = entry.get("bristle_poles")
            if (not isinstance(got, list) or len(got) != 2
                    or not all(math.isclose(a, b, rel_tol=1e-9) for a, b in zip(got, poles))):
                raise _refuse(path, f"{name}.bristle_poles", got,
                              f"the scenario's linearization gains {[round(p, 6) for p in poles]} 1/s")
        design = StoredDesign(name=name, entry=entry)
        try:
            design.runtime_controller(torque_limit=None)  # the gains and the rest, checked by the law itself
        except SpecError as err:
            raise _refuse(path, f"{name}.{err.name}", err.value, err.expected) from None
        out[name] = design
    return out
