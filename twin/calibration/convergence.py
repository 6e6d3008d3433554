"""Whether the fit reached the optimum its intervals describe: the decrease a further Gauss-Newton step
predicts, as a chi-square.

The intervals are drawn about the final point ``x`` from the Jacobian ``J``
there; they mean something only if ``x`` is the least-squares optimum to well
within them. At ``x``, with the residual ``r`` (encoder counts), the
Gauss-Newton step ``delta = argmin |r + J delta|`` predicts the decrease

    D = |J delta|^2 = r^T J (J^T J)^+ J^T r

of the sum of squares (zero at the optimum, where ``J^T r = 0``). In units of
the residual variance ``s^2 = r^T r / (n - p)`` it is a chi-square,

    chi2 = D / s^2 = delta^T (s^2 (J^T J)^-1)^-1 delta,

the step's squared length in the metric of the estimate's covariance (the
one the intervals use, for independent residuals; for correlated ones the
intervals' covariance is larger and the step shorter in it). A fit is
*converged* when ``chi2`` is at most :data:`CONVERGENCE_LIMIT`: no linear
combination of the coordinates is then more than one standard deviation from
where the linearization puts the optimum, at most half a 95 % half-width,
against the ``chi2_(p, 0.95)`` (23.7 for 14 coordinates) that bounds the 95 %
region itself. Measured (docs/calibration.md): the converged fits of the tests
and of the 12 s example at 0.0001 to 0.034; the example's log written by
another MuJoCo version, whose fit stopped short with 6 of its 9 "identified"
intervals missing the truth, at 75.

Coordinates on a bound of their search range are held in the step (the step
would leave the range; such a parameter is not identified anyway), and
directions the log does not identify (singular values of ``J`` below
:data:`RCOND` of the largest, as in the intervals) are left out.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.stats import chi2 as chi2_law

CONVERGENCE_LIMIT = 1.0  # chi-square of the predicted Gauss-Newton decrease at or below which the fit converged
RCOND = 1e-6  # singular values of J below this fraction of the largest: unidentified directions (eigenvalues 1e-12)


@dataclass(frozen=True)
class Convergence:
    """The predicted Gauss-Newton decrease at the fit's final point (counts^2) and its chi-square."""

    sum_of_squares: float  # r^T r at the final point, counts^2
    predicted_decrease: float  # D, counts^2
    residual_variance: float  # s^2, counts^2
    coordinates: int  # p: the fitted coordinates and the nuisance ones
    free: int  # of them, not on a bound (the step's)

    @property
    def chi2(self) -> float:
        return self.predicted_decrease / self.residual_variance if self.residual_variance > 0 else (
            0.0 if self.predicted_decrease == 0 else np.inf)

    @property
    def ok(self) -> bool:
        return bool(self.chi2 <= CONVERGENCE_LIMIT)

    def message(self) -> str:
        said = "the fit converged" if self.ok else "the fit has not converged"
        return (f"{said}: a further Gauss-Newton step predicts a decrease of {self.predicted_decrease:.3g} counts^2, "
                f"chi2 = {self.chi2:.3g} residual variances (at most {CONVERGENCE_LIMIT:g} allowed)")

    def document(self) -> dict:
        """The ``convergence`` block of ``calibration.json``."""
        return {"converged": self.ok, "message": self.message(), "chi2": self.chi2, "limit": CONVERGENCE_LIMIT,
                "predicted_decrease_counts2": self.predicted_decrease, "sum_of_squares_counts2": self.sum_of_squares,
                "residual_variance_counts2": self.residual_variance, "coordinates": self.coordinates,
                "free_coordinates": self.free,
                "chi2_95": float(chi2_law.ppf(0.95, self.coordinates))}


def gauss_newton_step(jacobian: np.ndarray, residual: np.ndarray, free: np.ndarray | None = None) -> np.ndarray:
    """The Gauss-Newton step ``argmin |r + J delta|`` over the ``free`` coordinates (the others held)."""
    J, r = np.asarray(jacobian, dtype=float), np.asarray(residual, dtype=float)
    free = np.ones(J.shape[1], dtype=bool) if free is None else np.asarray(free, dtype=bool)
    step = np.zeros(J.shape[1])
    if free.any():
        step[free] = np.linalg.lstsq(J[:, free], -r, rcond=RCOND)[0]
    return step


def convergence(jacobian: np.ndarray, residual: np.ndarray, free: np.ndarray | None = None) -> Convergence:
    """The predicted decrease of ``|r|^2`` by a Gauss-Newton step from the final point (module docstring).

    ``jacobian``: ``(n, p)`` of the residual ``(n,)`` at the final point; ``free``: the coordinates
    not on a bound (default all).
    """
    J, r = np.asarray(jacobian, dtype=float), np.asarray(residual, dtype=float)
    step = gauss_newton_step(J, r, free)
    n, p = J.shape
    cost = float(r @ r)
    return Convergence(sum_of_squares=cost, predicted_decrease=float(np.sum((J @ step) ** 2)),
                       residual_variance=cost / max(n - p, 1), coordinates=p,
                       free=int(p if free is None else np.count_nonzero(free)))
