"""The ``[comparison]`` section of a scenario: how the three designs are compared at equal effort.

Plain frozen dataclass (no heavy imports: :mod:`twin.scenario` imports it)::

    [comparison]
    reproduce_designs = "matched"
    budget_fraction = 0.9
    W_x = [0.1, 0.1, 0.01, 0.01]
    W_x_friction = [0.01, 0.01]
    W_u = 1.0
    W_e_start = 4.0
    W_e_bounds = [0.05, 500.0]
    tolerance = 0.01
    tuning_horizon = 1.0
    twin_tolerance = 0.02
    acceptance = 0.03
    max_evaluations = 16
    twin_confirmations = 3
    front_points = 8
    front_span = [0.125, 4.0]
    backoff = 0.01
    bristle_feedback = false
    friction_free_vertices = true
    synthesis = "refined"

What "matched" means: each design is one member of a one-parameter family,
the tracking weight ``W_e`` free and every other weight common to the three
(``W_x`` on the rigid states, ``W_x_friction`` on ``hinf``'s bristle states,
``W_u``; each design keeps its pole region), tuned so that the paper's step on
the twin at the paper's case peaks at ``budget_fraction`` of the torque limit.

- ``reproduce_designs``: the design set every command that runs designs
  runs (``design``, ``simulate``, ``validate``, ``reproduce``; docs/designs.md):
  ``"matched"`` (default) or ``"hand"`` (the hand-weighted ``[design]`` ones).
- ``tolerance``: the root search on the nonlinear reduced model (the first
  ``tuning_horizon`` s of the step: the peak comes within 0.15 s) stops within
  this fraction of the budget; ``twin_tolerance``: the twin confirmation
  corrects ``W_e`` (secant steps, at most ``twin_confirmations`` twin runs)
  until the twin's peak is within this fraction; ``acceptance``: the matched
  design is refused (an error naming it) unless the twin's peak is within
  this fraction of the budget.
- ``W_e_bounds``: the search never leaves this range; ``max_evaluations``:
  reduced-model evaluations per design.
- ``backoff``: each family member's ``K`` is extracted with ``gamma`` (or
  the cost bound) fixed this fraction above its optimum and the LMIs' common
  margin maximized: off the LMI boundary (``DesignSpec.backoff``).
- ``bristle_feedback``, ``friction_free_vertices``: the law of ``hinf``'s
  family (:class:`controllers.spec.HinfSpec`). The defaults give the structured
  law, no feedback of the bristle estimates, designed on the polytope from no
  friction to the linearized one: stable without friction by construction.
  ``bristle_feedback = true`` is the paper's full-state law, which cancels the
  friction it models (flagged by the loop certificate as relying on it).
- ``synthesis``: how each family member's gain is made. ``"lmi"``:
  the paper's common-``X`` LMI gain; ``"refined"`` (default): that gain
  refined on the true worst-case objective over the vertices and the loop
  certificate's dense grid, its bound certified by vertex-dependent Lyapunov
  matrices on a partition of the box (:mod:`controllers.refined`). Either is
  matched to the budget on its own (the refined family's effort map need
  not be monotone in ``W_e``: :mod:`twin.paper.comparison.budget_search`).
- ``baselines``: ``true`` (default): every registered controller is matched,
  its front drawn and its table rows written, the baselines (the PID) beside
  the paper's designs, whose verdicts they do not change; ``false``: the
  paper's designs alone (:func:`controllers.registry.paper_names`).
- ``front_points``, ``front_span``: the trade-off front sweeps ``W_e`` over
  ``front_points`` values spaced geometrically from ``front_span[0]`` to
  ``front_span[1]`` times the matched ``W_e`` (plus the matched point).
"""

from __future__ import annotations

from dataclasses import dataclass

from twin.errors import ParameterError, require_positive

SYNTHESES = ("lmi", "refined")

REPRODUCE_DESIGNS = ("matched", "hand")


def _weights(name: str, value) -> tuple[float, ...]:
    if not isinstance(value, (tuple, list)) or not value:
        raise ParameterError(name, value, "a non-empty list of weights > 0")
    for i, w in enumerate(value):
        require_positive(f"{name}[{i}]", w)
    return tuple(float(w) for w in value)


#: The most runs of each kind one matching or front may ask for (each is a design and a run on a plant).
MAX_EVALUATIONS, MAX_TWIN_CONFIRMATIONS, MAX_FRONT_POINTS = 256, 32, 64


def _whole(name: str, value, low: int, high: int) -> None:
    if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
        raise ParameterError(name, value, f"a whole number in {low}..{high}")


@dataclass(frozen=True)
class ComparisonSettings:
    """How the effort-matched comparison is made (module docstring)."""

    reproduce_designs: str = "matched"
    budget_fraction: float = 0.9  # of the torque limit
    W_x: tuple[float, ...] = (0.1, 0.1, 0.01, 0.01)  # theta_d, theta_l, omega_d, omega_l
    W_x_friction: tuple[float, ...] = (0.01, 0.01)  # z_d, z_l (hinf only)
    W_u: float = 1.0
    W_e_start: float = 4.0
    W_e_bounds: tuple[float, float] = (0.05, 500.0)
    tolerance: float = 0.01
    tuning_horizon: float = 1.0  # s of the step the reduced-model search simulates
    twin_tolerance: float = 0.02
    acceptance: float = 0.03
    max_evaluations: int = 16
    twin_confirmations: int = 3
    front_points: int = 8
    front_span: tuple[float, float] = (0.125, 4.0)
    backoff: float = 0.01  # K extracted 1 % off the LMI optimum (DesignSpec.backoff)
    bristle_feedback: bool = False  # hinf's family: no feedback of the bristle estimates (HinfSpec)
    friction_free_vertices: bool = True  # hinf's family: the polytope from no friction to the linearized one
    synthesis: str = "refined"  # "lmi" | "refined": the family's gains (controllers.refined)
    baselines: bool = True  # the registry's baselines (the PID) matched beside the paper's designs

    def __post_init__(self):
        p = "comparison"
        if self.reproduce_designs not in REPRODUCE_DESIGNS:
            raise ParameterError(f"{p}.reproduce_designs", self.reproduce_designs,
                                 "one of " + ", ".join(REPRODUCE_DESIGNS))
        require_positive(f"{p}.budget_fraction", self.budget_fraction)
        if not self.budget_fraction < 1:
            raise ParameterError(f"{p}.budget_fraction", self.budget_fraction,
                                 "a fraction in (0, 1) of the torque limit (at the limit the peak saturates)")
        object.__setattr__(self, "W_x", _weights(f"{p}.W_x", self.W_x))
        if len(self.W_x) != 4:
            raise ParameterError(f"{p}.W_x", self.W_x, "4 weights: theta_d, theta_l, omega_d, omega_l")
        object.__setattr__(self, "W_x_friction", _weights(f"{p}.W_x_friction", self.W_x_friction))
        if len(self.W_x_friction) != 2:
            raise ParameterError(f"{p}.W_x_friction", self.W_x_friction, "2 weights: z_d, z_l")
        require_positive(f"{p}.backoff", self.backoff + 1.0)  # finite
        if not 0 <= self.backoff <= 0.5:
            raise ParameterError(f"{p}.backoff", self.backoff, "a fraction in [0, 0.5] above the LMI optimum")
        object.__setattr__(self, "backoff", float(self.backoff))
        for name in ("W_u", "W_e_start", "tolerance", "twin_tolerance", "acceptance", "tuning_horizon"):
            require_positive(f"{p}.{name}", getattr(self, name))
            object.__setattr__(self, name, float(getattr(self, name)))
        for name, pair in (("W_e_bounds", self.W_e_bounds), ("front_span", self.front_span)):
            if not isinstance(pair, (tuple, list)) or len(pair) != 2:
                raise ParameterError(f"{p}.{name}", pair, "a pair [low, high]")
            lo, hi = _weights(f"{p}.{name}", pair)
            if not lo < hi:
                raise ParameterError(f"{p}.{name}", pair, "low < high")
            object.__setattr__(self, name, (lo, hi))
        if not self.W_e_bounds[0] <= self.W_e_start <= self.W_e_bounds[1]:
            raise ParameterError(f"{p}.W_e_start", self.W_e_start, f"a weight within W_e_bounds {self.W_e_bounds}")
        if not self.tolerance < self.acceptance:
            raise ParameterError(f"{p}.tolerance", self.tolerance, f"< acceptance = {self.acceptance}")
        for name in ("bristle_feedback", "friction_free_vertices"):
            if not isinstance(getattr(self, name), bool):
                raise ParameterError(f"{p}.{name}", getattr(self, name), "true or false")
        if self.synthesis not in SYNTHESES:
            raise ParameterError(f"{p}.synthesis", self.synthesis, "one of " + ", ".join(SYNTHESES))
        if not isinstance(self.baselines, bool):
            raise ParameterError(f"{p}.baselines", self.baselines, "true or false")
        _whole(f"{p}.max_evaluations", self.max_evaluations, 2, MAX_EVALUATIONS)
        _whole(f"{p}.twin_confirmations", self.twin_confirmations, 1, MAX_TWIN_CONFIRMATIONS)
        _whole(f"{p}.front_points", self.front_points, 2, MAX_FRONT_POINTS)
