"""What a calibration leaves behind: the calibrated scenario, ``calibration.json``, figures, ``report.md``.

``calibration.json``::

    source_log, case, log {samples, duration_s, sample_time_s, quantized}
    parameters {name: {scenario_key, unit, prior, estimate, half_width_95, interval_95 [lo, hi],
                       bounds [lo, hi], bound_hit, relative_half_width, identified}}
    correlation {names, matrix}            (null where a variance is infinite)
    residual_rms {before, after} x {rad, counts} x {theta_d, theta_l, both}; quantization_floor_counts
    adequacy {model_explains_log, message, rms_limit, colour_limit, lags, alpha,
              angles {theta_d, theta_l} x {rms_counts, floor_counts, reading_noise_counts, rms_ratio,
                                           ljung_box, p_value, holds}}
    convergence {converged, message, chi2, limit, predicted_decrease_counts2, sum_of_squares_counts2,
                 residual_variance_counts2, coordinates, free_coordinates, chi2_95}
    nuisance {start_in_backlash, drive_zero, load_zero} x {estimate, half_width_95, unit}
    fit {toolbox, optimizer, iterations, stop_reason, polish_steps, rollouts, seconds, horizons,
         correlation_lag_samples}

A parameter is *identified* when the fit converged
(:mod:`twin.calibration.convergence`: a further Gauss-Newton step predicts no
decrease beyond one residual variance), the model explains the log
(:mod:`twin.calibration.adequacy`: the residual at the log's noise floor, and
white), its 95 % half-width is at most ``calibration.interval_fraction`` of its
estimate and it is not on a bound. A fit whose model does not explain the log
is a *misfit*, one that stopped short of its optimum is *not converged*: none
of their parameters is identified, and neither is a calibration.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np

from twin.calibration.adequacy import Adequacy, adequacy
from twin.calibration.fit import HORIZONS, OFFSETS, CalibrationFit
from twin.calibration.parameters import scenario_path, unit_of
from twin.engine.rollout import quantization_floor
from twin.presentation.tables import markdown_table
from twin.scenario import Scenario

JSON_FILE, REPORT_FILE = "calibration.json", "report.md"
ANGLES_FIGURE, RESIDUALS_FIGURE = "calibration_angles.png", "calibration_residuals.png"
ANGLE_NAMES = ("theta_d", "theta_l", "both")


def fit_adequacy(fit: CalibrationFit) -> Adequacy:
    """Whether the calibrated twin explains the log (:mod:`twin.calibration.adequacy`)."""
    return adequacy(fit.log.angles, fit.predicted_fit, resolution=fit.parameters.prior.plant.encoder_resolution,
                    quantized=fit.log.quantized)


def identified(fit: CalibrationFit) -> np.ndarray:
    """Per parameter: the fit converged, the model explains the log, the interval is within
    ``interval_fraction`` of the estimate, and no bound is hit."""
    fraction = fit.parameters.prior.calibration.interval_fraction
    with np.errstate(invalid="ignore", divide="ignore"):
        rel = fit.half_widths / np.abs(fit.values)
    return np.isfinite(rel) & (rel <= fraction) & ~fit.bound_hit & fit_adequacy(fit).ok & fit.convergence.ok


def trusted(doc: dict) -> bool:
    """Whether a ``calibration.json`` is a calibration: the fit converged and the model explains the log."""
    return bool(doc["convergence"]["converged"] and doc["adequacy"]["model_explains_log"])


def calibrated_scenario(fit: CalibrationFit, *, source_log: str) -> Scenario:
    """The prior with every fitted value written in, marked with its source log."""
    scenario = fit.calibrated
    marked = dataclasses.replace(scenario.calibration, source_log=str(source_log), fitted=fit.parameters.names)
    name = scenario.name if scenario.name.endswith("-calibrated") else f"{scenario.name}-calibrated"
    return dataclasses.replace(scenario, name=name, calibration=marked)


def _rms_block(fit: CalibrationFit, predicted: np.ndarray) -> dict:
    rad = fit.rms(predicted)
    q = fit.parameters.prior.plant.encoder_resolution
    return {"rad": dict(zip(ANGLE_NAMES, rad.tolist())), "counts": dict(zip(ANGLE_NAMES, (rad / q).tolist()))}


def _finite_or_none(v: float):
    return float(v) if math.isfinite(v) else None


def calibration_document(fit: CalibrationFit, *, source_log: str) -> dict:
    """The ``calibration.json`` content (module docstring)."""
    pmap = fit.parameters
    ok = identified(fit)
    params = {}
    for i, name in enumerate(pmap.names):
        v, h = float(fit.values[i]), float(fit.half_widths[i])
        lo, hi = (v - h, v + h) if math.isfinite(h) else (None, None)
        x_lo, x_hi = np.array(fit.x), np.array(fit.x)
        x_lo[i], x_hi[i] = pmap.lower[i], pmap.upper[i]
        params[name] = {
            "scenario_key": scenario_path(name), "unit": unit_of(name), "prior": float(pmap.prior_values[i]),
            "estimate": v, "half_width_95": _finite_or_none(h), "interval_95": [lo, hi],
            "bounds": [float(pmap.values(x_lo)[i]), float(pmap.values(x_hi)[i])], "bound_hit": bool(fit.bound_hit[i]),
            "relative_half_width": _finite_or_none(h / abs(v)) if v else None, "identified": bool(ok[i]),
        }
    corr = [[_finite_or_none(c) for c in row] for row in fit.correlation.tolist()]
    q = pmap.prior.plant.encoder_resolution
    log = fit.log
    return {
        "source_log": str(source_log), "case": pmap.case,
        "log": {"samples": len(log), "duration_s": float(log.t[-1]), "sample_time_s": log.sample_time,
                "quantized": log.quantized},
        "parameters": params,
        "correlation": {"names": list(pmap.names), "matrix": corr},
        "residual_rms": {"before": _rms_block(fit, fit.predicted_prior), "after": _rms_block(fit, fit.predicted_fit),
                         "quantization_floor_counts": quantization_floor(q) / q if log.quantized else 0.0},
        "adequacy": fit_adequacy(fit).document(),
        "convergence": fit.convergence.document(),
        "nuisance": {name: {"estimate": float(v), "half_width_95": _finite_or_none(float(h)), "unit": unit}
                     for name, v, h, unit in zip(OFFSETS, fit.offsets, fit.offset_half_widths,
                                                 ("fraction of the backlash half-width", "rad", "rad"))},
        "fit": {"toolbox": "mujoco.sysid", "optimizer": "mujoco.minimize.least_squares (Levenberg-Marquardt)",
                "iterations": fit.iterations, "stop_reason": fit.stop_reason, "polish_steps": fit.polish_steps,
                "rollouts": fit.residual_evaluations,
                "seconds": fit.seconds, "horizons": list(HORIZONS), "correlation_lag_samples": fit.correlation_lag},
    }


def _fmt(v) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "—"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return f"{v:.5g}"
    return str(v)


def report_markdown(fit: CalibrationFit, doc: dict, *, scenario_file: str) -> str:
    """``report.md``: the fit, the table of parameters, the flags, the residuals, the figures."""
    pmap = fit.parameters
    fraction = pmap.prior.calibration.interval_fraction
    rows = []
    for name, p in doc["parameters"].items():
        lo, hi = p["interval_95"]
        interval = "—" if lo is None else f"[{lo:.7g}, {hi:.7g}]"
        rows.append([f"`{p['scenario_key']}`", p["unit"], p["prior"], p["estimate"], interval,
                     p["relative_half_width"], p["bound_hit"], p["identified"]])
    rms = doc["residual_rms"]
    flagged = [n for n, p in doc["parameters"].items() if not p["identified"]]
    lines = [f"# belt-twin calibrate: {Path(doc['source_log']).name}", "",
             f"Log `{doc['source_log']}`: {doc['log']['samples']} samples over {doc['log']['duration_s']:.3f} s "
             f"at {1e3 * doc['log']['sample_time_s']:g} ms, angles "
             f"{'read in encoder counts' if doc['log']['quantized'] else 'exact (not whole encoder counts)'}; "
             f"inertia case `{doc['case']}`. " + (
                 f"Calibrated scenario: `{scenario_file}` (`belt-twin validate --scenario {scenario_file}`)."
                 if trusted(doc) else "No calibrated scenario: " + _why_untrusted(doc) + "."), "",
             f"Fit: MuJoCo's system-identification toolbox (`mujoco.sysid`), {doc['fit']['optimizer']}, "
             f"{doc['fit']['iterations']} iterations over the horizons {doc['fit']['horizons']} of the log, "
             f"{doc['fit']['rollouts']} twin rollouts, {doc['fit']['seconds']:.1f} s; the optimizer stopped: "
             f"{doc['fit']['stop_reason']} Then {doc['fit']['polish_steps']} Gauss-Newton "
             f"step{'' if doc['fit']['polish_steps'] == 1 else 's'} on the "
             f"central-difference Jacobian.", "",
             *_convergence_lines(doc["convergence"]),
             *_adequacy_lines(doc["adequacy"]),
             "## Parameters", "",
             *markdown_table(["parameter", "unit", "prior", "estimate", "95 % interval", "half-width / estimate",
                              "bound hit", "identified"], rows, fmt=_fmt), "",
             f"Identified: the fit converged and the model explains the log (above), the 95 % half-width is at most {fraction:g} "
             f"of the estimate "
             f"(`calibration.interval_fraction`) and not on a bound of the search range "
             f"(prior / {pmap.prior.calibration.bound_factor:g} to prior x {pmap.prior.calibration.bound_factor:g}).",
             ""]
    if not doc["adequacy"]["model_explains_log"]:
        lines += ["**No parameter is identified**: the model does not explain the log (above), so its "
                  "intervals, which assume it does, say nothing; no calibrated scenario is written.", ""]
    elif not doc["convergence"]["converged"]:
        lines += ["**No parameter is identified**: the fit has not converged (above), so its intervals, "
                  "drawn about a point that is not the optimum, say nothing; no calibrated scenario is written.", ""]
    elif flagged:
        lines += ["**Not identified by this log** (the calibrated scenario carries the fitted value; "
                  "treat it as unknown): " + ", ".join(f"`{scenario_path(n)}`" for n in flagged) + ".", ""]
    else:
        lines += ["Every fitted parameter is identified by this log.", ""]
    strong = [(a, b, c) for i, a in enumerate(pmap.names) for j, b in enumerate(pmap.names)
              if j > i and (c := doc["correlation"]["matrix"][i][j]) is not None and abs(c) > 0.9]
    if strong:
        lines += ["Strongly correlated estimates (|correlation| > 0.9): "
                  + ", ".join(f"`{a}` / `{b}` ({c:+.3f})" for a, b, c in strong) + ".", ""]
    lines += ["## Residual", "",
              *markdown_table(["residual RMS", "theta_d", "theta_l", "both"],
                              [["prior (rad)", *rms["before"]["rad"].values()],
                               ["calibrated (rad)", *rms["after"]["rad"].values()],
                               ["prior (counts)", *rms["before"]["counts"].values()],
                               ["calibrated (counts)", *rms["after"]["counts"].values()]], fmt=_fmt), "",
              f"Quantization floor of the readings: {rms['quantization_floor_counts']:.3f} counts "
              f"(q / sqrt(12)). Fitted along (not scenario values): where in the backlash the log started, "
              f"{doc['nuisance']['start_in_backlash']['estimate']:+.3f} of the backlash half-width, and the encoders' zeros.", "",
              f"![measured, prior and calibrated angles](figures/{ANGLES_FIGURE})", "",
              f"![residuals](figures/{RESIDUALS_FIGURE})", ""]
    return "\n".join(lines)


def _why_untrusted(doc: dict) -> str:
    if not doc["adequacy"]["model_explains_log"]:
        return "the fit is a misfit"
    return "the fit has not converged"


def _convergence_lines(block: dict) -> list[str]:
    """The report's convergence section: the predicted Gauss-Newton decrease at the final point."""
    head = "The fit converged" if block["converged"] else "**Not converged: the fit stopped short of its optimum**"
    return ["## Convergence", "",
            f"{head}: {block['message'].split(': ', 1)[1]}. Sum of squares {block['sum_of_squares_counts2']:.6g} "
            f"counts^2, residual variance {block['residual_variance_counts2']:.4g} counts^2, "
            f"{block['free_coordinates']} of {block['coordinates']} coordinates free (not on a bound); "
            f"the 95 % region of {block['coordinates']} coordinates is chi2 = {block['chi2_95']:.3g}; "
            f"see docs/calibration.md.", ""]


def _adequacy_lines(block: dict) -> list[str]:
    """The report's model-adequacy section: the verdict, then each angle's residual against its floor."""
    head = ("The model explains the log" if block["model_explains_log"]
            else "**Misfit: the model does not explain the log**")
    rows = [[name, a["rms_counts"], a["floor_counts"], a["rms_ratio"], a["ljung_box"], a["p_value"],
             "holds" if a["holds"] else "FAILS"] for name, a in block["angles"].items()]
    return ["## Model adequacy", "", f"{head}: {block['message'].split(': ', 1)[1]}.", "",
            *markdown_table(["angle", "residual RMS (counts)", "noise floor (counts)", "ratio",
                             f"Ljung-Box Q ({block['lags']} lags)", "p-value", "verdict"], rows, fmt=_fmt), "",
            f"Noise floor: the larger of the quantization floor (q / sqrt(12)) and the readings' own noise "
            f"(from their second difference). The model explains the log when the residual RMS is at most "
            f"{block['rms_limit']:g} x the floor and, above {block['colour_limit']:g} x the floor, white "
            f"(Ljung-Box p-value at least {block['alpha']:g}); see docs/calibration.md.", ""]


def angles_png(fit: CalibrationFit) -> bytes:
    """Measured, prior and calibrated ``theta_d`` and ``theta_l`` against time."""
    from twin.presentation.png import plt, png_bytes

    t = fit.log.t
    fig, axes = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    for k, (ax, label) in enumerate(zip(axes, ("drive theta_d (rad)", "load theta_l (rad)"))):
        ax.plot(t, fit.log.angles[:, k], color="k", linewidth=2.2, alpha=0.35, label="measured")
        ax.plot(t, fit.predicted_prior[:, k], color="#d62728", linestyle="--", linewidth=1.0, label="prior twin")
        ax.plot(t, fit.predicted_fit[:, k], color="#1f77b4", linewidth=1.0, label="calibrated twin")
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
    axes[0].set_title("Measured angles against the prior and the calibrated twin (same torque, open loop)")
    axes[0].legend(fontsize=8, loc="best")
    axes[-1].set_xlabel("t (s)")
    return png_bytes(fig)


def residuals_png(fit: CalibrationFit) -> bytes:
    """Measured minus predicted, in encoder counts, for the prior and the calibrated twin."""
    from twin.presentation.png import plt, png_bytes

    q = fit.parameters.prior.plant.encoder_resolution
    t = fit.log.t
    fig, axes = plt.subplots(2, 2, figsize=(10, 6), sharex=True)
    for k, name in enumerate(("theta_d", "theta_l")):
        for col, (pred, label, colour) in enumerate(((fit.predicted_prior, "prior", "#d62728"),
                                                     (fit.predicted_fit, "calibrated", "#1f77b4"))):
            ax = axes[k, col]
            r = (fit.log.angles[:, k] - pred[:, k]) / q
            ax.plot(t, r, color=colour, linewidth=0.7)
            ax.set_title(f"{name}: measured - {label} (RMS {math.sqrt(float(np.mean(r**2))):.3g} counts)", fontsize=9)
            ax.set_ylabel("counts")
            ax.grid(True, alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("t (s)")
    return png_bytes(fig)
