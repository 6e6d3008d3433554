"""A measured log: applied torque and the two encoder angles, read and checked.

The format (SI units, one header line, one line per control period)::

    t,tau,theta_d,theta_l
    0.0,0.0,0.0,0.0
    0.001,0.0008,0.0,0.0
    ...

``t`` in s (strictly increasing, one control period apart; it may start
anywhere), ``tau`` the motor torque applied at the drive disc over
``[t, t + T)`` in N m, ``theta_d`` and ``theta_l`` the drive and load disc
angles in rad. Other columns are allowed and ignored, so a run folder's
``trajectories/*.csv`` (whose ``tau`` is the applied torque) is a log too.
The file is UTF-8; a byte-order mark at its start (as spreadsheets write it) is skipped.
Angles that are whole encoder counts of the scenario's resolution (to 1e-6
count) are taken as encoder readings (``floor(theta / q) q``, see
:mod:`twin.plant.encoders`); other angles as exact.

Every check names the column and the row (row ``r`` is the ``r``-th line after
the header, counting from 1) and raises :class:`~twin.errors.ParameterError`:
a missing or duplicated column, a row with the wrong number of fields, a
value that is not a finite number, fewer than ``calibration.min_samples``
rows, time that does not increase or repeats, a sample interval off the
control period by more than ``calibration.sample_time_tolerance``, a torque beyond
``plant.torque_limit``, and an angle that moves by more in one sample than
the disc can: ``v_max T`` with ``v_max = 2 torque_limit / c_d`` on the drive
(twice the speed at which the prior's viscous friction alone would balance
the full torque) and ``2 v_max / g_dl`` on the load (the load may swing past
the geared drive speed in the belt mode).
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from twin.errors import ParameterError
from twin.scenario import Scenario

LOG_COLUMNS = ("t", "tau", "theta_d", "theta_l")
_COUNT_TOLERANCE = 1e-6  # counts: how close to a whole count an encoder reading is


@dataclass(frozen=True, eq=False)
class MeasuredLog:
    """A checked log: read-only arrays of one length, time from 0."""

    path: str
    t: np.ndarray  # s, from 0
    tau: np.ndarray  # N m
    theta_d: np.ndarray  # rad
    theta_l: np.ndarray  # rad
    quantized: bool  # the angles are encoder readings of the scenario's resolution
    sample_time: float  # s, the scenario's control period

    def __len__(self) -> int:
        return int(self.t.size)

    def head(self, n: int) -> "MeasuredLog":
        """The first ``n`` samples (all of them when ``n >= len(self)``)."""
        return MeasuredLog(self.path, self.t[:n], self.tau[:n], self.theta_d[:n], self.theta_l[:n],
                           quantized=self.quantized, sample_time=self.sample_time)

    @property
    def angles(self) -> np.ndarray:
        """``(n, 2)``: ``theta_d``, ``theta_l``."""
        return np.column_stack([self.theta_d, self.theta_l])


def _where(path: str, column: str, row: int) -> str:
    return f"log {path}: column {column} row {row}"


def max_angle_steps(scenario: Scenario) -> tuple[float, float]:
    """Largest physical change of ``theta_d`` and ``theta_l`` in one control period (rad)."""
    p = scenario.plant
    if not p.c_d > 0:
        return math.inf, math.inf
    v_drive = 2.0 * p.torque_limit / p.c_d
    v_load = 2.0 * v_drive / p.transmission.g_dl
    sample_time = scenario.control_period
    return v_drive * sample_time, v_load * sample_time


def _read_rows(path: Path) -> tuple[list[str], list[list[str]]]:
    try:
        with path.open(newline="", encoding="utf-8-sig") as fh:  # a byte-order mark (Excel's CSV) is skipped
            rows = list(csv.reader(fh))
    except (OSError, UnicodeDecodeError) as err:
        raise ParameterError("log", str(path), f"a readable CSV file ({getattr(err, 'strerror', None) or err})") from None
    if not rows:
        raise ParameterError("log", str(path), "a CSV with the header " + ",".join(LOG_COLUMNS))
    header = [h.strip() for h in rows[0]]
    body = [r for r in rows[1:] if r and any(cell.strip() for cell in r)]
    return header, body


def read_log(path: str | Path, *, scenario: Scenario) -> MeasuredLog:
    """Read and check the log at ``path`` against ``scenario`` (module docstring).

    Raises
    ------
    ParameterError
        The first problem found, naming the column and the row.
    """
    path = Path(path)
    name = str(path)
    header, body = _read_rows(path)
    for column in LOG_COLUMNS:
        if column not in header:
            raise ParameterError(f"log {name}: column {column}", "missing",
                                 f"a header naming t, tau, theta_d, theta_l (SI units); it has "
                                 f"{', '.join(header) or 'nothing'}")
        if header.count(column) > 1:
            raise ParameterError(f"log {name}: column {column}", "duplicated", "each column named once")
    index = {c: header.index(c) for c in LOG_COLUMNS}
    values = np.empty((len(body), len(LOG_COLUMNS)))
    for r, row in enumerate(body, start=1):
        if len(row) != len(header):
            raise ParameterError(f"log {name}: row {r}", f"{len(row)} fields",
                                 f"{len(header)} fields, one per header column")
        for j, column in enumerate(LOG_COLUMNS):
            text = row[index[column]].strip()
            try:
                v = float(text)
            except ValueError:
                raise ParameterError(_where(name, column, r), text, "a number") from None
            if not math.isfinite(v):
                raise ParameterError(_where(name, column, r), text, "a finite number")
            values[r - 1, j] = v
    settings = scenario.calibration
    n = values.shape[0]
    if n < settings.min_samples:
        raise ParameterError(f"log {name}", f"{n} samples",
                             f"at least calibration.min_samples = {settings.min_samples} samples")
    t, tau, theta_d, theta_l = values.T
    intervals = np.diff(t)
    sample_time = scenario.control_period
    bad = np.flatnonzero(intervals <= 0)
    if bad.size:
        r = int(bad[0]) + 2
        what = "duplicated" if intervals[bad[0]] == 0 else "decreasing"
        raise ParameterError(_where(name, "t", r), float(t[r - 1]),
                             f"a time after row {r - 1}'s {float(t[r - 2]):.9g} s (time is {what} here)")
    bad = np.flatnonzero(np.abs(intervals - sample_time) > settings.sample_time_tolerance * sample_time)
    if bad.size:
        r = int(bad[0]) + 2
        raise ParameterError(_where(name, "t", r), float(t[r - 1]),
                             f"{float(t[r - 2] + sample_time):.9g} s: one control period "
                             f"({sample_time:g} s, within "
                             f"{100 * settings.sample_time_tolerance:g} %) after row {r - 1} "
                             f"(the sample interval here is {intervals[bad[0]]:.6g} s)")
    limit = scenario.plant.torque_limit
    bad = np.flatnonzero(np.abs(tau) > limit * (1.0 + 1e-9))
    if bad.size:
        r = int(bad[0]) + 1
        raise ParameterError(_where(name, "tau", r), float(tau[r - 1]),
                             f"|tau| <= plant.torque_limit = {limit:g} N m")
    for column, angle, step in zip(("theta_d", "theta_l"), (theta_d, theta_l), max_angle_steps(scenario)):
        jumps = np.abs(np.diff(angle))
        bad = np.flatnonzero(jumps > step)
        if bad.size:
            r = int(bad[0]) + 2
            raise ParameterError(_where(name, column, r), float(angle[r - 1]),
                                 f"a change of at most {step:.4g} rad from row {r - 1} "
                                 f"(the fastest the disc can turn in one period); it moved {jumps[bad[0]]:.4g} rad")
    q = scenario.plant.encoder_resolution
    counts = values[:, 2:] / q
    quantized = bool(np.all(np.abs(counts - np.round(counts)) <= _COUNT_TOLERANCE))
    arrays = []
    for a in (t - t[0], tau, theta_d, theta_l):
        a = np.array(a, dtype=float)
        a.setflags(write=False)
        arrays.append(a)
    return MeasuredLog(name, *arrays, quantized=quantized, sample_time=float(sample_time))


def write_log_csv(path: str | Path, *, t, tau, theta_d, theta_l) -> None:
    """Write a log in the minimal format (``repr`` precision), atomically."""
    from twin.scenario.tomlio import write_bytes_atomic

    lines = [",".join(LOG_COLUMNS)]
    for row in zip(*(np.asarray(a, dtype=float).tolist() for a in (t, tau, theta_d, theta_l))):
        lines.append(",".join(map(repr, row)))
    write_bytes_atomic(("\n".join(lines) + "\n").encode(), path)
