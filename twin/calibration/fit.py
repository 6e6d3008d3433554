"""The fit: the twin's parameters by nonlinear least squares on a log, with 95 % intervals.

Built on MuJoCo's system-identification toolbox, :mod:`mujoco.sysid`:

- the fitted coordinates (:mod:`twin.calibration.parameters`) are
  ``sysid.Parameter`` entries of a ``sysid.ParameterDict``, with their bounds;
- the log is one ``sysid.ModelSequences`` (the applied torque as the motor's
  control, the two encoder angles as the measured signals);
- ``sysid.build_residual_fn`` assembles the residual with two of the
  toolbox's hooks: ``build_model`` compiles each candidate through the twin's
  builder (:meth:`ParameterMap.scenario_at` then
  :func:`twin.plant.builder.build_scenario_twin`, so a fitted value lands in the
  element the scenario writes, and a change of the builder carries over), and
  ``custom_rollout`` steps the candidates with
  :func:`twin.engine.rollout.rollout_angles` (the torque held over each
  control period, as the log defines it; the toolbox's own rollout would
  interpolate the torque linearly between samples and keep every physics
  step's full state);
- ``modify_residual`` gives the residual in encoder counts: measured reading
  minus predicted angle, the prediction shifted by the reading's mean offset
  (``-q / 2`` for encoder readings);
- ``sysid.optimize`` runs MuJoCo's own Levenberg-Marquardt
  (:func:`mujoco.minimize.least_squares`; the finite-difference Jacobian's
  candidates are rolled out together, in parallel) within the bounds;
- the residual function is also what the intervals' Jacobian is taken of
  (central differences at a step of :data:`INTERVAL_STEP`, the candidates
  rolled out together).

Three things the toolbox does not cover, done here:

- the start of the log. The readings do not say where in the backlash the machine
  started nor where the encoders' zeros are in the twin's angles (they say
  each only to a count); those are fitted along as nuisance parameters
  (:data:`OFFSETS`), not written to the scenario. Without them a one-count
  error in the load's first reading is a four-count offset of the drive after
  the backlash closes, and the fit bends the friction levels to absorb it;
- the intervals. ``sysid.calculate_intervals`` assumes independent residuals
  (``s^2 (J^T J)^-1``); encoder readings of a disc that turns slowly or rests
  are not (the same count for many samples). The covariance here is
  Newey-West's (:func:`sandwich_covariance`) over the residual's correlated
  lags, which is the toolbox's for independent residuals (with 0.5 count of
  noise on the synthetic logs the lag is 1 to 2 samples and the two agree);
- the static friction level is fitted as its excess over the Coulomb level
  (the twin refuses ``F_s < F_c``), its interval and the correlations of the
  values mapped through ``v = A x + b``.

The optimizer reports why it stopped only as text, which is read back to
tell a converged fit (step or gradient below tolerance, or no further
reduction possible) from one that ran out of iterations or could not
factorize. The fit runs first on the leading :data:`HORIZONS` of the log (the
excitation's ramps), then on all of it, each from the last one's estimate,
and ends with at most :data:`POLISH_STEPS` Gauss-Newton steps on a
central-difference Jacobian (:func:`polish_fit`); whether that reached the
optimum, the decrease a further step predicts says
(:mod:`twin.calibration.convergence`, :attr:`CalibrationFit.convergence`).
"""

from __future__ import annotations

import contextlib
import io
import math
import time
from dataclasses import dataclass
from functools import partial

import numpy as np
from scipy.special import stdtrit

from twin.calibration.progress import IterationProgress, optimizer_hook
from twin.calibration.convergence import Convergence, convergence
from twin.calibration.intervals import correlation_lag, sandwich_covariance, value_intervals
from twin.calibration.log import MeasuredLog
from twin.calibration.parameters import ParameterMap
from twin.calibration.polish import polish_fit
from twin.engine.rollout import (encoder_bias, initial_state, rest_angles, rollout_angles,
                                      slack_drive_angle)
from twin.plant.builder import build_scenario_twin, twin_spec
from twin.scenario import Scenario

HORIZONS = (0.45, 1.0)  # the fit on growing leading parts of the log (continuation)
STEP_TOLERANCE = 1e-5  # relative step of the coordinates at which the optimizer stops
# The nuisance parameters (fitted along, not scenario values): where in the backlash the log started
# (the slack hinge's fraction of its backlash half-width) and the two encoders' zeros in the twin's angles
# (reading = angle + zero, rad; coordinates in units of a drive-side backlash width g_dl alpha and of
# a count, from the log's first readings), within these bounds either way.
OFFSETS = ("start_in_backlash", "drive_zero", "load_zero")
OFFSET_RANGES = (1.0, 2.0, 3.0)
CONVERGED = ("norm(dx) < tol.", "norm(gradient) < tol.", "insufficient reduction.")


class FitNotConverged(RuntimeError):
    """The optimizer stopped without converging; ``rms_counts`` is the best residual it reached."""

    def __init__(self, *, reason: str, rms_counts: float, iterations: int):
        self.reason, self.rms_counts, self.iterations = reason, rms_counts, iterations
        super().__init__(f"the fit did not converge ({reason.rstrip('.')}, after {iterations} iterations); "
                         f"best residual RMS {rms_counts:.4g} counts; nothing written")


@dataclass(frozen=True, eq=False)
class CalibrationFit:
    """The outcome of :func:`fit_log` (values in SI, residuals in rad)."""

    parameters: ParameterMap
    log: MeasuredLog
    x: np.ndarray  # coordinates at the optimum
    values: np.ndarray  # fitted values, in ``parameters.names`` order
    half_widths: np.ndarray  # 95 % interval half-widths of ``values`` (inf: not identified at all)
    covariance: np.ndarray  # of ``values``
    correlation: np.ndarray  # of ``values`` (nan where a variance is infinite)
    bound_hit: np.ndarray  # bool: the estimate is on a bound of its search range
    predicted_prior: np.ndarray  # (n, 2) angles the prior predicts, as the log reads them
    predicted_fit: np.ndarray  # (n, 2) the same for the calibrated twin
    offsets: np.ndarray  # the nuisance values (:data:`OFFSETS`): backlash fraction, drive and load zero (rad)
    offset_half_widths: np.ndarray  # their 95 % half-widths
    iterations: int  # of MuJoCo's optimizer, over the horizons
    stop_reason: str  # why it stopped (its own words)
    polish_steps: int  # Gauss-Newton steps taken after it (:func:`polish_fit`)
    seconds: float
    residual_evaluations: int  # rollouts of the twin the fit made
    correlation_lag: int  # samples over which the residual is correlated (:func:`sandwich_covariance`)
    convergence: Convergence  # the decrease a further Gauss-Newton step predicts (:mod:`twin.calibration.convergence`)

    @property
    def calibrated(self) -> Scenario:
        """The prior with the fitted values written in (not yet marked; see the report)."""
        return self.parameters.scenario_at(self.x)

    def rms(self, predicted: np.ndarray) -> np.ndarray:
        """RMS of measured minus ``predicted`` (rad): ``[theta_d, theta_l, both]``."""
        r = self.log.angles - predicted
        return np.array([*np.sqrt(np.mean(r**2, axis=0)), math.sqrt(float(np.mean(r**2)))])


@contextlib.contextmanager
def _quiet_absl():
    """The toolbox warns through absl about the sensors a log does not hold; keep that off stderr."""
    from absl import logging as absl_logging

    previous = absl_logging.get_verbosity()
    absl_logging.set_verbosity(absl_logging.ERROR)
    try:
        yield
    finally:
        absl_logging.set_verbosity(previous)


@dataclass(frozen=True)
class _Start:
    """How a log's start maps to the twin: the log's first readings, the encoder bias, the scales."""

    theta_d: float  # rad, mean leading readings
    theta_l: float
    bias: float  # mean reading minus angle (-q/2 for encoder readings)
    scale: np.ndarray  # coordinates of OFFSETS to (fraction, rad, rad)

    @classmethod
    def of(cls, scenario: Scenario, log: MeasuredLog) -> "_Start":
        q = scenario.plant.encoder_resolution
        d0, l0 = rest_angles(log.theta_d, log.theta_l, log.tau)
        width = scenario.plant.transmission.g_dl * max(scenario.plant.backlash, q)
        return cls(d0, l0, encoder_bias(q, log.quantized), np.array([1.0, width, q]))

    def nuisance(self, u) -> np.ndarray:
        """Gap fraction and the two encoder zeros (rad) at coordinates ``u``, the zeros about
        the values that make the first readings exact with the backlash centred."""
        v = np.asarray(u, dtype=float) * self.scale
        return np.array([v[0], self.theta_d - self.bias + v[1], self.theta_l - self.bias + v[2]])

    def state(self, model, scenario: Scenario, nuisance) -> np.ndarray:
        theta_l = 0.0  # the twin's coordinates: load at 0, the drive where the backlash fraction puts it
        tr = scenario.plant.transmission
        theta_d = slack_drive_angle(model, transmission=tr, theta_l=theta_l, slack_fraction=nuisance[0])
        return initial_state(model, transmission=tr, theta_d=theta_d, theta_l=theta_l)

    def read(self, angles: np.ndarray, nuisance) -> np.ndarray:
        return angles + self.bias + np.array([nuisance[1], nuisance[2]])


def predict(scenario: Scenario, log: MeasuredLog, *, case: str, nuisance=None) -> np.ndarray:
    """The angles ``scenario``'s twin gives for ``log``'s torque, as the log's encoders read them.

    ``nuisance``: the backlash fraction at the start and the encoders' zeros (rad) (:data:`OFFSETS`);
    by default the backlash centred and the zeros that make the first readings exact.
    """
    start = _Start.of(scenario, log)
    nuisance = start.nuisance(np.zeros(len(OFFSETS))) if nuisance is None else nuisance
    model = build_scenario_twin(scenario, case, scene=False).model
    angles = rollout_angles([model], initial_states=start.state(model, scenario, nuisance), tau=log.tau,
                            substeps=scenario.control_substeps)
    return start.read(angles[0], nuisance)


def _on_bound(x, lower, upper) -> np.ndarray:
    """Per coordinate: within 1e-6 of its search range's span of a bound."""
    span = np.asarray(upper) - np.asarray(lower)
    return (x - lower <= 1e-6 * span) | (upper - x <= 1e-6 * span)


def _stop_reason(text: str) -> tuple[str, int]:
    for line in reversed(text.splitlines()):
        if line.startswith("Terminated after"):
            head, _, rest = line.partition(": ")
            iterations = int(head.split()[2])
            reason = rest.split(" y:")[0].strip()
            return reason, iterations
    return "no termination message", 0


class _Problem:
    """The fit's residual functions: the toolbox's parameters (the fitted coordinates, then
    :data:`OFFSETS`) and, for any leading part of the log, ``sysid.build_residual_fn`` with the hooks
    of the module docstring (residual in encoder counts)."""

    def __init__(self, prior: Scenario, log: MeasuredLog, pmap: ParameterMap, case: str):
        from mujoco import sysid
        from mujoco.sysid import SignalType

        self.prior, self.log, self.pmap, self.case = prior, log, pmap, case
        self.params = sysid.ParameterDict()
        for i, name in enumerate(pmap.names):
            self.params.add(sysid.Parameter(name, pmap.x0[i], pmap.lower[i], pmap.upper[i]))
        for name, bound in zip(OFFSETS, OFFSET_RANGES):
            self.params.add(sysid.Parameter(name, 0.0, -bound, bound))
        self.signals = {"encoder_drive": (SignalType.MjSensor, np.array([0])),
                        "encoder_load": (SignalType.MjSensor, np.array([1]))}
        self.spec = twin_spec(plant=prior.plant, case=prior.box.case(case), effects=prior.effects,
                              physics_timestep=prior.physics_timestep, integrator=prior.physics_integrator,
                              scene=False).spec
        self.begin = _Start.of(prior, log)
        self.start = self.begin.state(self.spec.compile(), prior, self.begin.nuisance(np.zeros(len(OFFSETS))))
        self.evaluations = 0

    def _build_model(self, p, _spec):
        x = p.as_vector()[:len(self.pmap.names)]
        return build_scenario_twin(self.pmap.scenario_at(x), self.case, scene=False).model

    def _rollout(self, *, models, control_signal, param_dicts, log, **_):
        from mujoco import sysid
        from mujoco.sysid import TimeSeries

        self.evaluations += len(models)
        begin = self.begin
        nuisances = [begin.nuisance([float(p[name].value[0]) for name in OFFSETS]) for p in param_dicts]
        starts = np.stack([begin.state(m, self.prior, u) for m, u in zip(models, nuisances)])
        angles = rollout_angles(list(models), initial_states=starts, tau=control_signal[0].data[:, 0],
                                substeps=self.prior.control_substeps)
        return [sysid.SystemTrajectory(
            model=m, control=control_signal[i],
            sensordata=TimeSeries(log.t, begin.read(angles[i], nuisances[i]), self.signals),
            initial_state=starts[i], state=TimeSeries(log.t, np.column_stack([log.t, angles[i]])))
            for i, m in enumerate(models)]

    def _modify_residual(self, p, predicted, measured_ts, model, return_pred_all, **_):
        q = self.prior.plant.encoder_resolution
        return ((measured_ts.data - predicted.data) / q).ravel(), predicted, measured_ts

    def residual_fn(self, samples: int):
        """The residual function of the log's first ``samples`` samples."""
        from mujoco import sysid
        from mujoco.sysid import SignalType, TimeSeries

        part = self.log.head(samples)
        control = TimeSeries.create(part.t, part.tau[:, None], {"motor": (SignalType.MjCtrl, [0])})
        measured = TimeSeries(part.t, part.angles, self.signals)
        sequences = sysid.ModelSequences("log", self.spec, "log", self.start, control, measured,
                                         allow_missing_sensors=True)
        return sysid.build_residual_fn(models_sequences=[sequences], build_model=self._build_model,
                                       custom_rollout=partial(self._rollout, log=part),
                                       modify_residual=self._modify_residual, resample_true=False)


def fit_log(prior: Scenario, log: MeasuredLog, *, case: str | None = None, names=None, progress=None) -> CalibrationFit:
    """Fit ``names`` (default: ``prior.calibration.parameters``) of ``prior``'s twin to ``log``.

    Parameters
    ----------
    prior
        The scenario to start from; its values are the fit's starting point
        and its ``[calibration]`` settings apply.
    log
        A checked log (:func:`twin.calibration.log.read_log` against ``prior``).
    case
        The inertia case of ``prior``'s box the machine was at when logged (default: the
        paper's case, both inertias at their minimum).
    names
        Parameters to fit (:data:`~twin.scenario.calibration_settings.FITTABLE`).
    progress
        ``progress(line)`` gets one line per optimizer iteration (:mod:`twin.calibration.progress`).

    Raises
    ------
    FitNotConverged
        The optimizer ran out of iterations or could not factorize.
    ParameterError
        A parameter that cannot be fitted (a prior value of 0, an unknown name or case).
    """
    from mujoco import sysid

    settings = prior.calibration
    case = prior.box.paper_case().name if case is None else case
    pmap = ParameterMap.create(prior, case=case, names=names or settings.parameters)
    q = prior.plant.encoder_resolution
    n_par = len(pmap.names)
    problem = _Problem(prior, log, pmap, case)
    params, begin = problem.params, problem.begin

    t0, iterations, reason, x_all = time.perf_counter(), 0, "", params.as_vector()
    report = IterationProgress.of(progress, pmap, max_iterations=settings.max_iterations, horizons=len(HORIZONS))
    with _quiet_absl():
        for fraction in HORIZONS:
            n = max(settings.min_samples // 2, int(round(fraction * len(log))))
            residual_fn = problem.residual_fn(n)
            params.update_from_vector(x_all)
            buf = io.StringIO()
            fitted, result = sysid.optimize(params, residual_fn, optimizer="mujoco", verbose=False,
                                            max_iters=settings.max_iterations, eps=settings.finite_difference_step,
                                            xtol=STEP_TOLERANCE, output=buf, **optimizer_hook(report, n, x_all))
            reason, done = _stop_reason(buf.getvalue())
            iterations += done
            x_all = np.asarray(fitted.as_vector(), dtype=float)
            if reason not in CONVERGED:
                break
        if reason not in CONVERGED:
            x, offsets = x_all[:n_par], begin.nuisance(x_all[n_par:])
            residual = ((log.angles - predict(pmap.scenario_at(x), log, case=case, nuisance=offsets)) / q)
            raise FitNotConverged(reason=reason, rms_counts=float(np.sqrt(np.mean(residual**2))),
                                  iterations=iterations)
        x_all, jacobian, polished = polish_fit(residual_fn, params, x_all, *params.get_bounds())
        x, offsets = x_all[:n_par], begin.nuisance(x_all[n_par:])
        calibrated = pmap.scenario_at(x)
        predicted_fit = predict(calibrated, log, case=case, nuisance=offsets)
        residual = ((log.angles - predicted_fit) / q).ravel()
    lag = correlation_lag(residual.reshape(-1, 2), cap=max(1, len(log) // 10))
    cov_all = sandwich_covariance(jacobian, residual, lag=lag)
    dof = residual.size - x_all.size
    cov, corr, half = value_intervals(pmap, cov_all[:n_par, :n_par], dof)
    offset_var = np.diag(cov_all)[n_par:]
    offset_half = stdtrit(dof, 0.975) * np.sqrt(np.where(np.isfinite(offset_var), offset_var, np.inf)) * begin.scale
    bound_hit = _on_bound(x, pmap.lower, pmap.upper)
    converged = convergence(jacobian, residual, ~_on_bound(x_all, *params.get_bounds()))
    predicted_prior = predict(prior, log, case=case)
    seconds = time.perf_counter() - t0
    arrays = [x, pmap.values(x), half, cov, corr, bound_hit, predicted_prior, predicted_fit, offsets, offset_half]
    for a in arrays:
        a.setflags(write=False)
    return CalibrationFit(pmap, log, *arrays, iterations=iterations, stop_reason=reason, polish_steps=polished,
                          seconds=seconds,
                          residual_evaluations=problem.evaluations, correlation_lag=lag, convergence=converged)
