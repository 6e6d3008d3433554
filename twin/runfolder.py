"""The run folder of DESIGN.md (What a run leaves behind), written atomically, and its check.

:func:`atomic_run_folder` builds the folder in a hidden sibling
``.<name>.<random>.partial`` (same parent, so the final rename is atomic) and
renames it to ``<name>`` only when the ``with`` block ends normally. On any
exception, ``KeyboardInterrupt`` included (SIGTERM too, under
:func:`twin.interrupts.signals_as_interrupt`), the partial folder (and any
parent folder it had to create) is removed and the exception propagates: a
failed or interrupted run leaves nothing behind. A run killed outright
(SIGKILL) cannot clean up; its partial folder is named
``.<name>.<pid>-<random>.partial`` and the next run into the same target
removes it once that process has ended (:func:`twin.tomlio.stale_siblings`).

An existing folder of the same name is replaced only if it is empty or is a
run folder (it holds the marker file :data:`RUN_MARKER`). The marker lists
the top-level entries the run wrote; replacing the folder replaces those and
keeps every other entry (a user's ``notes.txt``, a ``video/`` that
``belt-twin render`` added later), moved into the new folder. A marker of
an earlier version is empty: then the entries of :data:`RUN_OWNED` count as
written by the run. The old folder is renamed aside, the new one renamed
in, the kept entries moved over, the rest deleted, with SIGINT and SIGTERM
held back meanwhile (:func:`twin.interrupts.deferred_signals`). (Between the
two renames the name is briefly absent; POSIX has no portable atomic
exchange of two directories.)

:func:`check_run_folder` checks a folder against the contract (files present,
trajectory columns, JSON keys, PNG figures, no leftovers) and returns every
problem it finds; tests, ``review --check`` and ``validate`` reuse it.

Layout of the JSON files (insertion order kept, non-finite floats as ``null``):

- ``metrics.json``: ``{controller: {plant: {case: {metric: value}}}}`` with
  the keys of :data:`twin.metrics.METRIC_KEYS` (see :meth:`RunFolderWriter.write_metrics`);
- ``controllers.json``: ``{controller: {...}}`` with at least :data:`CONTROLLER_KEYS`,
  ``vertices`` a list of objects with at least :data:`VERTEX_KEYS`.
"""

from __future__ import annotations

import contextlib
import dataclasses
import enum
import json
import math
import os
import re
import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path, PurePosixPath
from typing import Iterable, Iterator, Mapping

import numpy as np

from twin.errors import ParameterError
from twin.metrics import METRIC_KEYS, StepMetrics
from twin.interrupts import deferred_signals
from twin.scenario import Scenario, load_scenario, save_scenario
from twin.tomlio import stale_siblings, temp_prefix, write_bytes_atomic
from twin.trajectory import TRAJECTORY_COLUMNS, Trajectory, read_trajectory

PLANTS = ("twin", "reduced")
FOLDER_MODE = 0o755
RUN_MARKER = ".belt-twin-run"  # an empty file: "this folder was written by belt-twin"
SCENARIO_FILE = "scenario.toml"
CONTROLLERS_FILE = "controllers.json"
METRICS_FILE = "metrics.json"
SESSION_FILE = "session.rrd"
REPORT_FILE = "report.md"
TRAJECTORY_DIR = "trajectories"
FIGURE_DIR = "figures"
VIDEO_DIR = "video"  # <controller>__twin__<case>.mp4, rendered by twin.render, logged by twin.review
#: Files of a complete run folder (``reproduce``), besides trajectories and figures.
RUN_FOLDER_FILES = (SCENARIO_FILE, CONTROLLERS_FILE, METRICS_FILE, SESSION_FILE, REPORT_FILE)
#: Keys every controller record of ``controllers.json`` has (DESIGN.md).
CONTROLLER_KEYS = ("state_names", "K", "sample_time", "objective", "solver_status", "certificate",
                   "vertices")
#: Keys every design-model vertex of a controller record has.
VERTEX_KEYS = ("A", "B1", "B2", "C2", "D2")
VALIDATION_FILE = "validation.json"  # belt-twin validate's whole result (twin.validation.run)
#: Top-level entries a run folder of an earlier version (empty marker) counts as its own.
RUN_OWNED = (RUN_MARKER, *RUN_FOLDER_FILES, "session.rbl", VALIDATION_FILE, TRAJECTORY_DIR, FIGURE_DIR)
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
RRD_SIGNATURE = b"RRF2"  # Rerun's .rrd stream header (0.41)
_NAME = re.compile(r"^[A-Za-z0-9_.-]+$")
_PARTIAL = re.compile(r"^\..*\.(partial|old|tmp)$")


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
    plant: str
    case: str

    def __post_init__(self):
        for name in ("controller", "plant", "case"):
            value = getattr(self, name)
            if not (isinstance(value, str) and _NAME.match(value) and "__" not in value
                    and not value.startswith(".")):
                raise ParameterError(name, value, "a name of letters, digits, '_', '.', '-' "
                                                  "without '__' or a leading '.'")
        if self.plant not in PLANTS:
            raise ParameterError("plant", self.plant, "one of " + ", ".join(PLANTS))

    @property
    def stem(self) -> str:
        """``<controller>__<plant>__<case>``."""
        return f"{self.controller}__{self.plant}__{self.case}"

    @property
    def trajectory_path(self) -> str:
        """Path of the trajectory inside the run folder, ``trajectories/<stem>.csv``."""
        return f"{TRAJECTORY_DIR}/{self.stem}.csv"

    @classmethod
    def from_stem(cls, stem: str) -> "RunKey":
        """Parse ``<controller>__<plant>__<case>``; :class:`ParameterError` otherwise."""
        parts = stem.split("__")
        if len(parts) != 3:
            raise ParameterError("trajectory", stem, "a name <controller>__<plant>__<case>")
        return cls(*parts)


# --------------------------------------------------------------------------- JSON


def json_ready(value):
    """``value`` as plain JSON types: numpy to Python, tuples to lists, non-finite floats to ``None``.

    Dicts keep their insertion order; objects with ``to_dict()`` and dataclasses
    are converted; enums become their values.

    Raises
    ------
    TypeError
        A value with no JSON form, or a dict key that is not a string.
    """
    if value is None or isinstance(value, (bool, str)):
        return value
    if isinstance(value, (int, np.integer)) and not isinstance(value, np.bool_):
        return int(value)
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    if isinstance(value, enum.Enum):
        return json_ready(value.value)
    if isinstance(value, Mapping):
        out = {}
        for k, v in value.items():
            if not isinstance(k, str):
                raise TypeError(f"JSON object keys must be strings, not {k!r}")
            out[k] = json_ready(v)
        return out
    if isinstance(value, (list, tuple, np.ndarray)):
        return [json_ready(v) for v in (value.tolist() if isinstance(value, np.ndarray) else value)]
    if hasattr(value, "to_dict"):
        return json_ready(value.to_dict())
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return json_ready({f.name: getattr(value, f.name) for f in dataclasses.fields(value)})
    raise TypeError(f"no JSON form for {type(value).__name__}: {value!r}")


def json_bytes(data) -> bytes:
    """UTF-8 JSON of :func:`json_ready` ``(data)``, indented, strict (no NaN), newline-terminated."""
    return (json.dumps(json_ready(data), indent=2, allow_nan=False) + "\n").encode()


def _no_constant(name: str):
    raise ValueError(f"{name} is not JSON (write null)")


def metrics_document(metrics: Mapping[RunKey, StepMetrics]) -> dict:
    """The ``metrics.json`` object ``{controller: {plant: {case: metrics}}}``, in insertion order."""
    doc: dict = {}
    for key, m in metrics.items():
        doc.setdefault(key.controller, {}).setdefault(key.plant, {})[key.case] = m.to_dict()
    return doc


def read_metrics(path: str | Path) -> dict[RunKey, StepMetrics]:
    """Read a ``metrics.json`` written by :meth:`RunFolderWriter.write_metrics`.

    Raises
    ------
    ParameterError
        ``metrics`` (the path) when the file is missing, not JSON or not the layout.
    """
    path = Path(path)
    try:
        data = json.loads(path.read_text(encoding="utf-8"), parse_constant=_no_constant)
    except (OSError, ValueError) as err:
        raise ParameterError("metrics", str(path), f"a readable metrics.json ({err})") from None
    expected = "{controller: {plant: {case: {" + ", ".join(METRIC_KEYS) + "}}}}"
    out = {}
    try:
        for controller, plants in data.items():
            for plant, cases in plants.items():
                for case, values in cases.items():
                    m = StepMetrics.from_dict(values)
                    if not all(v is None or (isinstance(v, (int, float)) and not isinstance(v, bool))
                               for v in values.values()):
                        raise ParameterError("metrics", values, "numbers or null")
                    out[RunKey(controller, plant, case)] = m
    except (AttributeError, ParameterError):
        raise ParameterError("metrics", str(path), expected) from None
    return out


# --------------------------------------------------------------------------- writing


def _relative(relpath: str) -> PurePosixPath:
    p = PurePosixPath(relpath)
    if p.is_absolute() or not p.parts or any(part in ("", ".", "..") for part in p.parts) \
            or "\\" in relpath:
        raise ParameterError("path", relpath, "a relative path inside the run folder")
    return p


class RunFolderWriter:
    """Writes files into the partial run folder; yielded by :func:`atomic_run_folder`.

    Every method takes a path relative to the run folder (``figures/x.png``),
    creates the sub-folders it needs, writes atomically and returns the
    absolute path written (inside the hidden partial folder until commit).
    """

    def __init__(self, partial: Path, final: Path):
        self.partial = partial  # where the files are now
        self.final = final  # where the folder will be after a successful run

    def path_for(self, relpath: str) -> Path:
        """Absolute path for ``relpath`` (parents created), for writers that take a path."""
        path = self.partial.joinpath(*_relative(relpath).parts)
        path.parent.mkdir(parents=True, exist_ok=True)
        return path

    def write_bytes(self, relpath: str, payload: bytes) -> Path:
        """Write ``payload`` to ``relpath``."""
        path = self.path_for(relpath)
        write_bytes_atomic(bytes(payload), path)
        return path

    def write_text(self, relpath: str, text: str) -> Path:
        """Write ``text`` as UTF-8 to ``relpath``."""
        return self.write_bytes(relpath, text.encode("utf-8"))

    def write_json(self, relpath: str, data) -> Path:
        """Write ``data`` as JSON (:func:`json_bytes`: insertion order, NaN as ``null``)."""
        return self.write_bytes(relpath, json_bytes(data))

    def write_scenario(self, scenario: Scenario) -> Path:
        """Write ``scenario.toml``, every parameter resolved."""
        path = self.path_for(SCENARIO_FILE)
        save_scenario(scenario, path)
        return path

    def write_trajectory(self, trajectory: Trajectory, *, controller: str, plant: str,
                         case: str) -> Path:
        """Write ``trajectories/<controller>__<plant>__<case>.csv``."""
        key = RunKey(controller, plant, case)
        path = self.path_for(key.trajectory_path)
        trajectory.write_csv(path)
        return path

    def write_metrics(self, metrics: Mapping[RunKey, StepMetrics]) -> Path:
        """Write ``metrics.json`` as :func:`metrics_document` ``(metrics)``."""
        return self.write_json(METRICS_FILE, metrics_document(metrics))

    def write_figure(self, filename: str, png: bytes) -> Path:
        """Write PNG bytes to ``figures/<filename>``; refuses anything that is not a PNG."""
        if not bytes(png[:8]) == PNG_SIGNATURE:
            raise ParameterError("figure", filename, "PNG bytes")
        if "/" in filename or not filename.endswith(".png"):
            raise ParameterError("figure", filename, "a file name ending in .png")
        return self.write_bytes(f"{FIGURE_DIR}/{filename}", png)


def _out_error(out, why: str) -> ParameterError:
    return ParameterError("--out", str(out), f"a writable folder ({why})")


def _replaceable(path: Path) -> bool:
    """An existing folder that may be replaced: empty, or a run folder (marker present)."""
    return path.is_dir() and not path.is_symlink() and (
        (path / RUN_MARKER).is_file() or not any(path.iterdir()))


def _check_target(final: Path, out) -> None:
    if not final.name or final.name in (".", ".."):
        raise _out_error(out, "a folder name is needed")
    if final.is_symlink():
        raise _out_error(out, "it is a symbolic link")
    if final.exists():
        if not final.is_dir():
            raise _out_error(out, "it exists and is not a folder")
        if not _replaceable(final):
            raise ParameterError("--out", str(out), "a new folder, an empty one or an earlier run "
                                                    "folder (this one holds other files; not replaced)")


def _make_parents(parent: Path, out) -> list[Path]:
    """Create ``parent`` and its missing ancestors; return the ones created, outermost first."""
    missing = []
    p = parent
    while not p.exists() and not p.is_symlink():
        missing.append(p)
        p = p.parent
    created = []
    try:
        for p in reversed(missing):
            p.mkdir()
            created.append(p)
        if not parent.is_dir():
            raise NotADirectoryError(f"{parent} is not a folder")
    except OSError as err:
        _remove_empty(created)
        raise _out_error(out, err.strerror or str(err)) from None
    return created


def _remove_empty(folders: list[Path]) -> None:
    for p in reversed(folders):
        with contextlib.suppress(OSError):
            p.rmdir()


def written_entries(folder: Path) -> set[str]:
    """Top-level entries of the run folder ``folder`` that a run wrote (its marker's list)."""
    try:
        listed = (folder / RUN_MARKER).read_text(encoding="utf-8").split("\n")
    except (OSError, UnicodeDecodeError):
        listed = []
    listed = {n for n in listed if n}
    return (listed | {RUN_MARKER}) if listed else set(RUN_OWNED)


def _commit(partial: Path, final: Path, out) -> None:
    """Rename ``partial`` to ``final``, replacing an existing run folder there but keeping
    the entries that run did not write (module docstring)."""
    _check_target(final, out)
    entries = sorted(p.name for p in partial.iterdir() if p.name != RUN_MARKER)
    write_bytes_atomic(("\n".join(entries) + "\n").encode() if entries else b"", partial / RUN_MARKER)
    with deferred_signals():
        if not final.exists():
            os.rename(partial, final)
            return
        aside = Path(tempfile.mkdtemp(dir=final.parent, prefix=temp_prefix(final.name), suffix=".old"))
        try:
            os.replace(final, aside)  # onto an empty folder: allowed by rename(2)
        except BaseException:
            aside.rmdir()
            raise
        try:
            os.rename(partial, final)
        except BaseException:
            os.replace(aside, final)  # put the old run back
            raise
        new = set(entries) | {RUN_MARKER}
        for name in sorted(set(os.listdir(aside)) - written_entries(aside) - new):
            os.rename(aside / name, final / name)  # not the run's: kept
        shutil.rmtree(aside, ignore_errors=True)


def remove_stale_partials(final: Path) -> None:
    """Delete the partial folders of ``final`` left by runs that were killed (module docstring).

    Only folders that hold :data:`RUN_MARKER` (written by belt-twin) and whose
    process has ended are removed.
    """
    for p in stale_siblings(final, ".partial"):
        if p.is_dir() and not p.is_symlink() and (p / RUN_MARKER).is_file():
            shutil.rmtree(p, ignore_errors=True)


@contextlib.contextmanager
def atomic_run_folder(out: str | os.PathLike) -> Iterator[RunFolderWriter]:
    """Build a run folder at ``out`` atomically (module docstring).

    Parameters
    ----------
    out
        The run folder to write (``runs/paper``); missing parents are created
        (and removed again if the run fails).

    Yields
    ------
    RunFolderWriter
        Writes into the hidden partial folder.

    Raises
    ------
    ParameterError
        ``--out``: the location cannot hold a run folder (no name, a file, a
        symbolic link, a folder holding other files, not writable).
    """
    if not isinstance(out, (str, os.PathLike)) or not os.fspath(out):
        raise _out_error(out, "a path is needed")
    final = Path(os.path.abspath(os.fspath(out)))
    _check_target(final, out)
    created = _make_parents(final.parent, out)
    remove_stale_partials(final)
    try:
        partial = Path(tempfile.mkdtemp(dir=final.parent, prefix=temp_prefix(final.name), suffix=".partial"))
        partial.chmod(FOLDER_MODE)  # mkdtemp makes it 0700; a run folder is for others to read
    except OSError as err:
        _remove_empty(created)
        raise _out_error(out, err.strerror or str(err)) from None
    try:
        (partial / RUN_MARKER).write_bytes(b"")
        yield RunFolderWriter(partial, final)
        _commit(partial, final, out)
    except BaseException:
        shutil.rmtree(partial, ignore_errors=True)
        _remove_empty(created)
        raise


# --------------------------------------------------------------------------- checking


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
        return json.loads(path.read_text(encoding="utf-8"), parse_constant=_no_constant)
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
    layout = "{controller: {plant: {case: {" + ", ".join(METRIC_KEYS) + "}}}}"
    if not isinstance(data, dict) or not all(
            isinstance(p, dict) and all(isinstance(c, dict) for c in p.values()) for p in data.values()):
        problems.append(f"{METRICS_FILE}: expected {layout}")
        return keys
    for controller, plants in data.items():
        for plant, cases in plants.items():
            for case, values in cases.items():
                where = f"{METRICS_FILE}: {controller}/{plant}/{case}"
                try:
                    keys.add(RunKey(controller, plant, case))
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


def check_run_folder(path: str | Path, *, required_files: Iterable[str] = RUN_FOLDER_FILES,
                     required_figures: Iterable[str] = (), min_trajectories: int = 1,
                     min_figures: int = 1) -> RunFolderCheck:
    """Check a run folder against the DESIGN.md contract; every problem is listed.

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
        ``metrics.json`` have the layout and keys of the module docstring;
        every trajectory is named ``<controller>__<plant>__<case>.csv``, has
        exactly :data:`~twin.trajectory.TRAJECTORY_COLUMNS` and finite values;
        metrics and trajectories name the same runs and only controllers of
        ``controllers.json``; figures are PNG; the recording starts like an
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
    leftovers = sorted(str(p.relative_to(root)) for p in root.rglob(".*") if _PARTIAL.match(p.name))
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

    runs = set()
    tdir = root / TRAJECTORY_DIR
    files = sorted(tdir.iterdir()) if tdir.is_dir() else []
    for f in files:
        where = f"{TRAJECTORY_DIR}/{f.name}"
        if f.name.startswith(".") and _PARTIAL.match(f.name):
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
