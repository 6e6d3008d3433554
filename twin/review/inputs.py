"""The run folder as the review reads it, the recording's constants and its entity naming."""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping

import rerun as rr

from twin.errors import ParameterError
from twin.runs.folder import (CONTROLLERS_FILE, FIGURE_DIR, METRICS_FILE, PLANTS, REPORT_FILE, SCENARIO_FILE,
                              TRAJECTORY_DIR, VIDEO_DIR, RunKey, read_metrics)
from twin.runs.metrics import StepMetrics
from twin.runs.trajectory import Trajectory, read_trajectory
from twin.scenario import Scenario, load_scenario
from twin.scenario.parameters import InertiaBox

APPLICATION_ID = "belt_twin"
TIMELINE = "time"  # duration timeline, s
REFERENCE_ENTITY = "/reference"
SUMMARY_ENTITY = "/documents/summary"
REPORT_ENTITY = "/documents/report"
_NAME = re.compile(r"^[A-Za-z0-9_.-]+$")
_CASE_ORDER = tuple(c.name for c in InertiaBox().cases())


@dataclass(frozen=True)
class Signal:
    """One trajectory column as it appears in the recording."""

    column: str  # CSV column
    entity: str  # last part of the entity path
    label: str  # words for titles and legends
    unit: str


SIGNALS = (
    Signal("theta_l", "load_angle", "load angle", "rad"),
    Signal("theta_d", "drive_angle", "drive angle", "rad"),
    Signal("omega_l", "load_speed", "load speed", "rad/s"),
    Signal("omega_d", "drive_speed", "drive speed", "rad/s"),
    Signal("tau", "input_torque", "input torque", "N m"),
    Signal("backlash_angle", "backlash_angle", "backlash angle (load side)", "rad"),
    Signal("friction_d", "friction_drive", "drive LuGre friction", "N m"),
    Signal("friction_l", "friction_load", "load LuGre friction", "N m"),
)
_SIGNAL = {s.column: s for s in SIGNALS}


def run_entity(key: RunKey, column: str) -> str:
    """Entity path of trajectory column ``column`` (``theta_l``, ...) of run ``key``."""
    return f"/{key.plant_kind}/{key.controller}/{key.case}/{_SIGNAL[column].entity}"


def mismatch_entity(controller: str, case: str, column: str) -> str:
    """Entity path of twin minus reduced for ``column`` of ``controller`` at ``case``."""
    return f"/mismatch/{controller}/{case}/{_SIGNAL[column].entity}"


def mechanism_entity(case: str, controller: str) -> str:
    """Root entity of the 3D mechanism moved by the twin run of ``controller`` at ``case``."""
    return f"/mechanism/{case}/{controller}"


def _part(name: str) -> str:
    return name if _NAME.match(name) else rr.escape_entity_path_part(name)


# --------------------------------------------------------------------------- run folder


@dataclass(frozen=True, eq=False)
class ReviewInputs:
    """What :func:`write_session` reads from a run folder."""

    path: Path
    scenario: Scenario
    controllers: Mapping[str, Mapping]  # controllers.json, {} when absent
    metrics: Mapping[RunKey, StepMetrics]  # metrics.json, {} when absent
    trajectories: Mapping[RunKey, Trajectory]
    videos: tuple[Path, ...]  # video/*.mp4 and *.mp4
    figures: tuple[Path, ...]  # figures/*.png
    report: str | None  # report.md

    @property
    def controller_names(self) -> tuple[str, ...]:
        """Controllers with a trajectory, in the order of ``controllers.json``, then sorted."""
        names = list(self.controllers)
        names += sorted({k.controller for k in self.trajectories} - set(names))
        return tuple(c for c in names if any(k.controller == c for k in self.trajectories))

    @property
    def cases(self) -> tuple[str, ...]:
        """Cases with a trajectory: ``vertex1..4``, then any others (samples) sorted."""
        names = {k.case for k in self.trajectories}
        return tuple(c for c in _CASE_ORDER if c in names) + tuple(sorted(names - set(_CASE_ORDER)))

    def keys(self) -> tuple[RunKey, ...]:
        """Every run in display order: case, controller, plant (twin first)."""
        order = {c: i for i, c in enumerate(self.controller_names)}
        cases = {c: i for i, c in enumerate(self.cases)}
        return tuple(sorted(self.trajectories, key=lambda k: (
            cases[k.case], order[k.controller], PLANTS.index(k.plant_kind))))


def read_inputs(run_dir: str | Path) -> ReviewInputs:
    """Read a run folder for the review; :class:`ParameterError` names what is missing or corrupt.

    Needed: ``scenario.toml`` and at least one ``trajectories/*.csv``. Used
    when present (and then they must be valid): ``controllers.json``,
    ``metrics.json``, ``report.md``, ``figures/*.png``, ``video/*.mp4``.
    """
    path = Path(run_dir)
    if not path.is_dir():
        raise ParameterError("run_dir", str(path), "an existing run folder")
    if not (path / SCENARIO_FILE).is_file():
        raise ParameterError("run_dir", str(path), f"a run folder with {SCENARIO_FILE}")
    scenario = load_scenario(path / SCENARIO_FILE)
    files = sorted((path / TRAJECTORY_DIR).glob("*.csv")) if (path / TRAJECTORY_DIR).is_dir() else []
    if not files:
        raise ParameterError("run_dir", str(path), f"a run folder with {TRAJECTORY_DIR}/"
                             "<controller>__<plant_kind>__<case>.csv")
    trajectories = {RunKey.from_stem(f.stem): read_trajectory(f) for f in files}
    controllers = _read_controllers(path / CONTROLLERS_FILE)
    metrics = read_metrics(path / METRICS_FILE) if (path / METRICS_FILE).is_file() else {}
    videos = tuple(sorted((path / VIDEO_DIR).glob("*.mp4")) + sorted(path.glob("*.mp4")))
    figures = tuple(sorted((path / FIGURE_DIR).glob("*.png")))
    report = None
    if (path / REPORT_FILE).is_file():
        try:
            report = (path / REPORT_FILE).read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as err:
            raise ParameterError("report", str(path / REPORT_FILE), f"a UTF-8 text ({err})") from None
    return ReviewInputs(path, scenario, controllers, metrics, trajectories, videos, figures, report)


def _read_controllers(path: Path) -> dict[str, Mapping]:
    """``controllers.json`` as ``{controller: record}``; ``{}`` when the file is absent."""
    if not path.is_file():
        return {}
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
        raise ParameterError("controllers", str(path), f"a readable controllers.json ({err})") from None
    if not (isinstance(data, dict) and all(isinstance(v, dict) for v in data.values())):
        raise ParameterError("controllers", str(path), "an object {controller: {...}}")
    return data
