""":func:`check_run_folder`: a folder against the run-folder contract, every problem found.

Files present, trajectory columns, JSON keys, PNG figures, no leftovers;
tests, ``review --check`` and ``validate`` reuse it.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable

from twin.errors import ParameterError
from twin.runs.folder.jsonio import DESIGN_SET_KEY, reject_json_constant
from twin.runs.folder.layout import (COMPARISON_FILE, CONTROLLERS_FILE, CONTROLLER_KEYS, EFFORT_DIR, FIGURE_DIR,
                                     LAW_KEYS,
                                     METRICS_FILE, PARTIAL_NAME, PNG_SIGNATURE, RRD_SIGNATURE, RUN_FOLDER_FILES,
                                     RUN_MARKER, RunKey, SCENARIO_FILE, SESSION_FILE, TRAJECTORY_DIR,
                                     VERTEX_KEYS)
from twin.runs.metrics import METRIC_KEYS
from twin.runs.trajectory import TRAJECTORY_COLUMNS, read_trajectory
from twin.scenario import load_scenario


@dataclass(frozen=True)
class RunFolderCheck:
    """What :func:`check_run_folder` found: the runs it saw and every problem."""

    path: str
    runs: tuple[RunKey, ...]  # from the trajectory file names, sorted
    problems: tuple[str, ...]

    @property
    def ok(self) -> bool:
        """No problem found."""
        return not self.problems


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _is_matrix(v) -> bool:
    return (isinstance(v, list) and len(v) > 0 and all(isinstance(r, list) for r in v)
            and len({len(r) for r in v}) == 1 and all(_is_number(x) for r in v for x in r))


def _load_json(path: Path, problems: list[str]):
    """Strict JSON (``NaN``, ``Infinity`` refused); ``None`` and a problem when it is not."""
    try:
        return json.loads(path.read_text(encoding="utf-8"), parse_constant=reject_json_constant)
    except (OSError, ValueError) as err:  # JSONDecodeError and UnicodeDecodeError are ValueErrors
        problems.append(f"{path.name}: not valid JSON ({err})")
        return None


def _check_controllers(data, problems: list[str]) -> set[str]:
    if not isinstance(data, dict) or not data:
        problems.append(f"{CONTROLLERS_FILE}: expected a non-empty object {{controller: {{...}}}}")
        return set()
    for name, record in data.items():
        if not isinstance(record, dict):
            problems.append(f"{CONTROLLERS_FILE}: {name}: expected an object")
            continue
        if record.get("law") == "state_space":  # a user's own law (twin.design.user_designs)
            missing = [k for k in LAW_KEYS if k not in record]
            bad = [k for k in ("A", "B", "C", "D") if k in record and not _is_matrix(record[k])]
            if missing or bad:
                problems.append(f"{CONTROLLERS_FILE}: {name}: " + "; ".join(
                    ([f"missing keys {', '.join(missing)}"] if missing else [])
                    + ([f"{', '.join(bad)} not matrices of finite numbers"] if bad else [])))
            continue
        missing = [k for k in CONTROLLER_KEYS if k not in record]
        if missing:
            problems.append(f"{CONTROLLERS_FILE}: {name}: missing keys {', '.join(missing)}")
        if "K" in record and not _is_matrix(record["K"]):
            problems.append(f"{CONTROLLERS_FILE}: {name}: K is not a matrix of finite numbers")
        names = record.get("state_names")
        if "state_names" in record and not (isinstance(names, list) and names
                                            and all(isinstance(s, str) for s in names)):
            problems.append(f"{CONTROLLERS_FILE}: {name}: state_names is not a list of names")
        elif _is_matrix(record.get("K")) and len(record["K"][0]) != len(names):
            problems.append(f"{CONTROLLERS_FILE}: {name}: K has {len(record['K'][0])} columns "
                            f"for {len(names)} state_names")
        vertices = record.get("vertices")
        if "vertices" in record:
            if not (isinstance(vertices, list) and vertices and all(isinstance(v, dict) for v in vertices)):
                problems.append(f"{CONTROLLERS_FILE}: {name}: vertices is not a list of objects")
            else:
                for i, v in enumerate(vertices):
                    bad = [k for k in VERTEX_KEYS if not _is_matrix(v.get(k))]
                    if bad:
                        problems.append(f"{CONTROLLERS_FILE}: {name}: vertex {i}: "
                                        f"{', '.join(bad)} missing or not matrices")
    return set(data)


def _check_metrics(data, problems: list[str]) -> set[RunKey]:
    keys: set[RunKey] = set()
    layout = "{controller: {plant_kind: {case: {" + ", ".join(METRIC_KEYS) + "}}}}"
    if not isinstance(data, dict) or not all(
            isinstance(p, dict) and (k == DESIGN_SET_KEY or all(isinstance(c, dict) for c in p.values()))
            for k, p in data.items()):
        problems.append(f"{METRICS_FILE}: expected {layout}")
        return keys
    for controller, plants in data.items():
        if controller == DESIGN_SET_KEY:
            if not isinstance(plants.get("source"), str) or not isinstance(plants.get("designs"), dict):
                problems.append(f"{METRICS_FILE}: {DESIGN_SET_KEY}: expected its source and designs")
            continue
        for plant_kind, cases in plants.items():
            for case, values in cases.items():
                where = f"{METRICS_FILE}: {controller}/{plant_kind}/{case}"
                try:
                    keys.add(RunKey(controller, plant_kind, case))
                except ParameterError as err:
                    problems.append(f"{where}: {err}")
                if not isinstance(values, dict) or set(values) != set(METRIC_KEYS):
                    problems.append(f"{where}: expected exactly the keys {', '.join(METRIC_KEYS)}")
                    continue
                for k, v in values.items():
                    if not (_is_number(v) or (v is None and k == "settling_time_s")):
                        problems.append(f"{where}: {k} = {v!r} is not a finite number"
                                        + (" or null" if k == "settling_time_s" else ""))
    return keys


def _check_trajectories(root: Path, folder: str, problems: list[str]) -> set[RunKey]:
    """The runs of ``root/folder/*.csv``: names, columns, finite values (problems appended)."""
    runs = set()
    tdir = root / folder
    files = sorted(tdir.iterdir()) if tdir.is_dir() else []
    for f in files:
        where = f"{folder}/{f.name}"
        if f.name.startswith(".") and PARTIAL_NAME.match(f.name):
            continue  # reported as a leftover
        if f.suffix != ".csv" or not f.is_file():
            problems.append(f"{where}: not a trajectory CSV")
            continue
        try:
            key = RunKey.from_stem(f.stem)
        except ParameterError as err:
            problems.append(f"{where}: {err}")
            continue
        runs.add(key)
        header = f.open(encoding="utf-8", errors="replace").readline().strip()
        if tuple(header.split(",")) != TRAJECTORY_COLUMNS:
            problems.append(f"{where}: columns {header!r}, expected {','.join(TRAJECTORY_COLUMNS)}")
            continue
        try:
            if not read_trajectory(f).finite():
                problems.append(f"{where}: non-finite values")
        except ParameterError as err:
            problems.append(f"{where}: {err.expected}")
    return runs


def _check_effort_runs(root: Path, problems: list[str]) -> None:
    """``effort/``: every design of ``comparison.json`` has its effort runs at the paper's case and
    its worst vertex (trajectories like the others)."""
    runs = _check_trajectories(root, EFFORT_DIR, problems)
    doc = _load_json(root / COMPARISON_FILE, problems)
    if not isinstance(doc, dict) or not isinstance(doc.get("designs"), dict):
        problems.append(f"{COMPARISON_FILE}: no designs")
        return
    for name, d in doc["designs"].items():
        cases = {doc.get("paper_case"), d.get("worst_vertex") if isinstance(d, dict) else None}
        for case in sorted(c for c in cases if isinstance(c, str)):
            if RunKey(name, "twin", case) not in runs:
                problems.append(f"{EFFORT_DIR}/: no effort run {name}__twin__{case}.csv of {COMPARISON_FILE}")


def check_run_folder(path: str | Path, *, required_files: Iterable[str] = RUN_FOLDER_FILES,
                     required_figures: Iterable[str] = (), min_trajectories: int = 1,
                     min_figures: int = 1) -> RunFolderCheck:
    """Check a run folder against its contract (docs/run-folder.md); every problem is listed.

    Parameters
    ----------
    path
        The run folder.
    required_files
        Top-level files that must exist and be non-empty (default: the whole
        contract, :data:`RUN_FOLDER_FILES`). Those present are checked in any case.
    required_figures
        File names that must exist in ``figures/`` (e.g. the paper's Figures 5-8).
    min_trajectories, min_figures
        Fewest ``trajectories/*.csv`` and ``figures/*.png`` accepted.

    Returns
    -------
    RunFolderCheck
        ``ok`` when nothing is wrong. Checked: the marker; required files
        non-empty; ``scenario.toml`` loads; ``controllers.json`` and
        ``metrics.json`` have the layout and keys of :mod:`twin.runs.folder.jsonio`;
        every trajectory is named ``<controller>__<plant_kind>__<case>.csv``, has
        exactly :data:`~twin.runs.trajectory.TRAJECTORY_COLUMNS` and finite values;
        metrics and trajectories name the same runs and only controllers of
        ``controllers.json``; with a ``comparison.json``, ``effort/`` holds the
        effort runs of each of its designs at the paper's case and its worst
        vertex, checked like the trajectories; figures are PNG; the recording starts like an
        ``.rrd``; no partial or temporary file is left.
    """
    root = Path(path)
    problems: list[str] = []
    if not root.is_dir():
        return RunFolderCheck(str(root), (), (f"{root}: not a folder",))
    if not (root / RUN_MARKER).is_file():
        problems.append(f"{RUN_MARKER}: missing (not written by belt-twin)")
    for name in required_files:
        f = root / name
        if not f.is_file():
            problems.append(f"{name}: missing")
        elif f.stat().st_size == 0:
            problems.append(f"{name}: empty")
    leftovers = sorted(str(p.relative_to(root)) for p in root.rglob(".*") if PARTIAL_NAME.match(p.name))
    problems += [f"{p}: partial or temporary file left behind" for p in leftovers]

    if (root / SCENARIO_FILE).is_file():
        try:
            load_scenario(root / SCENARIO_FILE)
        except ParameterError as err:
            problems.append(f"{SCENARIO_FILE}: {err}")
    controllers = None
    if (root / CONTROLLERS_FILE).is_file():
        data = _load_json(root / CONTROLLERS_FILE, problems)
        controllers = _check_controllers(data, problems) if data is not None else set()
    metric_keys = None
    if (root / METRICS_FILE).is_file():
        data = _load_json(root / METRICS_FILE, problems)
        metric_keys = _check_metrics(data, problems) if data is not None else set()

    runs = _check_trajectories(root, TRAJECTORY_DIR, problems)
    if (root / COMPARISON_FILE).is_file():
        _check_effort_runs(root, problems)
    if len(runs) < min_trajectories:
        problems.append(f"{TRAJECTORY_DIR}/: {len(runs)} trajectories, expected at least {min_trajectories}")
    if metric_keys is not None:
        for key in sorted(runs - metric_keys):
            problems.append(f"{METRICS_FILE}: no metrics for the trajectory {key.stem}")
        for key in sorted(metric_keys - runs):
            problems.append(f"{METRICS_FILE}: metrics for {key.stem} without its trajectory")
    if controllers is not None:
        used = {k.controller for k in runs} | {k.controller for k in (metric_keys or ())}
        for name in sorted(used - controllers):
            problems.append(f"{CONTROLLERS_FILE}: no record for the controller {name}")

    fdir = root / FIGURE_DIR
    pngs = sorted(p for p in fdir.glob("*.png")) if fdir.is_dir() else []
    for p in pngs:
        with p.open("rb") as fh:
            if fh.read(8) != PNG_SIGNATURE:
                problems.append(f"{FIGURE_DIR}/{p.name}: not a PNG image")
    for name in required_figures:
        if not (fdir / name).is_file():
            problems.append(f"{FIGURE_DIR}/{name}: missing")
    if len(pngs) < min_figures:
        problems.append(f"{FIGURE_DIR}/: {len(pngs)} figures, expected at least {min_figures}")
    session = root / SESSION_FILE
    if session.is_file() and session.stat().st_size > 0:
        with session.open("rb") as fh:
            if fh.read(len(RRD_SIGNATURE)) != RRD_SIGNATURE:
                problems.append(f"{SESSION_FILE}: not a Rerun recording")
    return RunFolderCheck(str(root), tuple(sorted(runs)), tuple(problems))
