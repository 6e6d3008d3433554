"""Whether the fitted model explains the log: its residual against the log's noise floor, and its colour.

A fit's intervals say how well the log pins each parameter *given that the
model is right*. Whether it is, the residual says: for a model that explains
the log, measured minus predicted is the readings' own error (the noise and
the encoder's quantization), as large as that and white. For each angle:

- the **noise floor** (counts): the larger of the encoder's quantization floor
  ``q / sqrt(12)`` (for readings in whole counts) and the log's own reading
  noise, estimated from the readings' second difference (:func:`reading_noise`:
  for white reading error of variance ``s^2`` its variance is ``6 s^2``; the
  motion's own second difference, the acceleration times ``T^2``, adds to it,
  so for white noise it errs high rather than low);
- the **RMS ratio**: the residual's RMS over the floor. Above
  :data:`RMS_LIMIT` the model does not explain the log, whatever the colour;
- the **colour**: the Ljung-Box statistic over :data:`LAGS` lags
  (:func:`ljung_box`) and its p-value from the chi-square law of ``LAGS``
  degrees of freedom. An RMS ratio above :data:`COLOUR_LIMIT` with a p-value
  below :data:`ALPHA` is an excess the model leaves systematically: a misfit.
  At or below :data:`COLOUR_LIMIT` the colour is not judged: a true model's
  residual is then the reading error itself, which quantization colours
  (a reading without noise holds its count while the disc turns slowly: the
  true twin's residual on a noiseless log has Ljung-Box statistics of 453 and
  2534 at RMS ratios 0.82 and 1.06) and a fit stopped short of its optimum colours slightly (the
  11-parameter fit of docs/calibration.md's example on MuJoCo 4.2.0: p = 0.0027 on ``theta_d`` at
  ratio 0.95; converged, p = 0.44): that is the convergence check's (:mod:`twin.calibration.convergence`).

The thresholds' margins, measured (docs/calibration.md): that example, the
model right, RMS ratios 0.95 / 1.00; fitting 3 of 9 moved parameters, the
other 6 left at the prior, ratios 58 / 18 and Ljung-Box statistics above 5e4.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.stats import chi2

from twin.engine.rollout import quantization_floor

RMS_LIMIT = 1.5  # residual RMS over the noise floor above which the model does not explain the log
COLOUR_LIMIT = 1.2  # RMS ratio above which a coloured residual is a misfit
LAGS = 20  # autocorrelation lags of the Ljung-Box statistic (20 ms at the 1 ms control period)
ALPHA = 1e-3  # Ljung-Box p-value below which the residual is coloured
ANGLES = ("theta_d", "theta_l")


def reading_noise(readings: np.ndarray) -> np.ndarray:
    """Per column, the readings' noise (their units) from their second difference: ``sqrt(mean(d2^2) / 6)``."""
    d2 = np.diff(np.asarray(readings, dtype=float), 2, axis=0)
    return np.sqrt(np.mean(d2**2, axis=0) / 6.0)


def ljung_box(residual: np.ndarray, lags: int = LAGS) -> tuple[float, float]:
    """Ljung-Box ``Q = n (n + 2) sum_k rho_k^2 / (n - k)`` over ``k = 1..lags`` of ``residual`` (its mean
    removed) and the p-value ``P(chi2(lags) > Q)``; a constant residual is white (``Q = 0``)."""
    r = np.asarray(residual, dtype=float)
    r = r - r.mean()
    n, denom = r.size, float(r @ r)
    if denom == 0.0:
        return 0.0, 1.0
    k = np.arange(1, lags + 1)
    rho = np.array([float(r[j:] @ r[:-j]) for j in k]) / denom
    q = float(n * (n + 2) * np.sum(rho**2 / (n - k)))
    return q, float(chi2.sf(q, lags))


def explains(ratio: float, p_value: float) -> bool:
    """The verdict of one angle: RMS ratio within :data:`RMS_LIMIT`, and white where above :data:`COLOUR_LIMIT`."""
    return ratio <= RMS_LIMIT and (ratio <= COLOUR_LIMIT or p_value >= ALPHA)


@dataclass(frozen=True)
class AngleAdequacy:
    """One angle's residual against its floor (counts)."""

    angle: str
    rms: float
    floor: float
    reading_noise: float
    ljung_box: float
    p_value: float

    @property
    def ratio(self) -> float:
        return self.rms / self.floor if self.floor > 0 else (0.0 if self.rms == 0 else math.inf)

    @property
    def ok(self) -> bool:
        return explains(self.ratio, self.p_value)

    def why(self) -> str:
        """What fails (empty when it holds)."""
        if self.ratio > RMS_LIMIT:
            return f"more than {RMS_LIMIT:g} x the floor"
        if not self.ok:
            return f"coloured: Ljung-Box p = {self.p_value:.2g} over {LAGS} lags, below {ALPHA:g}"
        return ""


@dataclass(frozen=True)
class Adequacy:
    """Both angles' verdicts; the model explains the log when both hold."""

    angles: tuple[AngleAdequacy, ...]

    @property
    def ok(self) -> bool:
        return all(a.ok for a in self.angles)

    def message(self) -> str:
        """One sentence: ``the model (does not) explain(s) the log: residual X counts against a floor of Y``."""
        worst = max(self.angles, key=lambda a: (not a.ok, a.ratio))
        said = "explains" if self.ok else "does not explain"
        text = (f"the model {said} the log: residual {worst.rms:.3g} counts ({worst.angle}) against a floor "
                f"of {worst.floor:.3g}")
        return f"{text}, {worst.why()}" if worst.why() else f"{text} (at most {RMS_LIMIT:g} x allowed)"

    def document(self) -> dict:
        """The ``adequacy`` block of ``calibration.json``."""
        return {"model_explains_log": self.ok, "message": self.message(),
                "rms_limit": RMS_LIMIT, "colour_limit": COLOUR_LIMIT, "lags": LAGS, "alpha": ALPHA,
                "angles": {a.angle: {"rms_counts": a.rms, "floor_counts": a.floor,
                                     "reading_noise_counts": a.reading_noise, "rms_ratio": a.ratio,
                                     "ljung_box": a.ljung_box, "p_value": a.p_value, "holds": a.ok}
                           for a in self.angles}}


def adequacy(measured: np.ndarray, predicted: np.ndarray, *, resolution: float, quantized: bool) -> Adequacy:
    """The residual ``measured - predicted`` (``(n, 2)`` angles, rad) judged against the log's floor."""
    measured = np.asarray(measured, dtype=float) / resolution
    residual = measured - np.asarray(predicted, dtype=float) / resolution
    quantization = quantization_floor(resolution) / resolution if quantized else 0.0
    noise = reading_noise(measured)
    angles = []
    for k, name in enumerate(ANGLES):
        q_stat, p = ljung_box(residual[:, k])
        angles.append(AngleAdequacy(angle=name, rms=float(np.sqrt(np.mean(residual[:, k] ** 2))),
                                    floor=max(quantization, float(noise[k])), reading_noise=float(noise[k]),
                                    ljung_box=q_stat, p_value=p))
    return Adequacy(tuple(angles))
