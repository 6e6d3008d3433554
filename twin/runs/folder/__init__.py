"""The run folder of docs/run-folder.md: layout, JSON files, the atomic
writer, the contract check. May use ``twin.scenario`` and ``twin.runs``' trajectory and metrics.

Its modules' public names are re-exported: ``from twin.runs.folder import atomic_run_folder``.
"""

from twin.runs.folder.layout import (PLANTS, FOLDER_MODE, RUN_MARKER, SCENARIO_FILE, CONTROLLERS_FILE,
                                     METRICS_FILE, SESSION_FILE, REPORT_FILE, TRAJECTORY_DIR, COMPARISON_FILE,
                                     EFFORT_DIR, FIGURE_DIR, VIDEO_DIR, RUN_FOLDER_FILES, CONTROLLER_KEYS, VERTEX_KEYS,
                                     VALIDATION_FILE, RUN_OWNED, PNG_SIGNATURE, RRD_SIGNATURE, RunKey)
from twin.runs.folder.jsonio import DESIGN_SET_KEY, json_ready, json_bytes, metrics_document, read_metrics
from twin.runs.folder.writer import (RunFolderWriter, written_entries, remove_stale_partials, atomic_run_folder,
                                     check_run_folder_target)
from twin.runs.folder.check import RunFolderCheck, check_run_folder

__all__ = [
    "PLANTS", "FOLDER_MODE", "RUN_MARKER", "SCENARIO_FILE", "CONTROLLERS_FILE", "METRICS_FILE",
    "SESSION_FILE", "REPORT_FILE", "TRAJECTORY_DIR", "COMPARISON_FILE", "EFFORT_DIR", "FIGURE_DIR", "VIDEO_DIR",
    "RUN_FOLDER_FILES",
    "CONTROLLER_KEYS", "VERTEX_KEYS", "VALIDATION_FILE", "RUN_OWNED", "PNG_SIGNATURE", "RRD_SIGNATURE",
    "RunKey", "DESIGN_SET_KEY", "json_ready", "json_bytes", "metrics_document", "read_metrics", "RunFolderWriter",
    "written_entries", "remove_stale_partials", "atomic_run_folder", "check_run_folder_target", "RunFolderCheck",
    "check_run_folder",
]
