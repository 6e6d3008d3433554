"""Physical parameters of the belt-drive servo: one source of truth for every number.

Every field carries its unit and its source in ``metadata``. Sources:

- *paper*: *Robust Control of Belt Drive System with Backlash and Friction* (docs/model.md);
- *ECP 220*: the ECP Model 220 industrial plant emulator lab template
  (``plant_220.m``, reproduced in several public course repositories);
- *assumed*: no published value was found; the value is a documented choice.

Angles are in rad at the shaft named; torques in N m at the disc named.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

from twin.errors import (ParameterError, require_finite, require_nonnegative, require_positive,
                         require_range)


def _p(default, unit: str, source: str, doc: str):
    """A dataclass field with its unit, source and description in ``metadata``."""
    return field(default=default, metadata={"unit": unit, "source": source, "doc": doc})


@dataclass(frozen=True)
class Transmission:
    """Tooth counts of the two belt stages; the gear ratios derive from them."""

    teeth_drive_pinion: int = _p(12, "teeth", "ECP 220 default", "pinion on the drive disc shaft")
    teeth_idler_bottom: int = _p(24, "teeth", "ECP 220 default", "idler pulley driven by the pinion")
    teeth_idler_top: int = _p(36, "teeth", "ECP 220 default", "idler pulley driving the load belt")
    teeth_load: int = _p(72, "teeth", "ECP 220 default", "pulley on the load disc shaft")

    def __post_init__(self):
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, int) or value <= 0:
                raise ParameterError(f.name, value, "a whole number of teeth > 0")

    @property
    def g_di(self) -> float:
        """Drive-to-idler ratio: drive angle per idler angle (2 for 24/12)."""
        return self.teeth_idler_bottom / self.teeth_drive_pinion

    @property
    def g_il(self) -> float:
        """Idler-to-load ratio: idler angle per load angle (2 for 72/36)."""
        return self.teeth_load / self.teeth_idler_top

    @property
    def g_dl(self) -> float:
        """Drive-to-load ratio ``g_di * g_il``: drive angle per load angle (4)."""
        return self.g_di * self.g_il


@dataclass(frozen=True)
class LuGre:
    """LuGre friction on one disc (eq. 17-19), rotational units.

    ``g(v) = F_c + (F_s - F_c) exp(-|v / v_s|^n)``; ``z' = v - sigma0 |v| z / g(v)``;
    friction torque ``sigma0 z + sigma1 z'`` (the viscous part is the disc's ``c``).
    """

    sigma0: float = _p(10.0, "N m/rad", "assumed", "bristle stiffness")
    sigma1: float = _p(0.01, "N m s/rad", "assumed", "bristle damping")
    coulomb: float = _p(0.01, "N m", "assumed", "Coulomb friction torque F_c")
    static: float = _p(0.015, "N m", "assumed", "static (breakaway) friction torque F_s")
    stribeck_velocity: float = _p(0.02, "rad/s", "assumed", "Stribeck velocity v_s")
    stribeck_exponent: float = _p(
        2.0, "1", "assumed (paper eq. 19: 1; MuJoCo's native LuGre: 2)",
        "exponent n of the Stribeck curve",
    )

    def __post_init__(self):
        require_positive("sigma0", self.sigma0)
        require_nonnegative("sigma1", self.sigma1)
        require_positive("coulomb", self.coulomb)
        require_positive("static", self.static)
        if self.static < self.coulomb:
            raise ParameterError("static", self.static, f"F_s >= F_c = {self.coulomb}")
        require_positive("stribeck_velocity", self.stribeck_velocity)
        require_positive("stribeck_exponent", self.stribeck_exponent)

    def linearization_gain(self, mean_speed: float) -> float:
        """``a = sigma0 |v_avg| / F_c`` (1/s): the pole of the linear bristle lag ``z' = v - a z`` (eq. 21-23)."""
        return self.sigma0 * abs(mean_speed) / self.coulomb


def _load_lugre() -> LuGre:
    return LuGre(sigma0=50.0, sigma1=0.05, coulomb=0.05, static=0.07, stribeck_velocity=0.02)


@dataclass(frozen=True)
class PlantParams:
    """The belt-drive servo's nominal parameters (docs/model.md).

    The inertias of the two discs are not here: they vary over the
    :class:`InertiaBox` and each run picks an :class:`InertiaCase`.
    """

    transmission: Transmission = field(default_factory=Transmission)
    J_idler_bottom: float = _p(8e-6, "kg m^2", "ECP 220", "24-tooth idler pulley")
    J_idler_top: float = _p(3.8e-5, "kg m^2", "ECP 220", "36-tooth idler pulley")
    J_idler_backlash: float = _p(3.1e-5, "kg m^2", "ECP 220", "backlash mechanism on the idler")
    K_L: float = _p(8.45, "N m/rad", "ECP 220", "idler-to-load belt stiffness on theta_d/g_dl - theta_l")
    c_belt: float = _p(0.017, "N m s/rad", "ECP 220", "idler-to-load belt damping c_12 (twin only)")
    K_drive_belt: float = _p(
        200.0, "N m/rad", "assumed (stiff: short 12T-24T belt)",
        "drive-to-idler belt stiffness on theta_d/g_di - theta_idler, idler side",
    )
    c_drive_belt: float = _p(
        0.01, "N m s/rad", "assumed", "drive-to-idler belt damping, idler side"
    )
    c_d: float = _p(0.004, "N m s/rad", "ECP 220", "viscous friction of the drive disc")
    c_l: float = _p(0.05, "N m s/rad", "ECP 220", "viscous friction of the load disc")
    backlash: float = _p(0.021, "rad", "paper (1.2 deg, measured)", "backlash half-width alpha, load side (eq. 11)")
    backlash_timeconst: float = _p(
        5e-4, "s", "assumed (no published value; the stop's contact time constant, MuJoCo solreflimit)",
        "time constant of the backlash stop at the twin's slack hinge: a property of the stop, "
        "independent of the physics step (a step that cannot resolve it is refused, twin.scenario.integration)",
    )
    backlash_restitution: float = _p(
        math.exp(-2.0), "1",
        "assumed (critically damped stop, e = e^-2 = 0.135: nearly plastic; a steel tooth stop would "
        "have 0.5-0.9, assets/README.md)",
        "coefficient of restitution of a free impact at the stop (twin.plant.contact: sets solreflimit's "
        "damping ratio)",
    )
    backlash_impedance: float = _p(
        0.99, "1", "assumed (MuJoCo solimplimit, constant d)",
        "impedance d of the backlash contact, in [1e-4, 0.9999]",
    )
    lugre_drive: LuGre = field(default_factory=LuGre)
    lugre_load: LuGre = field(default_factory=_load_lugre)
    mean_speed_drive: float = _p(0.1012, "rad/s", "paper 2.4", "|omega_d| of the LuGre linearization")
    mean_speed_load: float = _p(0.16548, "rad/s", "paper 2.4", "|omega_l| of the LuGre linearization")
    torque_limit: float = _p(0.5, "N m", "assumed", "motor torque limit at the drive disc")
    encoder_counts: int = _p(16000, "counts/rev", "ECP 220", "resolution of both encoders")

    def __post_init__(self):
        for name in ("J_idler_bottom", "J_idler_top", "J_idler_backlash", "K_L",
                     "K_drive_belt", "torque_limit", "mean_speed_drive", "mean_speed_load"):
            require_positive(name, getattr(self, name))
        for name in ("c_belt", "c_drive_belt", "c_d", "c_l", "backlash"):
            require_nonnegative(name, getattr(self, name))
        require_positive("backlash_timeconst", self.backlash_timeconst)
        require_finite("backlash_restitution", self.backlash_restitution)
        if not 0.0 < self.backlash_restitution < 1.0:
            raise ParameterError("backlash_restitution", self.backlash_restitution, "a number in (0, 1)")
        require_finite("backlash_impedance", self.backlash_impedance)
        if not 1e-4 <= self.backlash_impedance <= 0.9999:  # MuJoCo's [mjMINIMP, mjMAXIMP]
            raise ParameterError("backlash_impedance", self.backlash_impedance, "a number in [1e-4, 0.9999]")
        counts = self.encoder_counts
        if isinstance(counts, bool) or not isinstance(counts, int) or counts <= 0:
            raise ParameterError("encoder_counts", counts, "a whole number of counts > 0")

    @property
    def J_idler(self) -> float:
        """Whole idler assembly inertia, kg m^2 (7.7e-5)."""
        return self.J_idler_bottom + self.J_idler_top + self.J_idler_backlash

    @property
    def J_idler_reflected(self) -> float:
        """Idler inertia reflected to the drive shaft, ``J_p / g_di^2`` (corrected eq. 6)."""
        return self.J_idler / self.transmission.g_di**2

    @property
    def encoder_resolution(self) -> float:
        """One encoder count in rad."""
        return 2.0 * math.pi / self.encoder_counts

    @property
    def linearization_gain_drive(self) -> float:
        """``sigma0 * |omega_d| / F_c`` of eq. 22-23 on the drive, 1/s."""
        return self.lugre_drive.linearization_gain(self.mean_speed_drive)

    @property
    def linearization_gain_load(self) -> float:
        """``sigma0 * |omega_l| / F_c`` of eq. 22-23 on the load, 1/s."""
        return self.lugre_load.linearization_gain(self.mean_speed_load)


@dataclass(frozen=True)
class InertiaCase:
    """One point of the inertia box: the inertias a run is made with."""

    name: str
    J_d_star: float  # kg m^2, drive disc with the idler reflected (eq. 6)
    J_l: float  # kg m^2, load disc

    def __post_init__(self):
        if not isinstance(self.name, str) or not self.name or "/" in self.name:
            raise ParameterError("name", self.name, "a non-empty case name without '/'")
        require_positive("J_d_star", self.J_d_star)
        require_positive("J_l", self.J_l)


@dataclass(frozen=True)
class InertiaBox:
    """The uncertainty box of eq. 29-30 and its four vertices (eq. 31)."""

    J_d_star: tuple[float, float] = _p((4.0e-4, 9.8e-4), "kg m^2", "paper eq. 29", "range of J_d*")
    J_l: tuple[float, float] = _p((6.5e-3, 8.5e-3), "kg m^2", "paper eq. 30", "range of J_l")

    def __post_init__(self):
        require_range("J_d_star", self.J_d_star)
        require_range("J_l", self.J_l)
        object.__setattr__(self, "J_d_star", tuple(float(v) for v in self.J_d_star))
        object.__setattr__(self, "J_l", tuple(float(v) for v in self.J_l))

    def vertices(self) -> tuple[InertiaCase, ...]:
        """The four corners in the order of eq. 31 (``vertex1`` .. ``vertex4``)."""
        (dmin, dmax), (lmin, lmax) = self.J_d_star, self.J_l
        corners = ((dmin, lmin), (dmax, lmin), (dmin, lmax), (dmax, lmax))
        return tuple(InertiaCase(f"vertex{i + 1}", d, l) for i, (d, l) in enumerate(corners))

    def paper_case(self) -> InertiaCase:
        """The paper's simulation condition (section 4): both inertias at their minimum, ``vertex1``."""
        return self.vertices()[0]

    def cases(self) -> tuple[InertiaCase, ...]:
        """The cases every command runs, each once: ``vertex1`` (the paper's case) .. ``vertex4``."""
        return self.vertices()

    def label(self, name: str) -> str:
        """``vertex1 (the paper's case)`` for the paper's case, the name itself otherwise."""
        return f"{name} (the paper's case)" if name == self.paper_case().name else name

    def case(self, name: str) -> InertiaCase:
        """The case called ``name``; :class:`ParameterError` for an unknown one."""
        for c in self.cases():
            if c.name == name:
                return c
        hint = (f" (the paper's case, both inertias at their minimum, is {self.paper_case().name}; "
                "there is no separate nominal case)") if name == "nominal" else ""
        raise ParameterError("case", name, "one of " + ", ".join(c.name for c in self.cases()) + hint)

    def contains(self, J_d_star: float, J_l: float) -> bool:
        """Whether ``(J_d_star, J_l)`` lies in the closed box."""
        return (self.J_d_star[0] <= J_d_star <= self.J_d_star[1]
                and self.J_l[0] <= J_l <= self.J_l[1])
