"""An independent certificate of a design, computed without the LMI solver.

For each point of the polytope the caller supplies (the four vertices and an
interior grid of the inertia box, built by the caller since ``controllers``
cannot build plant models):

- the closed-loop poles of ``A_e + B2e K`` (stability, the pole region);
- for H-infinity designs, ``||T_zw||_inf`` by Hamiltonian level sets
  (:func:`controllers.lti.hinf_norm`, Boyd-Balakrishnan-Bruinsma), only after stability is
  established: the norm of an unstable system is reported as ``inf``;
- for the LQ design, the actual cost ``trace(Sigma0 P)`` with
  ``A_cl' P + P A_cl + Q + K'RK = 0`` against the guaranteed cost;
- the sampled loop at the real sample period: the plant discretized with a
  zero-order hold (``expm`` of the augmented matrix) in closed loop with the
  runtime controller's own linear realization
  (:func:`~controllers.runtime.linear_realization`), with exact and with
  estimated velocities: spectral radius < 1;
- the unsaturated reference step on the continuous linear loop: peak torque
  against the motor limit, 2 % settling time and overshoot;
- the quantization bound: with estimated velocities, the largest change of
  ``theta_l`` that encoder errors of at most one count on both angles can
  cause, ``(||h_d||_1 + ||h_l||_1) * resolution`` with ``h`` the sampled
  loop's impulse responses from the angle measurements to ``theta_l``. The
  loop is linear, so the bound holds at every sample, steady state included.

The linear algebra (norms, zero-order hold, LQ cost, spectral radius, l1 norms)
is :mod:`controllers.lti`'s.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass

import numpy as np
import scipy.linalg as sla

from controllers.augmentation import PerformanceOutput, ServoModel
from controllers.errors import SpecError
from controllers.lti import hinf_norm, l1_norms, lq_cost, spectral_radius, zoh
from controllers.runtime import RuntimeController, VelocitySource, linear_realization
from controllers.spec import PoleRegion


@dataclass(frozen=True)
class StepResponse:
    """Unsaturated reference step on the continuous linear loop."""

    peak_torque: float  # N m
    settling_time: float  # s, last exit from the 2 % band of theta_l around r
    overshoot_pct: float  # 100 (max theta_l - r) / r
    horizon: float  # s simulated


#: Most samples :func:`step_response` simulates (about 0.1 s of work); a loop that needs more
#: (a pole far faster than the slowest one) is not simulated: see :func:`step_response`.
MAX_STEP_SAMPLES = 2_000_000


def step_response(m: ServoModel, K: np.ndarray, *, reference: float, time_step: float) -> StepResponse:
    """The loop ``x_e' = (A_e + B2e K) x_e + B1e [0, r]`` from rest, ``u = K x_e``.

    Simulated exactly (matrix exponential, step ``time_step``) until ``8 / decay``
    (``decay`` the slowest pole's rate), at most 120 s. Stability is checked
    first: an unstable loop is not simulated (``inf`` peak, horizon 0). Nor is
    one that needs more than :data:`MAX_STEP_SAMPLES` samples (a coarser step
    would miss the fast poles' torque peak): ``inf`` peak, horizon 0, and
    :func:`certify` names the limit. The work is bounded by that limit.
    """
    A = m.A + m.B2 @ K
    ev = np.linalg.eigvals(A)
    decay = -float(ev.real.max())
    if not decay > 0:
        return StepResponse(math.inf, math.inf, math.inf, 0.0)
    horizon = min(max(8.0 / decay, 1.0), 120.0)
    if not horizon / time_step < MAX_STEP_SAMPLES:
        return StepResponse(math.inf, math.inf, math.inf, 0.0)
    n = A.shape[0]
    M = np.zeros((n + 1, n + 1))
    M[:n, :n] = A
    M[:n, n] = m.B1[:, -1] * reference
    E = sla.expm(M * time_step)
    steps = int(math.ceil(horizon / time_step)) + 1
    block_len = 512
    X = np.zeros((n + 1, block_len))
    x = np.zeros(n + 1)
    x[n] = 1.0
    for k in range(block_len):
        X[:, k] = x
        x = E @ x
    Eb = np.linalg.matrix_power(E, block_len)
    k_aug = np.append(K[0], 0.0)
    peak, overshoot, last_out = 0.0, -math.inf, 0
    band = 0.02 * abs(reference)
    y_row = 1  # theta_l
    done = 0
    while done < steps:
        cnt = min(block_len, steps - done)
        u = k_aug @ X[:, :cnt]
        th = X[y_row, :cnt]
        peak = max(peak, float(np.abs(u).max()))
        overshoot = max(overshoot, float(th.max()) if reference > 0 else float(-th.min()))
        out = np.nonzero(np.abs(th - reference) > band)[0]
        if out.size:
            last_out = done + int(out[-1]) + 1
        done += cnt
        X = Eb @ X
    return StepResponse(peak_torque=peak, settling_time=last_out * time_step,
                        overshoot_pct=100.0 * (overshoot - abs(reference)) / abs(reference),
                        horizon=horizon)


def sampled_loop(plant: ServoModel, controller: RuntimeController) -> tuple[np.ndarray, np.ndarray]:
    """``(M, N)`` of the sampled loop ``xi_{k+1} = M xi_k + N [n_d, n_l]``, ``xi = [x, memory]``.

    ``plant`` is the servo vertex; its plant part (all rows but the
    integrator) is discretized by a zero-order hold at the controller's
    period. ``n_d, n_l`` are errors added to the measured angles.
    """
    n = plant.n_states - 1
    A, B2 = plant.A[:n, :n], plant.B2[:n]
    Phi, Gam = zoh(A, B2, controller.sample_time)
    real = linear_realization(controller)
    Cy = np.zeros((len(real.inputs), n))
    index = {"theta_d": 0, "theta_l": 1, "omega_d": 2, "omega_l": 3}
    for i, name in enumerate(real.inputs):
        if name in index:
            Cy[i, index[name]] = 1.0
    nm = real.A.shape[0]
    M = np.zeros((n + nm, n + nm))
    M[:n, :n] = Phi + Gam @ real.D @ Cy
    M[:n, n:] = Gam @ real.C
    M[n:, :n] = real.B @ Cy
    M[n:, n:] = real.A
    N = np.zeros((n + nm, 2))
    N[:n] = Gam @ real.D[:, :2]
    N[n:] = real.B[:, :2]
    return M, N


@dataclass(frozen=True)
class PointCertificate:
    """The certificate at one point of the polytope (a vertex or a grid point)."""

    name: str
    max_real_part: float  # 1/s, of the continuous closed-loop poles
    max_pole_magnitude: float  # rad/s
    min_damping: float  # smallest damping ratio of the poles
    hinf_norm: float | None  # ||T_zw||_inf (H-infinity designs)
    lq_cost: float | None  # trace(Sigma0 P) (LQ design)
    sampled_spectral_radius: float  # ZOH loop, exact velocities
    sampled_spectral_radius_estimated: float  # ZOH loop, estimated velocities
    step: StepResponse
    quantization_bound: float  # rad, on theta_l, for one count on both encoders
    # informational, not a check: the runtime loop (estimated velocities) on the model without
    # the friction states, for a design that feeds back the bristle estimates
    friction_free_spectral_radius: float | None = None

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class Certificate:
    """Everything checked, and what failed (``ok`` when nothing did)."""

    bound_name: str  # "gamma" or "cost_bound"
    bound: float
    torque_limit: float
    sample_time: float
    encoder_resolution: float
    vertices: tuple[PointCertificate, ...]
    grid: tuple[PointCertificate, ...]
    failures: tuple[str, ...]

    @property
    def ok(self) -> bool:
        return not self.failures

    @property
    def points(self) -> tuple[PointCertificate, ...]:
        return self.vertices + self.grid

    def to_dict(self) -> dict:
        return {"ok": self.ok, "failures": list(self.failures), "bound_name": self.bound_name,
                "bound": self.bound, "torque_limit": self.torque_limit, "sample_time": self.sample_time,
                "encoder_resolution": self.encoder_resolution,
                "vertices": [p.to_dict() for p in self.vertices],
                "grid": [p.to_dict() for p in self.grid]}


def certify(*, K: np.ndarray, state_names: Sequence[str], vertices: Sequence[ServoModel],
            grid: Sequence[ServoModel], output: PerformanceOutput, bound_name: str, bound: float,
            region: PoleRegion, sample_time: float, torque_limit: float, reference: float,
            encoder_resolution: float, bristle_poles: Sequence[float] | None = None,
            velocity_filter_time_constant: float = 0.0,
            initial_covariance: Sequence[float] | None = None,
            vertex_names: Sequence[str] | None = None,
            grid_names: Sequence[str] | None = None,
            friction_free: Sequence[ServoModel] | None = None,
            torque_check: bool = True) -> Certificate:
    """Check a gain ``K`` at every vertex and grid point (see the module docstring).

    ``bound_name`` is ``"gamma"`` (the H-infinity norm of every point must not
    exceed ``bound``) or ``"cost_bound"`` (the LQ cost ``trace(Sigma0 P)`` for
    ``Sigma0 = diag(initial_covariance)`` must not exceed ``bound``).
    ``friction_free`` (one four-state servo model per inertia vertex, the
    first ``len(friction_free)`` of ``vertices``) adds, for information only, the spectral radius of the runtime loop on the plant
    without friction: a design that compensates the linearized friction
    through its bristle estimates may need that friction to be stable.
    ``torque_check = False`` reports the unsaturated step's peak torque on the
    linear design model without holding it to the limit (designs whose effort
    is set on the nonlinear plants, :mod:`twin.paper.comparison`).
    """
    if bound_name not in ("gamma", "cost_bound"):
        raise SpecError("bound_name", bound_name, "gamma or cost_bound")
    if bound_name == "cost_bound" and initial_covariance is None:
        raise SpecError("initial_covariance", None, "the LQ design's initial-state variances")
    K = np.asarray(K, dtype=float).reshape(1, -1)
    vertex_names = list(vertex_names or (f"vertex{i + 1}" for i in range(len(vertices))))
    grid_names = list(grid_names or (f"grid{i + 1}" for i in range(len(grid))))
    controllers = {v: RuntimeController(K=K[0], state_names=state_names, sample_time=sample_time,
                                        bristle_poles=bristle_poles, torque_limit=None, velocity=v,
                                        velocity_filter_time_constant=velocity_filter_time_constant)
                   for v in VelocitySource}
    sigma = None if initial_covariance is None else np.diag(np.asarray(initial_covariance, dtype=float))
    Q = output.C2.T @ output.C2
    R = output.D2.T @ output.D2
    radius = region.radius(sample_time)

    def point(name: str, m: ServoModel) -> PointCertificate:
        A_cl = m.A + m.B2 @ K
        ev = np.linalg.eigvals(A_cl)
        mags = np.abs(ev)
        damping = float(np.min(np.where(mags > 0, -ev.real / np.where(mags > 0, mags, 1.0), 1.0)))
        norm = cost = None
        if bound_name == "gamma":
            norm = hinf_norm(A_cl, m.B1, output.C2 + output.D2 @ K)
        else:
            cost = lq_cost(A_cl, Q + K.T @ R @ K, sigma)
        radii = {}
        qb = math.inf
        for v, ctl in controllers.items():
            M, N = sampled_loop(m, ctl)
            radii[v] = spectral_radius(M)
            if v is VelocitySource.ESTIMATED:
                c = np.zeros(M.shape[0])
                c[1] = 1.0
                qb = float(l1_norms(M, N, c).sum() * encoder_resolution)
        time_step = min(sample_time, 0.1 / max(float(mags.max()), 1e-9))
        sampled_stable = all(r < 1 for r in radii.values())  # else the step is not simulated
        step = (step_response(m, K, reference=reference, time_step=time_step) if sampled_stable
                else StepResponse(math.inf, math.inf, math.inf, 0.0))
        return PointCertificate(
            name=name, max_real_part=float(ev.real.max()), max_pole_magnitude=float(mags.max()),
            min_damping=damping, hinf_norm=norm, lq_cost=cost,
            sampled_spectral_radius=radii[VelocitySource.EXACT],
            sampled_spectral_radius_estimated=radii[VelocitySource.ESTIMATED],
            step=step, quantization_bound=qb)

    pv = tuple(point(n, m) for n, m in zip(vertex_names, vertices))
    if friction_free is not None:
        ctl = controllers[VelocitySource.ESTIMATED]
        pv = tuple(dataclasses.replace(p, friction_free_spectral_radius=spectral_radius(
            sampled_loop(m, ctl)[0])) for p, m in zip(pv, friction_free)) + pv[len(friction_free):]
    pg = tuple(point(n, m) for n, m in zip(grid_names, grid))
    failures = []
    tol = 1e-9
    for p in pv + pg:
        if not p.max_real_part < 0:
            failures.append(f"{p.name}: unstable (largest real part of the poles {p.max_real_part:.4g} 1/s)")
            continue
        if p.max_real_part > -region.min_decay_rate * (1 - tol):
            failures.append(f"{p.name}: slowest pole decays at {-p.max_real_part:.4g} 1/s "
                            f"< min_decay_rate {region.min_decay_rate:.4g}")
        if p.max_pole_magnitude > radius * (1 + tol):
            failures.append(f"{p.name}: fastest pole {p.max_pole_magnitude:.4g} rad/s outside the "
                            f"disc of radius {radius:.4g}")
        if p.min_damping < region.min_damping * (1 - tol):
            failures.append(f"{p.name}: damping {p.min_damping:.4g} < min_damping {region.min_damping:.4g}")
        if p.hinf_norm is not None and not p.hinf_norm <= bound:
            failures.append(f"{p.name}: H-infinity norm {p.hinf_norm:.6g} above the certified "
                            f"gamma {bound:.6g}")
        if p.lq_cost is not None and not p.lq_cost <= bound:
            failures.append(f"{p.name}: LQ cost {p.lq_cost:.6g} above the guaranteed {bound:.6g}")
        for label, rho in (("exact", p.sampled_spectral_radius),
                           ("estimated", p.sampled_spectral_radius_estimated)):
            if not rho < 1:
                failures.append(f"{p.name}: sampled loop with {label} velocities unstable at "
                                f"T = {sample_time:g} s (spectral radius {rho:.6g})")
        if p.step.horizon == 0.0:
            if p.sampled_spectral_radius < 1 and p.sampled_spectral_radius_estimated < 1:
                failures.append(f"{p.name}: unsaturated step not simulated: its fastest pole "
                                f"{p.max_pole_magnitude:.4g} rad/s needs more than {MAX_STEP_SAMPLES} "
                                "samples (bound the poles: the region's max_pole_magnitude_per_sample)")
        elif torque_check and not p.step.peak_torque <= torque_limit:
            failures.append(f"{p.name}: unsaturated step of {reference:.4g} rad needs "
                            f"{p.step.peak_torque:.4g} N m > torque limit {torque_limit:.4g} N m")
    return Certificate(bound_name=bound_name, bound=float(bound), torque_limit=float(torque_limit),
                       sample_time=float(sample_time), encoder_resolution=float(encoder_resolution),
                       vertices=pv, grid=pg, failures=tuple(failures))
