"""The twin's parameters a calibration fits, as coordinates of the fit and as scenario values.

Each fitted parameter is a field of the scenario: ``plant.<name>`` (``K_L``,
``c_belt``, ``backlash``, ``c_d``, ``c_l``, ``lugre_drive.coulomb``, ...) or,
for ``J_l``, the bound of ``box.J_l`` that defines the inertia case the log
was recorded at (the lower bound for ``vertex1``, the paper's case, and ``vertex2``;
the upper for ``vertex3``, ``vertex4``). A candidate is turned into a
:class:`~twin.scenario.Scenario` and the twin built from it by
:func:`twin.plant.builder.build_scenario_twin`: every fitted value reaches the model
through the same builder, into the same MJCF element, as the scenario's own value.

Coordinates of the fit (all of order one, so one finite-difference step
suits every parameter): a parameter's value divided by its prior, except the
static friction level, whose coordinate is its excess over the Coulomb level
divided by the prior static level, ``(F_s - F_c) / F_s,prior >= 0``, so that
``F_s >= F_c`` holds at every candidate. Values are an affine function of the
coordinates, ``v = A x + b``; the covariance of the values is ``A S A^T``.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from twin.errors import ParameterError
from twin.scenario import Scenario
from twin.scenario.parameters import PlantParams

UNITS = {"K_L": "N m/rad", "c_belt": "N m s/rad", "backlash": "rad", "c_d": "N m s/rad",
         "c_l": "N m s/rad", "coulomb": "N m", "static": "N m", "stribeck_velocity": "rad/s",
         "sigma0": "N m/rad", "J_l": "kg m^2"}


def unit_of(name: str) -> str:
    """Unit of the fittable parameter ``name``."""
    return UNITS[name.rsplit(".", 1)[-1]]


def scenario_path(name: str) -> str:
    """Where ``name`` lives in the scenario file (``plant.K_L``, ``box.J_l``)."""
    return "box.J_l" if name == "J_l" else f"plant.{name}"


def _plant_value(plant: PlantParams, name: str) -> float:
    obj = plant
    for part in name.split("."):
        obj = getattr(obj, part)
    return float(obj)


def with_plant_values(plant: PlantParams, values: dict[str, float]) -> PlantParams:
    """``plant`` with ``values`` (``K_L``, ``lugre_load.coulomb``, ...: SI) written in."""
    top, nested = {}, {}
    for name, v in values.items():
        if "." in name:
            disc, field = name.split(".")
            nested.setdefault(disc, {})[field] = v
        else:
            top[name] = v
    for disc, fields in nested.items():
        top[disc] = dataclasses.replace(getattr(plant, disc), **fields)
    return dataclasses.replace(plant, **top)


@dataclass(frozen=True, eq=False)
class ParameterMap:
    """The fitted parameters of one calibration: names, prior, coordinates, bounds.

    Build with :meth:`create`. ``names`` in :data:`~twin.scenario.calibration_settings.FITTABLE`
    order; ``x0`` the prior's coordinates; ``lower``/``upper`` their bounds.
    """

    prior: Scenario
    case: str
    names: tuple[str, ...]
    prior_values: np.ndarray
    x0: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    A: np.ndarray
    b: np.ndarray
    J_l_bound: int  # which bound of box.J_l the case's J_l is (0 or 1); -1 when J_l is not fitted

    @classmethod
    def create(cls, prior: Scenario, *, case: str, names) -> "ParameterMap":
        """The map for fitting ``names`` of ``prior`` at inertia ``case``.

        Raises
        ------
        ParameterError
            An unknown case, or a prior value of 0 for a parameter fitted as a scale.
        """
        from twin.scenario.calibration_settings import FITTABLE, check_parameter_names

        names = check_parameter_names("--parameters", names)
        names = tuple(n for n in FITTABLE if n in names)
        inertia = prior.box.case(case)
        J_l_bound = -1
        if "J_l" in names:
            J_l_bound = 0 if inertia.J_l == prior.box.J_l[0] else 1
        factor = prior.calibration.bound_factor
        n = len(names)
        prior_values = np.array([cls._value(prior, nm, inertia.J_l) for nm in names])
        x0, lower, upper = np.ones(n), np.full(n, 1.0 / factor), np.full(n, factor)
        A, b = np.zeros((n, n)), np.zeros(n)
        for i, nm in enumerate(names):
            if nm.endswith(".static"):
                disc = nm.split(".")[0]
                coulomb = f"{disc}.coulomb"
                c_prior = _plant_value(prior.plant, coulomb)
                x0[i] = (prior_values[i] - c_prior) / prior_values[i]
                lower[i], upper[i] = 0.0, factor
                A[i, i] = prior_values[i]
                if coulomb in names:
                    A[i, names.index(coulomb)] = c_prior
                else:
                    b[i] = c_prior
                continue
            if not prior_values[i] > 0:
                raise ParameterError(scenario_path(nm), prior_values[i],
                                     "a prior value > 0 to calibrate (it is fitted as a multiple of the prior)")
            A[i, i] = prior_values[i]
            if nm == "J_l":
                other = prior.box.J_l[1 - J_l_bound]
                if J_l_bound == 0:
                    upper[i] = min(upper[i], other / prior_values[i])
                else:
                    lower[i] = max(lower[i], other / prior_values[i])
                if not lower[i] < upper[i]:
                    raise ParameterError("box.J_l", list(prior.box.J_l),
                                         "a box of non-zero width to fit J_l in")
        for a in (prior_values, x0, lower, upper, A, b):
            a.setflags(write=False)
        return cls(prior=prior, case=case, names=names, prior_values=prior_values, x0=x0,
                   lower=lower, upper=upper, A=A, b=b, J_l_bound=J_l_bound)

    @staticmethod
    def _value(scenario: Scenario, name: str, J_l: float) -> float:
        return float(J_l) if name == "J_l" else _plant_value(scenario.plant, name)

    def values(self, x) -> np.ndarray:
        """The parameter values (SI) at coordinates ``x``."""
        return self.A @ np.asarray(x, dtype=float) + self.b

    def coordinates(self, values) -> np.ndarray:
        """The coordinates of the parameter ``values`` (the inverse of :meth:`values`)."""
        return np.linalg.solve(self.A, np.asarray(values, dtype=float) - self.b)

    def scenario_at(self, x) -> Scenario:
        """The prior with the values at ``x`` written in (each where the scenario keeps it)."""
        return self.scenario_with(dict(zip(self.names, self.values(x).tolist())))

    def scenario_with(self, values: dict[str, float]) -> Scenario:
        """The prior with ``values`` (name -> SI value) written in."""
        plant_values = {k: v for k, v in values.items() if k != "J_l"}
        plant = with_plant_values(self.prior.plant, plant_values)
        box = self.prior.box
        if "J_l" in values:
            bounds = list(box.J_l)
            bounds[self.J_l_bound] = values["J_l"]
            box = dataclasses.replace(box, J_l=tuple(bounds))
        return dataclasses.replace(self.prior, plant=plant, box=box)

    def value_of(self, scenario: Scenario, name: str) -> float:
        """The value of ``name`` in ``scenario`` (at this map's case)."""
        return self._value(scenario, name, scenario.box.case(self.case).J_l)
