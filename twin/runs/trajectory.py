"""One run's sampled signals: the ``trajectories/*.csv`` of the run-folder contract.

Columns, in this order (docs/run-folder.md):

=================  ======  ====================================================
``t``              s       sample instant, strictly increasing
``ref``            rad     reference of the load-disc angle
``theta_d``        rad     drive disc angle
``theta_l``        rad     load disc angle
``omega_d``        rad/s   drive disc speed
``omega_l``        rad/s   load disc speed
``tau``            N m     motor torque applied at the drive disc
``backlash_angle`` rad     position inside the backlash, load side, ``[-alpha, alpha]``
``friction_d``     N m     LuGre friction torque at the drive disc
``friction_l``     N m     LuGre friction torque at the load disc
=================  ======  ====================================================

The CSV has one header line with the column names and one line per sample,
every value written with ``repr`` (the shortest string that reads back to the
same double), so a trajectory reads back bit for bit.
"""

from __future__ import annotations

import io
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping

import numpy as np

from twin.errors import ParameterError
from twin.scenario.tomlio import write_bytes_atomic

TRAJECTORY_COLUMNS = ("t", "ref", "theta_d", "theta_l", "omega_d", "omega_l", "tau",
                      "backlash_angle", "friction_d", "friction_l")


@dataclass(frozen=True, eq=False)
class Trajectory:
    """The run-folder columns as read-only 1-D float arrays of one length.

    Construct with one keyword per column (anything ``np.asarray`` takes);
    the arrays are copied and frozen. Non-finite values are kept as they are
    (``nan`` reads back as ``nan``); :meth:`finite` tells.

    Raises
    ------
    ParameterError
        A column that is not 1-D numbers, columns of different lengths, no
        samples, or ``t`` not strictly increasing.
    """

    t: np.ndarray
    ref: np.ndarray
    theta_d: np.ndarray
    theta_l: np.ndarray
    omega_d: np.ndarray
    omega_l: np.ndarray
    tau: np.ndarray
    backlash_angle: np.ndarray
    friction_d: np.ndarray
    friction_l: np.ndarray

    def __post_init__(self):
        n = None
        for name in TRAJECTORY_COLUMNS:
            value = getattr(self, name)
            try:
                a = np.array(value, dtype=float)
            except (TypeError, ValueError):
                raise ParameterError(name, value, "a 1-D array of numbers") from None
            if a.ndim != 1 or a.size == 0:
                raise ParameterError(name, f"array of shape {a.shape}", "a 1-D array of >= 1 samples")
            if n is None:
                n = a.size
            elif a.size != n:
                raise ParameterError(name, f"{a.size} samples", f"{n} samples, as many as t")
            a.setflags(write=False)
            object.__setattr__(self, name, a)
        if not np.all(np.diff(self.t) > 0):
            raise ParameterError("t", "non-increasing samples", "strictly increasing sample instants")

    def __len__(self) -> int:
        return int(self.t.size)

    @classmethod
    def from_columns(cls, columns: Mapping[str, object]) -> "Trajectory":
        """A trajectory from a mapping with exactly the keys :data:`TRAJECTORY_COLUMNS`."""
        if set(columns) != set(TRAJECTORY_COLUMNS):
            raise ParameterError("columns", sorted(columns), "exactly " + ", ".join(TRAJECTORY_COLUMNS))
        return cls(**{name: columns[name] for name in TRAJECTORY_COLUMNS})

    @classmethod
    def from_array(cls, data) -> "Trajectory":
        """A trajectory from an ``(n, 10)`` array whose columns are in :data:`TRAJECTORY_COLUMNS` order."""
        a = np.asarray(data, dtype=float)
        if a.ndim != 2 or a.shape[1] != len(TRAJECTORY_COLUMNS):
            raise ParameterError("data", f"array of shape {a.shape}",
                                 f"an (n, {len(TRAJECTORY_COLUMNS)}) array")
        return cls(*(a[:, j] for j in range(a.shape[1])))

    def columns(self) -> dict[str, np.ndarray]:
        """Column name to array, in :data:`TRAJECTORY_COLUMNS` order."""
        return {name: getattr(self, name) for name in TRAJECTORY_COLUMNS}

    def as_array(self) -> np.ndarray:
        """The ``(n, 10)`` array of the columns, in :data:`TRAJECTORY_COLUMNS` order."""
        return np.column_stack([getattr(self, name) for name in TRAJECTORY_COLUMNS])

    def finite(self) -> bool:
        """Whether every value is finite."""
        return all(bool(np.all(np.isfinite(getattr(self, name)))) for name in TRAJECTORY_COLUMNS)

    def equals(self, other: "Trajectory") -> bool:
        """Bitwise-equal values in every column (``nan`` equal to ``nan``)."""
        return isinstance(other, Trajectory) and all(
            np.array_equal(getattr(self, name), getattr(other, name), equal_nan=True)
            for name in TRAJECTORY_COLUMNS)

    def to_csv_bytes(self) -> bytes:
        """The CSV text (header line, then one line per sample, ``repr`` precision), UTF-8."""
        lines = [",".join(TRAJECTORY_COLUMNS)]
        lines.extend(",".join(map(repr, row)) for row in self.as_array().tolist())
        return ("\n".join(lines) + "\n").encode()

    def write_csv(self, path: str | Path) -> None:
        """Write the CSV to ``path`` atomically (a temporary file and a rename)."""
        write_bytes_atomic(self.to_csv_bytes(), path)


def read_trajectory(path: str | Path) -> Trajectory:
    """Read a trajectory CSV written by :meth:`Trajectory.write_csv`.

    Raises
    ------
    ParameterError
        ``trajectory`` (the path) when the file is missing, its header is not
        exactly :data:`TRAJECTORY_COLUMNS`, or a line does not hold ten numbers.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as err:
        raise ParameterError("trajectory", str(path), f"a readable trajectory CSV ({err})") from None
    header, _, body = text.partition("\n")
    if tuple(header.strip().split(",")) != TRAJECTORY_COLUMNS:
        raise ParameterError("trajectory", str(path),
                             "a CSV whose header is exactly " + ",".join(TRAJECTORY_COLUMNS))
    if not body.strip():
        raise ParameterError("trajectory", str(path), f"at least one row of {len(TRAJECTORY_COLUMNS)} numbers")
    try:
        data = np.loadtxt(io.StringIO(body), delimiter=",", dtype=float, ndmin=2)
    except ValueError as err:
        raise ParameterError("trajectory", str(path), f"rows of {len(TRAJECTORY_COLUMNS)} numbers ({err})") from None
    if data.shape[1] != len(TRAJECTORY_COLUMNS):
        raise ParameterError("trajectory", str(path), f"rows of {len(TRAJECTORY_COLUMNS)} numbers")
    try:
        return Trajectory.from_array(data)
    except ParameterError as err:
        raise ParameterError("trajectory", str(path), f"a valid trajectory ({err})") from None

