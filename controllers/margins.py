"""Robustness margins of the sampled loop that runs, broken at the plant input (python-control).

The loop is the one :mod:`controllers.loop_certificate` certifies: the plant
linearized at an operating point under a zero-order hold, and the runtime law's
own linear realization (velocity estimate, bristle observer, trapezoidal
integrator; reference 0). Broken at the torque, its loop transfer function is
``L(z) = -C(z) P(z)`` (``P``: torque to the law's measured inputs, ``C``: those
inputs to the torque; the sign makes it python-control's negative-feedback
convention, ``S = 1 / (1 + L)``). At every point of the inertia box:

- **disk margin** ``alpha`` (balanced, skew 0: :func:`control.disk_margins`):
  the loop stays stable for any simultaneous gain in ``[1/g, g]`` and phase
  within ``+-phi`` at the plant input, ``g`` = the disk gain margin (dB),
  ``phi`` = the disk phase margin (deg);
- **gain margin**: the classical one, the factor by which the torque may grow
  (:func:`control.stability_margins`, the smallest gain margin above 1);
- **delay margin**: extra samples of computation delay the loop tolerates,
  ``min_i PM_i / (omega_i T)`` over the gain crossovers ``omega_i`` (phase
  margins ``PM_i`` mod 360 deg, :func:`control.stability_margins`): a delay of
  ``d`` samples is ``z^-d``, a phase lag of exactly ``omega d T`` on the unit
  circle. Cross-checked by direct test at the point where it is smallest: the
  loops with ``1 .. d`` extra samples stable and ``d + 1`` unstable (spectral
  radius of the loop augmented with the delay line,
  :func:`controllers.loop_certificate.loop_matrix`), ``d`` the largest whole
  number below the margin (``tolerated_delay_samples``).

The margins are computed from frequency responses (:func:`controllers.broken_loop.loop_response`:
python-control's own evaluation, bit for bit, on all frequencies at once) on a log grid
(:data:`SCREEN_FREQUENCIES` points from :data:`LOWEST_FREQUENCY` to just below
the Nyquist frequency) at every point; at the points within
:data:`SCREEN_SLACK` of the smallest, every extremum and crossover is refined
on local grids (:data:`REFINE_POINTS` points, twice), so the minimum over the
box is accurate to about 1e-8 relative. A point whose nominal loop is unstable
has no margin: 0 (gain margin 1) and is listed.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING

import numpy as np

from controllers.broken_loop import LoopMatrices, loop_matrices, loop_response, plant_input_loop, python_control
from controllers.loop_certificate import (LoopPlant, OperatingPoint, deflated_spectral_radius, discretize,
                                          invariant_support, loop_matrix, observer_kind, operating_law)
from controllers.runtime import BristleCurve, LinearRealization, RuntimeController, VelocitySource

if TYPE_CHECKING:
    import control

SCREEN_FREQUENCIES = 160  # log-spaced points of the grid every box point is screened on
LOWEST_FREQUENCY = 1e-3  # rad/s
REFINE_POINTS = 41  # points of each local grid around an extremum or a crossover
SCREEN_SLACK = 0.05  # points screened within 5 % of the smallest value are refined
# the direct delay test stops here: a delay margin of more samples (a gain crossover far below the control
# band, as at rest for a slow loop) is reported as tolerating this many, each test growing the loop by one state
MAX_TESTED_DELAY = 100


def frequency_grid(sample_time: float) -> np.ndarray:
    """The screening grid, rad/s: log-spaced from :data:`LOWEST_FREQUENCY` to just below ``pi / T``."""
    return np.logspace(math.log10(LOWEST_FREQUENCY), math.log10(0.999 * math.pi / sample_time),
                       SCREEN_FREQUENCIES)


@dataclass(frozen=True)
class PointMargins:
    """The margins of one loop (one point of the box), with the frequencies that set them (rad/s)."""

    disk_margin: float  # alpha, balanced (skew 0)
    disk_gain_margin_db: float
    disk_phase_margin_deg: float
    disk_frequency: float
    gain_margin: float  # factor the torque may grow by (inf: no phase crossover limits it)
    gain_frequency: float
    delay_margin_samples: float
    delay_frequency: float


@dataclass(frozen=True)
class _Screen:
    """Where to look: the screening grid's estimates (interpolated linearly between its points)."""

    grid: np.ndarray
    disk_margin: float
    disk_index: int
    gain_crossovers: tuple[tuple[float, float], ...]  # (delay margin, samples; frequency)
    phase_crossovers: tuple[tuple[float, float], ...]  # (gain margin > 1; frequency)

    @property
    def delay_margin_samples(self) -> float:
        return min((d for d, _ in self.gain_crossovers), default=math.inf)

    @property
    def gain_margin(self) -> float:
        return min((g for g, _ in self.phase_crossovers), default=math.inf)


def _screen(L: control.StateSpace | LoopMatrices, sample_time: float) -> _Screen:
    w = frequency_grid(sample_time)
    H = loop_response(L, w)
    dm = 1.0 / np.abs(1.0 / (1.0 + H) - 0.5)  # balanced disk margin at each frequency
    i = int(np.argmin(dm))
    lw = np.log(w)
    gains, phases = [], []
    m = np.abs(H) - 1.0
    for k in np.flatnonzero(np.sign(m[:-1]) != np.sign(m[1:])):
        t = m[k] / (m[k] - m[k + 1])
        wc, h = math.exp(lw[k] + t * (lw[k + 1] - lw[k])), H[k] + t * (H[k + 1] - H[k])
        pm = np.remainder(np.angle(h, deg=True), 360.0) - 180.0
        gains.append((float(np.remainder(pm, 360.0) * math.pi / 180.0 / (wc * sample_time)), wc))
    im = H.imag
    for k in np.flatnonzero(np.sign(im[:-1]) != np.sign(im[1:])):
        t = im[k] / (im[k] - im[k + 1])
        re = H[k].real + t * (H[k + 1].real - H[k].real)
        if re < 0 and 1.0 / -re > 1.0:
            phases.append((1.0 / -re, math.exp(lw[k] + t * (lw[k + 1] - lw[k]))))
    return _Screen(w, float(dm[i]), i, tuple(gains), tuple(phases))


def _local(w: np.ndarray, i: int) -> np.ndarray:
    return np.linspace(w[max(i - 1, 0)], w[min(i + 1, len(w) - 1)], REFINE_POINTS)


def _disk(L: control.StateSpace, screen: _Screen) -> tuple[float, float, float, float]:
    """``(alpha, DGM dB, DPM deg, frequency)`` where the disk margin is smallest (:func:`control.disk_margins`)."""
    w, i, best = screen.grid, screen.disk_index, (math.inf,)
    for _ in range(2):
        w = _local(w, i)
        DM, DGM, DPM = python_control().disk_margins(L, w, returnall=True)
        i = int(np.argmin(DM))
        best = min(best, (float(DM[i]), float(DGM[i]), float(DPM[i]), float(w[i])))
    return best


def _crossings(L: control.StateSpace, w: np.ndarray):
    """``(gm, pm, wpc, wgc)`` of :func:`control.stability_margins` on ``L``'s response at ``w``."""
    H = loop_response(L, w)
    gm, pm, _, wpc, wgc, _ = python_control().stability_margins((np.abs(H), np.degrees(np.angle(H)), w),
                                                                 returnall=True)
    return np.atleast_1d(gm), np.atleast_1d(pm), np.atleast_1d(wpc), np.atleast_1d(wgc)


def _refined(L: control.StateSpace, w0: float, ratio: float, which: str) -> tuple[float, float]:
    """The crossing near ``w0`` on local grids (:func:`control.stability_margins`).

    ``which = "gain"`` (|L| = 1): ``(phase margin deg, frequency)``;
    ``"phase"`` (-180 deg): ``(gain margin, frequency)``.
    """
    found = math.nan
    for _ in range(2):
        w = np.geomspace(w0 / ratio, w0 * ratio, REFINE_POINTS)
        gm, pm, wpc, wgc = _crossings(L, w)
        value, freq = (pm, wgc) if which == "gain" else (gm, wpc)
        if not len(freq):
            raise ArithmeticError(f"the {which} crossover near {w0:.6g} rad/s vanished on its local grid")
        j = int(np.argmin(np.abs(np.log(freq / w0))))
        w0, found = float(freq[j]), float(value[j])
        ratio = ratio ** (4.0 / (REFINE_POINTS - 1))  # two spacings of this grid either side
    return found, w0


def _limiting(L: control.StateSpace, screen: _Screen, which: str, sample_time: float) -> tuple[float, float]:
    """``(margin, the crossover that sets it)``, refined at the crossovers that may set it.

    ``which = "gain"``: the delay margin in samples, over the gain crossovers;
    ``"phase"``: the gain margin, the smallest above 1 over the phase crossovers (inf: none).
    """
    ratio = float(screen.grid[1] / screen.grid[0])
    crossings = screen.gain_crossovers if which == "gain" else screen.phase_crossovers
    low = min((v for v, _ in crossings), default=math.inf)
    best = (math.inf, math.nan)
    for v, wc in crossings:
        if v <= low * (1 + SCREEN_SLACK):
            found, wc = _refined(L, wc, ratio, which)
            if which == "gain":
                best = min(best, (float(np.remainder(found, 360.0) * math.pi / 180.0 / (wc * sample_time)), wc))
            elif found > 1.0:
                best = min(best, (float(found), wc))
    return best


def point_margins(L: control.StateSpace, sample_time: float) -> PointMargins:
    """The margins of the stable loop ``L`` (module docstring), refined."""
    screen = _screen(L, sample_time)
    alpha, dgm, dpm, w_disk = _disk(L, screen)
    gain, w_gain = _limiting(L, screen, "phase", sample_time)
    delay, w_delay = _limiting(L, screen, "gain", sample_time)
    return PointMargins(disk_margin=alpha, disk_gain_margin_db=dgm, disk_phase_margin_deg=dpm, disk_frequency=w_disk,
                        gain_margin=gain, gain_frequency=w_gain, delay_margin_samples=delay, delay_frequency=w_delay)


def tolerated_delay(plant: tuple[np.ndarray, np.ndarray], law: LinearRealization, *, sample_time: float,
                    support: Sequence[int], up_to: int) -> int:
    """The largest ``d <= up_to`` such that the loops with ``0 .. d`` samples of delay are all stable (-1: none)."""
    for d in range(up_to + 1):
        rho, _ = deflated_spectral_radius(loop_matrix(plant, law, sample_time=sample_time, delay=d), support)
        if not rho < 1.0:
            return d - 1
    return up_to


@dataclass(frozen=True)
class BoxMargins:
    """The smallest margins over the box at one operating point, with or without the plant's friction (no delay)."""

    operating_point: str
    friction: bool
    points: int
    disk_margin: float
    disk_gain_margin_db: float
    disk_phase_margin_deg: float
    disk_frequency: float  # rad/s
    disk_worst_point: str
    gain_margin: float
    gain_frequency: float
    gain_worst_point: str
    delay_margin_samples: float
    delay_frequency: float
    delay_worst_point: str
    tolerated_delay_samples: int  # direct test at delay_worst_point, up to MAX_TESTED_DELAY
    delay_test_agrees: bool  # tolerated == the largest whole number below delay_margin_samples (or the cap)
    unstable_points: tuple[str, ...]  # nominal loop unstable: no margin (0, gain margin 1)

    def to_dict(self) -> dict:
        """JSON-ready; a frequency that no crossover sets (an unstable box) is ``None``."""
        out = asdict(self)
        out["unstable_points"] = list(self.unstable_points)
        for key in ("disk_frequency", "gain_frequency", "delay_frequency"):
            if not math.isfinite(out[key]):
                out[key] = None
        return out


def box_margins(law: LinearRealization, observer: str, operating_point: str,
                plants: Sequence[LoopPlant], sample_time: float, *, friction: bool = True) -> BoxMargins:
    """:class:`BoxMargins` of ``law`` on ``plants`` (the points of the box) at one operating point.

    Every point is screened; the points within :data:`SCREEN_SLACK` of the
    smallest screened value of a margin are refined for that margin.
    """
    loops, screens, unstable = {}, {}, []
    for p in plants:
        pd = discretize(p, sample_time)
        support = invariant_support(pd[0].shape[0], observer)
        rho, _ = deflated_spectral_radius(loop_matrix(pd, law, sample_time=sample_time, delay=0), support)
        if not rho < 1.0:
            unstable.append(p.name)
            continue
        loops[p.name] = (pd, support)
        screens[p.name] = _screen(loop_matrices(pd, law, sample_time), sample_time)
    if unstable:
        first = unstable[0]
        return BoxMargins(operating_point=operating_point, friction=friction, points=len(plants), disk_margin=0.0,
                          disk_gain_margin_db=0.0, disk_phase_margin_deg=0.0, disk_frequency=math.nan,
                          disk_worst_point=first, gain_margin=1.0, gain_frequency=math.nan, gain_worst_point=first,
                          delay_margin_samples=0.0, delay_frequency=math.nan, delay_worst_point=first,
                          tolerated_delay_samples=-1, delay_test_agrees=True, unstable_points=tuple(unstable))

    built: dict[str, control.StateSpace] = {}  # python-control's loop, built at the points refined only

    def loop(name):
        if name not in built:
            built[name] = plant_input_loop(loops[name][0], law, sample_time)
        return built[name]

    def worst(key, refine):
        low = min(getattr(s, key) for s in screens.values())
        found = {n: refine(loop(n), s) for n, s in screens.items() if getattr(s, key) <= low * (1 + SCREEN_SLACK)}
        name = min(found, key=lambda n: (found[n][0], n))
        return name, found[name]

    disk_at, (alpha, dgm, dpm, w_disk) = worst("disk_margin", _disk)
    gain_at, (gain, w_gain) = worst("gain_margin", lambda L, s: _limiting(L, s, "phase", sample_time))
    delay_at, (delay, w_delay) = worst("delay_margin_samples", lambda L, s: _limiting(L, s, "gain", sample_time))
    pd, support = loops[delay_at]
    below = math.ceil(delay) - 1 if math.isfinite(delay) else 0  # the largest whole number below the margin
    if below >= MAX_TESTED_DELAY:  # a crossover far below the control band: tested up to the cap
        below = MAX_TESTED_DELAY
    tolerated = tolerated_delay(pd, law, sample_time=sample_time, support=support,
                                up_to=min(below + 1, MAX_TESTED_DELAY))
    return BoxMargins(operating_point=operating_point, friction=friction, points=len(plants), disk_margin=alpha,
                      disk_gain_margin_db=dgm, disk_phase_margin_deg=dpm, disk_frequency=w_disk,
                      disk_worst_point=disk_at, gain_margin=gain, gain_frequency=w_gain, gain_worst_point=gain_at,
                      delay_margin_samples=delay, delay_frequency=w_delay, delay_worst_point=delay_at,
                      tolerated_delay_samples=tolerated, delay_test_agrees=bool(tolerated == below),
                      unstable_points=())


def loop_margins(*, K: Sequence[float], state_names: Sequence[str], sample_time: float,
                 bristle_poles: Sequence[float] | None, velocity: VelocitySource | str,
                 velocity_filter_time_constant: float, bristle_friction: Sequence[BristleCurve] | None,
                 operating_points: Sequence[OperatingPoint], plants: Mapping[str, Sequence[LoopPlant]],
                 friction_free: Sequence[LoopPlant] | None = None) -> tuple[BoxMargins, ...]:
    """The margins of the runtime law ``u = K x_hat`` at every operating point, with and without the friction.

    The arguments are those of :func:`controllers.loop_certificate.certify_loop`
    (``plants``: per operating point, the plant with its friction, at every
    point; ``friction_free``: the plant without it, ``None``: not checked).
    """
    ctl = RuntimeController(K=K, state_names=state_names, sample_time=sample_time,
                            bristle_poles=bristle_poles, velocity=velocity,
                            velocity_filter_time_constant=velocity_filter_time_constant)
    observer = observer_kind(ctl, bristle_friction)
    out = []
    for op in operating_points:
        law = operating_law(ctl, bristle_friction, op.speeds)
        out.append(box_margins(law, observer, op.name, plants[op.name], ctl.sample_time))
        if friction_free is not None:
            out.append(box_margins(law, observer, op.name, friction_free, ctl.sample_time, friction=False))
    return tuple(out)
