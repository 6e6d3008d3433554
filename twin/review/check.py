"""``review --check``: does the recording hold the run folder's numbers, and do the metrics?

Compared, for every trajectory of the folder:

- every logged series (:data:`~twin.review.inputs.SIGNALS`, eight per run)
  against its CSV column: the same instants (to 1 ns, the timeline's unit)
  and the same values to :data:`VALUE_RTOL` relative plus :data:`VALUE_ATOL`
  absolute (the recording holds the CSV's float64 values, so they agree
  exactly unless one of the two was changed);
- ``metrics.json`` (required) against the metrics recomputed from the CSV
  (:func:`twin.runs.metrics.trajectory_metrics`) to :data:`METRIC_RTOL` relative
  plus :data:`METRIC_ATOL` absolute, ``null`` only where recomputing gives
  no value;
- the folder against its contract (:func:`twin.runs.folder.check_run_folder`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from twin.review.inputs import SIGNALS, read_inputs, run_entity
from twin.review.inspect import read_scalar_series
from twin.runs.folder import METRICS_FILE, SCENARIO_FILE, SESSION_FILE, check_run_folder
from twin.runs.metrics import trajectory_metrics

VALUE_RTOL = 1e-12
VALUE_ATOL = 1e-12
METRIC_RTOL = 1e-9
METRIC_ATOL = 1e-12
#: Problems named in the one summary line; the rest are counted.
SHOWN_PROBLEMS = 3


@dataclass(frozen=True)
class SessionCheck:
    """What :func:`check_session` compared and every disagreement it found."""

    series: int  # series compared value by value
    metrics: int  # metric values compared
    problems: tuple[str, ...]

    @property
    def ok(self) -> bool:
        return not self.problems

    def summary_line(self) -> str:
        """One line: ``ok: ...`` or ``mismatch: N problems: first; second; ...``."""
        if self.ok:
            return (f"ok: {self.series} series match their CSV columns (|difference| <= "
                    f"{VALUE_ATOL:g} + {VALUE_RTOL:g} |value|) and {self.metrics} metrics match "
                    f"{METRICS_FILE} (relative {METRIC_RTOL:g})")
        shown = "; ".join(self.problems[:SHOWN_PROBLEMS])
        more = len(self.problems) - SHOWN_PROBLEMS
        return (f"mismatch: {len(self.problems)} problem{'s' if len(self.problems) > 1 else ''}: {shown}"
                + (f"; and {more} more" if more > 0 else ""))


def _close(a: float | None, b: float | None) -> bool:
    if a is None or b is None or not (math.isfinite(a) and math.isfinite(b)):
        return (a is None or not math.isfinite(a)) and (b is None or not math.isfinite(b))
    return abs(a - b) <= METRIC_ATOL + METRIC_RTOL * abs(b)


def check_session(run_dir: str | Path) -> SessionCheck:
    """Compare ``run_dir/session.rrd`` with the folder's CSVs and metrics (module docstring)."""
    run_dir = Path(run_dir)
    folder = read_inputs(run_dir)
    problems = list(check_run_folder(run_dir, required_files=(SCENARIO_FILE, METRICS_FILE),
                                     min_figures=0).problems)
    entities = {run_entity(key, s.column): (key, s.column)
                for key in folder.trajectories for s in SIGNALS}
    recorded = read_scalar_series(run_dir / SESSION_FILE, entities)
    series = 0
    for entity, (key, column) in entities.items():
        traj = folder.trajectories[key]
        where = f"{entity} against {key.trajectory_path}:{column}"
        if entity not in recorded:
            problems.append(f"{where}: not in the recording")
            continue
        t_ns, values = recorded[entity]
        csv = np.asarray(getattr(traj, column), dtype=float)
        if len(values) != len(csv):
            problems.append(f"{where}: {len(values)} samples in the recording, {len(csv)} in the CSV")
            continue
        series += 1
        offset_ns = np.abs(t_ns - np.round(np.asarray(traj.t) * 1e9).astype(np.int64))
        if offset_ns.max(initial=0) > 1:
            i = int(np.argmax(offset_ns))
            problems.append(f"{where}: sample {i} at {t_ns[i] * 1e-9:.9g} s in the recording, "
                            f"{traj.t[i]:.9g} s in the CSV")
            continue
        err = np.abs(values - csv)
        bad = ~(err <= VALUE_ATOL + VALUE_RTOL * np.abs(csv))
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            problems.append(f"{where}: {int(bad.sum())} values differ, first at t = {traj.t[i]:.6g} s "
                            f"({values[i]:.12g} recorded, {csv[i]:.12g} in the CSV)")
    compared = 0
    for key, traj in folder.trajectories.items():
        stored = folder.metrics.get(key)
        if stored is None:
            continue  # reported by check_run_folder
        fresh = trajectory_metrics(traj).to_dict()
        for name, value in stored.to_dict().items():
            compared += 1
            if not _close(value, fresh[name]):
                problems.append(f"{METRICS_FILE}: {key.stem}: {name} = {value!r}, the trajectory gives "
                                f"{fresh[name]!r}")
    return SessionCheck(series=series, metrics=compared, problems=tuple(problems))
