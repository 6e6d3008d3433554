"""The run folder's layout (docs/run-folder.md): its file names, the
keys its JSON files carry, and :class:`RunKey`, the ``controller x plant x case`` of a run.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from twin.errors import ParameterError

PLANTS = ("twin", "reduced")
FOLDER_MODE = 0o755
RUN_MARKER = ".belt-twin-run"  # an empty file: "this folder was written by belt-twin"
SCENARIO_FILE = "scenario.toml"
CONTROLLERS_FILE = "controllers.json"
METRICS_FILE = "metrics.json"
SESSION_FILE = "session.rrd"
REPORT_FILE = "report.md"
TRAJECTORY_DIR = "trajectories"
COMPARISON_FILE = "comparison.json"  # reproduce, compare: the effort-matched comparison (twin.paper.comparison)
EFFORT_DIR = "effort"  # the comparison's effort runs: <controller>__twin__<case>.csv, exact angles
FIGURE_DIR = "figures"
VIDEO_DIR = "video"  # <controller>__twin__<case>.mp4, rendered by twin.render, logged by twin.review
#: Files of a complete run folder (``reproduce``), besides trajectories and figures.
RUN_FOLDER_FILES = (SCENARIO_FILE, CONTROLLERS_FILE, METRICS_FILE, SESSION_FILE, REPORT_FILE)
#: Keys every controller record of ``controllers.json`` has (docs/run-folder.md).
CONTROLLER_KEYS = ("state_names", "K", "sample_time", "objective", "solver_status", "certificate",
                   "vertices")
#: Keys every record of a user's own law has (``"law": "state_space"``, :mod:`twin.design.user_designs`).
LAW_KEYS = ("law", "A", "B", "C", "D", "inputs", "outputs", "sample_time", "loop_certificate")
#: Keys every design-model vertex of a controller record has.
VERTEX_KEYS = ("A", "B1", "B2", "C2", "D2")
VALIDATION_FILE = "validation.json"  # belt-twin validate's whole result (twin.validation.run)
#: Top-level entries a run folder of an earlier version (empty marker) counts as its own.
RUN_OWNED = (RUN_MARKER, *RUN_FOLDER_FILES, "session.rbl", VALIDATION_FILE, TRAJECTORY_DIR, FIGURE_DIR)
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
RRD_SIGNATURE = b"RRF2"  # Rerun's .rrd stream header (0.41)
_NAME = re.compile(r"^[A-Za-z0-9_.-]+$")
PARTIAL_NAME = re.compile(r"^\..*\.(partial|old|tmp)$")


@dataclass(frozen=True, order=True)
class RunKey:
    """One ``controller x plant x case`` run; names its trajectory file.

    Raises
    ------
    ParameterError
        A name that is empty, starts with ``.``, holds ``__`` or a character
        other than letters, digits, ``_``, ``.``, ``-``; a plant not in :data:`PLANTS`.
    """

    controller: str
    plant_kind: str
    case: str

    def __post_init__(self):
        for name in ("controller", "plant_kind", "case"):
            value = getattr(self, name)
            if not (isinstance(value, str) and _NAME.match(value) and "__" not in value
                    and not value.startswith(".")):
                raise ParameterError(name, value, "a name of letters, digits, '_', '.', '-' "
                                                  "without '__' or a leading '.'")
        if self.plant_kind not in PLANTS:
            raise ParameterError("plant_kind", self.plant_kind, "one of " + ", ".join(PLANTS))

    @property
    def stem(self) -> str:
        """``<controller>__<plant_kind>__<case>``."""
        return f"{self.controller}__{self.plant_kind}__{self.case}"

    @property
    def trajectory_path(self) -> str:
        """Path of the trajectory inside the run folder, ``trajectories/<stem>.csv``."""
        return f"{TRAJECTORY_DIR}/{self.stem}.csv"

    @classmethod
    def from_stem(cls, stem: str) -> "RunKey":
        """Parse ``<controller>__<plant_kind>__<case>``; :class:`ParameterError` otherwise."""
        parts = stem.split("__")
        if len(parts) != 3:
            raise ParameterError("trajectory", stem, "a name <controller>__<plant_kind>__<case>")
        return cls(*parts)
