"""Design specifications: weights, pole region and numerical margins.

Size: one frozen dataclass per concept of a design's specification (region, the two
design kinds, the loop certificate, the whole spec) and their checks, kept together so
that a scenario's ``[design]`` section maps onto one module.

One frozen dataclass per concept, each checked on construction
(:class:`~controllers.errors.SpecError` names the field). A scenario carries a
:class:`DesignSpec` so that the weights are saved with every run.

Performance output (paper eq. 32-33, with the block sizes corrected)::

    z = [ W_x x ; W_e int(e) ; W_u u ]        W_x = diag(W_x), e = r - theta_l

so the quadratic weights of the LQ design are the squares, ``Q = diag(W_x^2,
W_e^2)`` and ``R = W_u^2``. Units: ``z`` is dimensionless per unit of the state
(rad, rad/s, rad s) and of the torque (N m).

Why the defaults are what they are (numbers in docs/controllers.md, "Designing the paper's three controllers"):

- The bounded real lemma alone drives the polytopic H-infinity optimum to a
  high-gain limit (gains ~1e6, poles ~ -1e8). The :class:`PoleRegion` (common
  Lyapunov matrix, Chilali and Gahinet 1996) keeps every closed-loop pole in
  ``Re s <= -min_decay_rate`` and ``|s| <= max_pole_magnitude_per_sample /
  sample_time``: 0.3 / 1 ms = 300 rad/s, i.e. ``|s T| <= 0.3``, about twenty
  samples per time constant of the fastest pole, well inside what a zero-order
  hold at 1 ms renders faithfully. Its cost in gamma: 0.04 % (``hinf``),
  0.10 % (``hinf_backlash``); the gains drop from 1e4-1e6 to below 25.
- The torque limit is met by the ratio ``W_e / W_u`` (how hard the integral
  of the error is pushed against the torque): each design's defaults keep
  the unsaturated pi/2 step on its own linear design model within 0.5 N m at
  every vertex and every grid point, and the certificate checks it.
- The angle weights are small: the paper's ``z`` weights the *absolute*
  angles, whose response to the reference step cannot vanish (``theta_l -> r``,
  ``theta_d -> g_dl r``), so a large ``W_x`` only sets a floor under gamma.

References
----------
M. Chilali, P. Gahinet, "H-infinity design with pole placement constraints:
an LMI approach", IEEE TAC 41(3), 1996.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace

from controllers.errors import SpecError


def _finite(name: str, value) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise SpecError(name, value, "a finite real number")
    return float(value)


def _positive(name: str, value) -> float:
    if _finite(name, value) <= 0:
        raise SpecError(name, value, "a finite number > 0")
    return float(value)


def _weights(name: str, value) -> tuple[float, ...]:
    if not isinstance(value, (tuple, list)) or not value:
        raise SpecError(name, value, "a non-empty list of weights > 0")
    for i, w in enumerate(value):
        if isinstance(w, bool) or not isinstance(w, (int, float)) or not math.isfinite(w) or w <= 0:
            raise SpecError(name, tuple(value), f"weights that are finite numbers > 0 (entry {i} is {w!r})")
    return tuple(float(w) for w in value)


LYAPUNOV_OPTIONS = ("common", "vertex")
OBJECTIVE_LOOPS = ("sampled", "continuous")  # the loop whose objective a refinement minimizes


def _synthesis_options(spec) -> None:
    if spec.lyapunov not in LYAPUNOV_OPTIONS:
        raise SpecError("lyapunov", spec.lyapunov, "one of " + ", ".join(LYAPUNOV_OPTIONS))
    if not isinstance(spec.refine, bool):
        raise SpecError("refine", spec.refine, "true or false")
    if spec.objective_loop not in OBJECTIVE_LOOPS:
        raise SpecError("objective_loop", spec.objective_loop, "one of " + ", ".join(OBJECTIVE_LOOPS))
    if spec.lyapunov == "vertex" and getattr(spec.region, "min_damping", 0.0) > 0:
        raise SpecError("region.min_damping", spec.region.min_damping,
                        "0 with lyapunov = \"vertex\" (the damping cone needs the common X)")


#: Largest ``DesignSpec.grid_points``: the certificate's work grows with its square.
MAX_GRID_POINTS = 30
#: Largest ``LoopSpec.grid_points`` (the loop certificate's dense grid, 11 by default): its work grows
#: with the square too, each point a sampled loop's eigenvalues, far cheaper than an LMI's.
MAX_LOOP_GRID_POINTS = 101
#: Largest ``DesignSpec.partition_boxes``: each sub-box is an LMI problem of the refined gain's certificate.
MAX_PARTITION_BOXES = 256

@dataclass(frozen=True)
class PoleRegion:
    """An LMI region for the closed-loop poles, shared by every vertex.

    ``Re s <= -min_decay_rate``; ``|s| <= max_pole_magnitude_per_sample /
    sample_time`` (``inf`` for no disc); damping ratio ``>= min_damping``
    (``0`` for no cone).
    """

    min_decay_rate: float = 0.5  # 1/s
    max_pole_magnitude_per_sample: float = 0.3  # |s| T, dimensionless
    min_damping: float = 0.0  # cone half-angle acos(min_damping)

    def __post_init__(self):
        a = _finite("min_decay_rate", self.min_decay_rate)
        if a < 0:
            raise SpecError("min_decay_rate", self.min_decay_rate, "a number >= 0 (1/s)")
        r = self.max_pole_magnitude_per_sample
        if isinstance(r, bool) or not isinstance(r, (int, float)) or math.isnan(r) or r <= 0:
            raise SpecError("max_pole_magnitude_per_sample", r, "a number > 0 (|s| T), or inf for no bound")
        zeta = _finite("min_damping", self.min_damping)
        if not 0 <= zeta < 1:
            raise SpecError("min_damping", self.min_damping, "a damping ratio in [0, 1)")
        object.__setattr__(self, "min_decay_rate", a)
        object.__setattr__(self, "max_pole_magnitude_per_sample", float(r))
        object.__setattr__(self, "min_damping", zeta)

    @classmethod
    def none(cls) -> "PoleRegion":
        """No region beyond stability: the bare bounded real lemma / guaranteed cost."""
        return cls(min_decay_rate=0.0, max_pole_magnitude_per_sample=math.inf, min_damping=0.0)

    def radius(self, sample_time: float) -> float:
        """The disc radius in rad/s for ``sample_time`` (``inf`` without a disc)."""
        return self.max_pole_magnitude_per_sample / sample_time

    @property
    def is_bounded(self) -> bool:
        """Whether the region constrains anything beyond ``Re s < 0``."""
        return (self.min_decay_rate > 0 or math.isfinite(self.max_pole_magnitude_per_sample)
                or self.min_damping > 0)


@dataclass(frozen=True)
class HinfSpec:
    """Weights, pole region and law structure of one H-infinity design (``z = [W_x x; W_e q; W_u u]``).

    Attributes
    ----------
    W_x, W_e, W_u
        The weights of ``z``.
    region
        The pole region shared by every vertex.
    bristle_feedback
        ``hinf`` only. ``True`` (the paper's law): ``K`` feeds back every state,
        the bristle estimates included, and the synthesis cancels the friction
        it models (a gain on ``z_d`` near ``sigma0``: unstable without
        friction). ``False``: ``K = [K_m, 0, 0, K_int]``, exactly, from the LMIs
        with ``X = blkdiag(X_m, X_z)``, ``Y = [Y_m, 0]``
        (:func:`controllers.hinf.structured_variables`).
    friction_free_vertices
        ``hinf`` only. ``True``: the polytope adds at every vertex the model with
        the friction force on the discs removed (bristle rows kept), so the
        design holds from no friction to the linearized one (the model is affine
        in its scale); with ``bristle_feedback = False`` it is then stable
        without friction by construction.
    lyapunov, refine, objective_loop
        The synthesis options (:mod:`controllers.refined`): ``"common"`` (the
        paper's one Lyapunov matrix) or ``"vertex"`` (one per vertex, dilated
        LMIs); ``refine`` minimizes the true worst case over the vertices and
        the dense grid from the LMI gain, of the loop ``objective_loop`` names:
        ``"sampled"`` (the loop that runs: state sampled at the control period,
        torque held) or ``"continuous"`` (the continuous-time design model's,
        what the LMI bound is about).
    """

    W_x: tuple[float, ...] = (0.1, 0.1, 0.01, 0.01)  # per state of x, in the design's order
    W_e: float = 4.0  # on int(e), 1/(rad s)
    W_u: float = 1.0  # on the torque, 1/(N m)
    region: PoleRegion = field(default_factory=PoleRegion)
    bristle_feedback: bool = True
    friction_free_vertices: bool = False
    lyapunov: str = "common"
    refine: bool = False
    objective_loop: str = "sampled"

    def __post_init__(self):
        _synthesis_options(self)
        object.__setattr__(self, "W_x", _weights("W_x", self.W_x))
        object.__setattr__(self, "W_e", _positive("W_e", self.W_e))
        object.__setattr__(self, "W_u", _positive("W_u", self.W_u))
        if not isinstance(self.region, PoleRegion):
            raise SpecError("region", self.region, "a PoleRegion")
        for name in ("bristle_feedback", "friction_free_vertices"):
            if not isinstance(getattr(self, name), bool):
                raise SpecError(name, getattr(self, name), "true or false")


@dataclass(frozen=True)
class LQSpec:
    """Weights, initial-state covariance and pole region of the guaranteed-cost LQ design.

    Cost ``J = integral(z' z) dt`` with ``z = [W_x x; W_e q; W_u u]``; the bound
    minimized is on ``E[J] = trace(P Sigma0)`` for initial states of covariance
    ``Sigma0 = diag(initial_covariance)`` (per state of ``x_e = [x, int e]``,
    SI units squared), uniformly over the polytope. ``lyapunov``, ``refine``
    and ``objective_loop``: the synthesis options, as for :class:`HinfSpec`.
    """

    W_x: tuple[float, ...] = (0.1, 0.1, 0.01, 0.01)
    W_e: float = 4.0
    W_u: float = 1.0
    initial_covariance: tuple[float, ...] = (1.0, 1.0, 1.0, 1.0, 1.0)
    region: PoleRegion = field(default_factory=PoleRegion)
    lyapunov: str = "common"
    refine: bool = False
    objective_loop: str = "sampled"

    def __post_init__(self):
        _synthesis_options(self)
        object.__setattr__(self, "W_x", _weights("W_x", self.W_x))
        object.__setattr__(self, "W_e", _positive("W_e", self.W_e))
        object.__setattr__(self, "W_u", _positive("W_u", self.W_u))
        object.__setattr__(self, "initial_covariance", _weights("initial_covariance", self.initial_covariance))
        if len(self.initial_covariance) != len(self.W_x) + 1:
            raise SpecError("initial_covariance", self.initial_covariance,
                            f"{len(self.W_x) + 1} variances, one per state of x_e = [x, int e]")
        if not isinstance(self.region, PoleRegion):
            raise SpecError("region", self.region, "a PoleRegion")


@dataclass(frozen=True)
class PIDSpec:
    """The PID baseline's tuning: one knob, ``W_e``, and the rule's constants (:mod:`controllers.pid`).

    The law is PI on the load angle with drive-velocity damping, ``u = K_i int(r -
    theta_l) - K_p theta_l - K_d omega_d_hat`` (set-point weight 0 on the
    proportional term: no kick at the step), ``omega_d_hat`` the backward
    difference of the drive encoder through the derivative filter, a first-order
    low-pass of time constant ``1 / (derivative_filter_ratio * omega_c)``.

    Attributes
    ----------
    W_e, W_u
        The effort knob: the integral gain is ``K_i = W_e / W_u`` N m/(rad s), as
        the integral weight against the torque weight sets it in the LMI designs.
        The rule places the three poles of the rigid-body loop at ``-omega_c``
        (a triple real pole), which fixes ``omega_c`` from ``K_i``.
    derivative_filter_ratio
        The derivative filter's pole over the bandwidth ``omega_c`` (the textbook
        5 to 20; 10 by default).
    W_x
        The weights of the performance output on which the certificate reports
        the PID's H-infinity level (measured at every point; no bound is claimed).
    region
        The pole region its design-model certificate checks (the LMI designs' default).
    objective_loop
        The loop an objective of this design would be scored on (as for :class:`HinfSpec`).
    """

    W_e: float = 3.0  # K_i = 3 N m/(rad s): omega_c = 8.6 rad/s, certified on the default plant
    W_u: float = 1.0
    derivative_filter_ratio: float = 10.0
    W_x: tuple[float, ...] = (0.1, 0.1, 0.01, 0.01)
    region: PoleRegion = field(default_factory=PoleRegion)
    objective_loop: str = "sampled"

    def __post_init__(self):
        object.__setattr__(self, "W_e", _positive("W_e", self.W_e))
        object.__setattr__(self, "W_u", _positive("W_u", self.W_u))
        object.__setattr__(self, "derivative_filter_ratio",
                           _positive("derivative_filter_ratio", self.derivative_filter_ratio))
        object.__setattr__(self, "W_x", _weights("W_x", self.W_x))
        if not isinstance(self.region, PoleRegion):
            raise SpecError("region", self.region, "a PoleRegion")
        if self.objective_loop not in OBJECTIVE_LOOPS:
            raise SpecError("objective_loop", self.objective_loop, "one of " + ", ".join(OBJECTIVE_LOOPS))


BRISTLE_OBSERVERS = ("lugre", "linear")


@dataclass(frozen=True)
class LoopCertificateSpec:
    """The certificate of the loop that runs (:mod:`controllers.loop_certificate`).

    Attributes
    ----------
    grid_points
        Points per axis of the dense grid over the inertia box, edge to edge
        (so the four vertices are on it): ``grid_points**2`` points (>= 2).
    min_decay_rate
        The stated margin, 1/s: the sampled loop's spectral radius must be at
        most ``exp(-min_decay_rate T)`` (``1 - 1e-5`` at 1 ms). Small on
        purpose: at rest the integrator works against the bristles'
        pre-sliding stiffness, a creep mode of 0.01-0.06 1/s in every design
        (docs/comparison.md, "Certificate of the loop that runs"). A stability test, not a
        robustness margin (:mod:`controllers.margins`).
    """

    grid_points: int = 11
    min_decay_rate: float = 0.01  # 1/s

    def __post_init__(self):
        g = self.grid_points
        if isinstance(g, bool) or not isinstance(g, int) or not 2 <= g <= MAX_LOOP_GRID_POINTS:
            raise SpecError("loop.grid_points", g, f"a whole number in 2..{MAX_LOOP_GRID_POINTS} (per axis: "
                                                   "the loop certificate checks grid_points**2 plants)")
        if _finite("loop.min_decay_rate", self.min_decay_rate) < 0:
            raise SpecError("loop.min_decay_rate", self.min_decay_rate, "a decay rate >= 0 (1/s)")
        object.__setattr__(self, "min_decay_rate", float(self.min_decay_rate))


def _hinf_default() -> HinfSpec:
    # The linearized friction acts like viscous damping F_c / |omega_avg| (0.1 N m s/rad
    # at the drive): on this model the step must be slow to stay within the limit. A
    # velocity weight 0.2 damps it; W_e = 1.5 spends 0.44 N m (docs/controllers.md).
    return HinfSpec(W_x=(0.1, 0.1, 0.2, 0.2, 0.01, 0.01), W_e=1.5, W_u=1.0)


_CONTROLLER = {"controller": True}  # a field that is a registered controller's [design.<name>] section


@dataclass(frozen=True)
class DesignSpec:
    """Everything the registered controllers (:mod:`controllers.registry`) need beyond the plant matrices.

    Attributes
    ----------
    hinf
        The proposed design: six plant states ``[theta_d, theta_l, omega_d,
        omega_l, z_d, z_l]``, so six entries of ``W_x``.
    hinf_backlash
        Backlash only: four plant states ``[theta_d, theta_l, omega_d, omega_l]``.
    robust_lq
        Guaranteed-cost LQ on the four-state model, backlash and friction ignored.
    pid
        The PID baseline's tuning (:class:`PIDSpec`). Every controller field's
        ``W_x`` has one weight per plant state of its kind (checked here).
    lmi_margin
        ``eps`` of the strict inequalities ``F < 0`` written ``F <= -eps I``, in
        the scaled problem (``X >= eps I`` likewise).
    solver_tolerance
        Clarabel's feasibility and relative/absolute gap tolerances.
    grid_points
        Interior grid of the inertia box for the certificate: ``grid_points``
        per axis at ``(k + 1) / (grid_points + 1)`` of each range (1 to
        :data:`MAX_GRID_POINTS`: ``grid_points**2`` certified points per design).
    velocity_filter_time_constant
        First-order low-pass on the backward-difference velocity estimate of
        the runtime controller, s (``0``: the raw backward difference).
    bristle_observer
        How the runtime controller builds the bristle states ``z_d, z_l`` of
        ``hinf``: ``"lugre"`` (default) runs the LuGre bristle dynamics of eq. 18
        on the estimated velocities, ``"linear"`` the paper's first-order lag
        of eq. 22. Both agree at the linearization speeds (eq. 22 is eq. 18
        linearized there), so the certificate's sampled loop holds for either
        near that point; away from it the linear lag grows with the speed while
        the plant's bristles saturate at ``g(v)/sigma0``, and the gains that
        cancel the linearized friction then act as negative damping: with
        ``"linear"`` the paper's ``hinf`` limit-cycles on the nonlinear plants
        (docs/controllers.md).
    torque_margin
        The input bound: the unsaturated reference step on the linear design
        model may need at most this fraction of the torque limit at the
        vertices. If it needs more, ``W_u`` is raised (secant steps on
        ``log peak`` against ``log W_u``) and the design solved again, up to
        eight times, while the peak keeps falling; the solve with the
        smallest peak is kept and its ``W_u`` is the design's ``spec``. ``0``
        turns this off (the certificate still checks the full limit).
    linear_torque_check
        Whether the certificate holds the unsaturated step on the linear
        design model to the torque limit (``False`` for designs whose effort is
        set on the nonlinear plants: the effort-matched comparison; the peak is
        still reported).
    backoff
        Extract ``K`` off the LMI boundary: the objective (``gamma`` or the
        cost bound) fixed this fraction above its optimum and the LMIs'
        common margin maximized (:func:`controllers.hinf.backed_off`); the
        certified bound is the backed-off one. ``0``: ``K`` at the optimum.
        The optimum is flat (1 % above it the decay rate can rise from 0.5
        to 3 1/s) and its ``X`` is on the boundary of every active LMI; the
        effort-matched designs use 0.01 (:mod:`twin.paper.comparison.family`).
    partition_boxes
        Sub-boxes the certificate of a refined gain may analyse
        (:func:`controllers.vertex_lmi.box_analysis`: the whole box, then
        four more per split of the worst one, while its bound is more than
        5 % above the true worst case). Every partition certifies the bound
        on the whole box; more boxes make it tighter. ``1``: the whole box
        alone (the comparison's front points: their bound is not reported).
    loop
        The certificate of the loop that runs (:class:`LoopCertificateSpec`).
    registered
        ``(name, spec)`` of controllers registered at run time, which have no
        field here (:meth:`spec_of`, :meth:`with_spec`); not written to TOML.
    """

    hinf: HinfSpec = field(default_factory=_hinf_default, metadata=_CONTROLLER)
    hinf_backlash: HinfSpec = field(default_factory=HinfSpec, metadata=_CONTROLLER)
    robust_lq: LQSpec = field(default_factory=LQSpec, metadata=_CONTROLLER)
    pid: PIDSpec = field(default_factory=PIDSpec, metadata=_CONTROLLER)
    lmi_margin: float = 1e-6
    solver_tolerance: float = 1e-7
    grid_points: int = 3
    velocity_filter_time_constant: float = 0.0
    bristle_observer: str = "lugre"
    torque_margin: float = 0.9
    linear_torque_check: bool = True
    backoff: float = 0.0
    partition_boxes: int = 13
    loop: LoopCertificateSpec = field(default_factory=LoopCertificateSpec)
    # specifications of controllers registered at run time (no field of their own), (name, spec) pairs
    registered: tuple = field(default=(), metadata={"toml": False})

    def spec_of(self, name: str):
        """The specification of controller ``name``: its field, else the registered one or its kind's default."""
        if name in _SPEC_FIELDS:
            return getattr(self, name)
        own = dict(self.registered)
        if name in own:
            return own[name]
        from controllers.registry import controller_kind

        kind = controller_kind(name)
        if kind.default_spec is None:
            raise SpecError("design", name, "a controller with a [design.<name>] field or a default_spec")
        return kind.default_spec()

    def with_spec(self, name: str, spec) -> "DesignSpec":
        """This specification with controller ``name``'s replaced by ``spec``."""
        if name in _SPEC_FIELDS:
            return replace(self, **{name: spec})
        return replace(self, registered=(*((n, s) for n, s in self.registered if n != name), (name, spec)))

    def __post_init__(self):
        b = _finite("backoff", self.backoff)
        if not 0 <= b <= 0.5:
            raise SpecError("backoff", self.backoff, "a fraction in [0, 0.5] above the optimum (0: off)")
        object.__setattr__(self, "backoff", b)
        n = self.partition_boxes
        if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= MAX_PARTITION_BOXES:
            raise SpecError("partition_boxes", n, f"a whole number of sub-boxes in 1..{MAX_PARTITION_BOXES}")
        if not isinstance(self.linear_torque_check, bool):
            raise SpecError("linear_torque_check", self.linear_torque_check, "true or false")
        if not isinstance(self.loop, LoopCertificateSpec):
            raise SpecError("loop", self.loop, "a LoopCertificateSpec")
        from controllers.registry import controller_kind, controller_names

        for name in controller_names():
            kind, sub = controller_kind(name), self.spec_of(name)
            if not isinstance(sub, kind.spec_type):
                raise SpecError(name, sub, f"a {kind.spec_type.__name__}")
            n_x = len(kind.plant_states)
            if len(sub.W_x) != n_x:
                raise SpecError(f"{name}.W_x", sub.W_x, f"{n_x} weights, one per plant state of {name}")
            if kind.check_spec is not None:
                kind.check_spec(sub)
        if self.bristle_observer not in BRISTLE_OBSERVERS:
            raise SpecError("bristle_observer", self.bristle_observer, "one of " + ", ".join(BRISTLE_OBSERVERS))
        eps = _positive("lmi_margin", self.lmi_margin)
        if eps >= 1e-2:
            raise SpecError("lmi_margin", self.lmi_margin, "a small margin in (0, 1e-2)")
        tol = _positive("solver_tolerance", self.solver_tolerance)
        if tol >= 1e-3:
            raise SpecError("solver_tolerance", self.solver_tolerance, "a tolerance in (0, 1e-3)")
        g = self.grid_points
        if isinstance(g, bool) or not isinstance(g, int) or not 1 <= g <= MAX_GRID_POINTS:
            raise SpecError("grid_points", g, f"a whole number in 1..{MAX_GRID_POINTS} (per axis: the "
                                              "certificate checks grid_points**2 points per design)")
        m = _finite("torque_margin", self.torque_margin)
        if not 0 <= m <= 1:
            raise SpecError("torque_margin", self.torque_margin, "a fraction in [0, 1] (0: off)")
        object.__setattr__(self, "torque_margin", m)
        tf = _finite("velocity_filter_time_constant", self.velocity_filter_time_constant)
        if tf < 0:
            raise SpecError("velocity_filter_time_constant", tf, "a time constant >= 0 s")
        object.__setattr__(self, "lmi_margin", eps)
        object.__setattr__(self, "solver_tolerance", tol)
        object.__setattr__(self, "velocity_filter_time_constant", tf)


_SPEC_FIELDS = tuple(f.name for f in fields(DesignSpec) if f.metadata.get("controller"))
