"""A certificate of the loop that runs: the runtime law on the plant linearized where it operates.

:mod:`controllers.certificate` checks a gain on the design model (the paper's
friction linearized at its mean speeds, eq. 22-23) with the eq. 22 filter as
the bristle estimator. This module certifies the law that is executed
(:class:`~controllers.runtime.RuntimeController`): its velocity estimate (the
backward difference and its low-pass), its bristle observer, its trapezoidal
integrator, all probed from the controller's own code
(:func:`~controllers.runtime.linear_realization`), on the plant linearized at
the operating points the loop actually visits:

- **rest** (``v = 0``, bristles relaxed): the plant's LuGre is the pre-sliding
  spring ``z' = v``, friction ``sigma0 z + sigma1 v``; the LuGre observer
  likewise integrates the angle increment (``phi = 1``, ``b = T``);
- **sliding** (steady sliding at a speed): ``dz' = b dv - a dz`` with
  ``a = sigma0 |v| / g(v)`` and ``b = v g'(v) / g(v)`` (the Stribeck slope);
  the observer's update linearized alike. The scenario's certificate uses rest
  alone (:mod:`twin.design.loop_models` says why: at the step's speed ``b`` is
  zero and the loop is the friction-free one; near the Stribeck speed steady
  sliding is no equilibrium of the position loop);
- with the paper's eq. 22 filter selected as the observer, the filter itself
  (it is linear) on the plant at either point.

Each is checked on every point the caller gives (the vertices and a dense grid
of the inertia box), with no computation delay and with a one-sample delay
(``u_k`` computed from the samples at ``k`` is applied over ``[t_{k+1},
t_{k+2})``), with the plant's friction and with it removed. The bound: the
sampled spectral radius must not exceed ``exp(-min_decay_rate T)``, a decay
of at least ``min_decay_rate`` 1/s (a stability test, not a robustness
margin: those are :mod:`controllers.margins`).

At rest the plant's bristle deflection and the observer's estimate each keep
a memory of where the disc stuck: ``z - theta`` is conserved (``l' M = l'``,
an eigenvalue exactly 1 that no input excites and that only offsets the
equilibrium, which the integrator absorbs). These exact invariants, those
that involve only the bristle states and the angles (the plant's ``z``,
``theta``; the observer's ``z_hat``, ``theta_prev``), are deflated (the
spectral radius is that of ``M`` on the invariant subspace ``{x : l' x =
0}``) and counted; any other eigenvalue at 1, a Jordan block included, still
fails.

A design that is stable with the friction but not without it is stable only
because it cancels the friction it models: :attr:`LoopCertificate.relies_on_friction`.

The certificate may carry the loop's robustness margins (disk, gain and
delay margins at the plant input, :mod:`controllers.margins`), computed for
final designs only (they cost about as much as the certificate).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING

import numpy as np

from controllers.errors import SpecError
from controllers.lti import zoh
from controllers.runtime import BristleCurve, LinearRealization, RuntimeController, VelocitySource, linear_realization

if TYPE_CHECKING:
    from controllers.margins import BoxMargins

INVARIANT_TOLERANCE = 1e-10  # singular value of (M - I)', relative, below which l' M = l' is an exact invariant
SUPPORT_TOLERANCE = 1e-6  # a unit invariant with less than this outside the bristle coordinates is theirs
_MEASURED = {"theta_d": 0, "theta_l": 1, "omega_d": 2, "omega_l": 3}


@dataclass(frozen=True)
class OperatingPoint:
    """Where the loop is linearized: ``speeds = (omega_d, omega_l)`` in rad/s (0: at rest)."""

    name: str
    speeds: tuple[float, float]


@dataclass(frozen=True, eq=False)
class LoopPlant:
    """The plant linearized at one point of the inertia box: ``x' = A x + B tau``.

    State ``[theta_d, theta_l, omega_d, omega_l]`` or with the bristle states
    ``[..., z_d, z_l]``; no integrator (the runtime law holds it).
    """

    name: str
    A: np.ndarray
    B: np.ndarray


def _stribeck(c: BristleCurve, v: float) -> tuple[float, float]:
    """``g(v)`` and ``g'(v)``."""
    s = abs(v / c.stribeck_velocity)
    e = math.exp(-s ** c.stribeck_exponent)
    g = c.coulomb + (c.static - c.coulomb) * e
    dg = 0.0 if v == 0 else (-(c.static - c.coulomb) * e * c.stribeck_exponent * s ** (c.stribeck_exponent - 1)
                             * math.copysign(1.0, v) / c.stribeck_velocity)
    return g, dg


def sliding_jacobian(curve: BristleCurve, speed: float) -> tuple[float, float]:
    """``(a, b)`` of ``dz' = b dv - a dz``: eq. 18 linearized at steady sliding at ``speed``.

    ``a = sigma0 |v| / g(v)``, ``b = v g'(v) / g(v)`` (< 0 at either sign); at rest ``(0, 1)``: ``z' = v``.
    """
    if speed == 0:
        return 0.0, 1.0
    g, dg = _stribeck(curve, speed)
    return curve.sigma0 * abs(speed) / g, speed * dg / g


def bristle_update(curve: BristleCurve, speed: float, T: float) -> tuple[float, float]:
    """``(phi, b)`` of :meth:`BristleCurve.advance` linearized at steady sliding at ``speed``.

    ``z_new = target + (z - target) E``, ``E = exp(-sigma0 |v| T / g)``,
    ``target = sgn(v) g / sigma0``: at ``z = target``, ``d z_new / dz = E`` and
    ``d z_new / dv = target'(v) (1 - E)``. At rest (``speed = 0``, ``z = 0``)
    the update is ``z + T v`` to first order: ``(1, T)``.
    """
    if speed == 0:
        return 1.0, T
    g, dg = _stribeck(curve, speed)
    E = math.exp(-curve.sigma0 * abs(speed) * T / g)
    return E, math.copysign(1.0, speed) * dg / curve.sigma0 * (1.0 - E)


def discretize(plant: LoopPlant, sample_time: float) -> tuple[np.ndarray, np.ndarray]:
    """``(Phi, Gamma)`` of ``plant`` under a zero-order hold of period ``sample_time``."""
    return zoh(np.asarray(plant.A, dtype=float), np.asarray(plant.B, dtype=float).reshape(-1, 1), sample_time)


def measured_output(law: LinearRealization, n: int) -> np.ndarray:
    """``C_y``: the plant's states (``n`` of them) that the law's inputs read (the reference row is 0)."""
    Cy = np.zeros((len(law.inputs), n))
    for i, name in enumerate(law.inputs):
        if name in _MEASURED:
            Cy[i, _MEASURED[name]] = 1.0
    return Cy


def loop_matrix(plant: LoopPlant | tuple[np.ndarray, np.ndarray], law: LinearRealization, *,
                sample_time: float, delay: int) -> np.ndarray:
    """``M`` of the homogeneous sampled loop (reference and measurement errors zero).

    ``plant`` is a :class:`LoopPlant` or its :func:`discretize` ``(Phi, Gamma)``.
    ``delay = 0``: ``xi = [x, m]``, ``u_k = C m + D y_k`` held over ``[t_k, t_{k+1})``.
    ``delay = d >= 1``: ``xi = [x, m, u_{k-1}, ..., u_{k-d}]``, the torque applied over
    ``[t_k, t_{k+1})`` is the one computed at ``t_{k-d}``.
    """
    if isinstance(delay, bool) or not isinstance(delay, (int, np.integer)) or delay < 0:
        raise SpecError("delay", delay, "a whole number of samples >= 0")
    Phi, Gam = discretize(plant, sample_time) if isinstance(plant, LoopPlant) else plant
    n = Phi.shape[0]
    Cy = measured_output(law, n)
    nm = law.A.shape[0]
    size = n + nm + delay
    M = np.zeros((size, size))
    if delay == 0:
        M[:n, :n] = Phi + Gam @ law.D @ Cy
        M[:n, n:] = Gam @ law.C
    else:
        M[:n, :n] = Phi
        M[:n, size - 1:] = Gam  # u_{k-d}
        M[n + nm:n + nm + 1, :n] = law.D @ Cy  # u_k
        M[n + nm:n + nm + 1, n:n + nm] = law.C
        for j in range(1, delay):  # u_{k-j} moves one slot down
            M[n + nm + j, n + nm + j - 1] = 1.0
    M[n:n + nm, :n] = law.B @ Cy
    M[n:n + nm, n:n + nm] = law.A
    return M


def invariant_support(n: int, observer: str) -> list[int]:
    """The coordinates of the loop state whose exact invariants are deflated (module docstring).

    ``n`` plant states (6: with bristles); the law's memory follows them.
    """
    plant_z = [0, 1, 4, 5] if n == 6 else []  # theta_d, theta_l, z_d, z_l
    return plant_z + ([n, n + 1, n + 4, n + 5] if observer == "lugre" else [])


def deflated_spectral_radius(M: np.ndarray, support: Sequence[int] | None = None) -> tuple[float, int]:
    """``(rho, k)``: the spectral radius of ``M`` with its ``k`` exact invariants ``l' M = l'`` removed.

    Only invariants ``l`` that involve nothing but the coordinates in
    ``support`` are removed (the bristle states and the angles they are
    conserved with); ``None``: any. ``M`` restricted to ``{x : L' x = 0}``
    (an invariant subspace) has the eigenvalues of ``M`` but those ``k`` ones at 1.
    """
    n = M.shape[0]
    _, s, Vt = np.linalg.svd((M - np.eye(n)).T)
    L = Vt[s <= INVARIANT_TOLERANCE * max(1.0, float(s[0]))].T  # left null vectors of M - I
    if L.shape[1] and support is not None:
        outside = np.ones(n, dtype=bool)
        outside[list(support)] = False
        if outside.any():
            _, s2, V2 = np.linalg.svd(L[outside], full_matrices=True)
            rank = int((s2 > SUPPORT_TOLERANCE).sum())
            L = L @ V2[rank:].T  # the combinations that vanish outside the support
    k = L.shape[1]
    if k:
        Q, _ = np.linalg.qr(L, mode="complete")
        V = Q[:, k:]  # orthonormal basis of {x : L' x = 0}, invariant under M
        M = V.T @ M @ V
    rho = float(np.abs(np.linalg.eigvals(M)).max()) if M.size else 0.0
    return rho, k


@dataclass(frozen=True)
class LoopCheck:
    """The worst point of one (observer, operating point, friction, delay) combination."""

    observer: str  # "lugre", "linear" or "none" (no friction states)
    operating_point: str
    friction: bool  # the plant's friction kept (False: removed)
    delay: int  # samples of computation delay
    spectral_radius: float  # largest over the points, invariants deflated
    worst_point: str
    invariants: int  # exact invariants deflated at the worst point
    ok: bool  # spectral_radius <= the bound


@dataclass(frozen=True)
class LoopCertificate:
    """Every :class:`LoopCheck`, the bound they were held to, and what failed."""

    velocity: str
    sample_time: float
    min_decay_rate: float  # 1/s: the stated margin
    radius_bound: float  # exp(-min_decay_rate T)
    points: int  # points of the inertia box checked per combination
    checks: tuple[LoopCheck, ...]
    relies_on_friction: bool
    failures: tuple[str, ...]
    margins: tuple[BoxMargins, ...] | None = None  # per operating point; None: not computed

    @property
    def ok(self) -> bool:
        return not self.failures

    def worst(self, *, friction: bool | None = None) -> LoopCheck:
        """The check with the largest spectral radius (among those with ``friction`` if given)."""
        pool = [c for c in self.checks if friction is None or c.friction is friction]
        return max(pool, key=lambda c: c.spectral_radius)

    def to_dict(self) -> dict:
        return {"ok": self.ok, "failures": list(self.failures), "velocity": self.velocity,
                "sample_time": self.sample_time, "min_decay_rate": self.min_decay_rate,
                "radius_bound": self.radius_bound, "points": self.points,
                "relies_on_friction": self.relies_on_friction,
                "checks": [asdict(c) for c in self.checks],
                "margins": None if self.margins is None else [m.to_dict() for m in self.margins]}


def observer_kind(ctl: RuntimeController, bristle_friction: Sequence[BristleCurve] | None) -> str:
    """``"lugre"``, ``"linear"`` (the eq. 22 filter) or ``"none"`` (a law without bristle states)."""
    return "none" if ctl.bristle_poles is None else ("lugre" if bristle_friction is not None else "linear")


def operating_law(ctl: RuntimeController, bristle_friction: Sequence[BristleCurve] | None,
                  speeds: tuple[float, float]) -> LinearRealization:
    """The runtime law's linear realization at an operating point (the LuGre observer linearized there)."""
    update = None
    if observer_kind(ctl, bristle_friction) == "lugre":
        update = tuple(bristle_update(c, v, ctl.sample_time) for c, v in zip(bristle_friction, speeds))
    return linear_realization(ctl, bristle_update=update)


def certify_loop(*, K: Sequence[float], state_names: Sequence[str], sample_time: float,
                 bristle_poles: Sequence[float] | None, velocity: VelocitySource | str,
                 velocity_filter_time_constant: float,
                 bristle_friction: Sequence[BristleCurve] | None,
                 operating_points: Sequence[OperatingPoint],
                 plants: Mapping[str, Sequence[LoopPlant]], friction_free: Sequence[LoopPlant],
                 min_decay_rate: float, delays: Sequence[int] = (0, 1)) -> LoopCertificate:
    """Certify the runtime law ``u = K x_hat`` as it runs (see the module docstring).

    Parameters
    ----------
    K, state_names, sample_time, bristle_poles, velocity, velocity_filter_time_constant
        The runtime law, as :class:`~controllers.runtime.RuntimeController` takes them.
    bristle_friction
        ``(drive, load)`` curves of the LuGre observer, or ``None`` for the eq. 22 filter
        (ignored for a design without friction states).
    operating_points
        Where to linearize (the first is usually ``rest``).
    plants
        Per operating point name, the plant with its friction linearized there, at every point.
    friction_free
        The plant without friction at the same points.
    min_decay_rate
        The margin, 1/s: every loop must decay at least this fast.
    delays
        Computation delays to check, samples.
    """
    ctl = RuntimeController(K=K, state_names=state_names, sample_time=sample_time,
                            bristle_poles=bristle_poles, velocity=velocity,
                            velocity_filter_time_constant=velocity_filter_time_constant)
    return certify_realization(law_at=lambda speeds: operating_law(ctl, bristle_friction, speeds),
                               observer=observer_kind(ctl, bristle_friction), sample_time=ctl.sample_time,
                               velocity=ctl.velocity.value, operating_points=operating_points, plants=plants,
                               friction_free=friction_free, min_decay_rate=min_decay_rate, delays=delays)


def certify_realization(*, law_at: Callable[[tuple[float, float]], LinearRealization], observer: str,
                        sample_time: float, velocity: str, operating_points: Sequence[OperatingPoint],
                        plants: Mapping[str, Sequence[LoopPlant]], friction_free: Sequence[LoopPlant],
                        min_decay_rate: float, delays: Sequence[int] = (0, 1)) -> LoopCertificate:
    """Certify a law given by its linear realization at each operating point (``law_at(speeds)``).

    :func:`certify_loop` for the runtime law ``u = K x_hat``; a user's own law
    (:mod:`controllers.linear_law`, ``observer = "none"``) is its own realization
    at every point. The other arguments are :func:`certify_loop`'s.
    """
    if not math.isfinite(min_decay_rate) or min_decay_rate < 0:
        raise SpecError("min_decay_rate", min_decay_rate, "a decay rate >= 0 (1/s)")
    sample_time = float(sample_time)
    bound = math.exp(-min_decay_rate * sample_time)
    checks, failures = [], []
    discrete = {}  # id(plant list) -> its points discretized once
    n_points = len(friction_free)
    for op in operating_points:
        if op.name not in plants or len(plants[op.name]) != n_points:
            raise SpecError("plants", op.name, f"{n_points} linearized plants at operating point {op.name!r}")
        law = law_at(op.speeds)
        for friction, pool in ((True, plants[op.name]), (False, friction_free)):
            key = id(pool)
            if key not in discrete:
                discrete[key] = [(p.name, discretize(p, sample_time)) for p in pool]
            for delay in delays:
                worst = (-1.0, "", 0)
                for name, pd in discrete[key]:
                    rho, k = deflated_spectral_radius(loop_matrix(pd, law, sample_time=sample_time, delay=delay),
                                                      invariant_support(pd[0].shape[0], observer))
                    if not rho <= worst[0]:
                        worst = (rho, name, k)
                ok = bool(worst[0] <= bound)
                checks.append(LoopCheck(observer=observer, operating_point=op.name, friction=friction,
                                        delay=delay, spectral_radius=worst[0], worst_point=worst[1],
                                        invariants=worst[2], ok=ok))
                if not ok:
                    failures.append(f"{'with' if friction else 'without'} friction at {op.name}, "
                                    f"delay {delay}: sampled spectral radius {worst[0]:.6g} at {worst[1]} "
                                    f"> {bound:.6g} (decay {min_decay_rate:g} 1/s)")
    by_key = {(c.operating_point, c.delay, c.friction): c.ok for c in checks}
    relies = any(ok and not by_key[(op, d, False)] for (op, d, f), ok in by_key.items() if f)
    return LoopCertificate(velocity=velocity, sample_time=sample_time, min_decay_rate=float(min_decay_rate),
                           radius_bound=bound, points=n_points, checks=tuple(checks),
                           relies_on_friction=bool(relies), failures=tuple(failures))
