"""A run folder written atomically: :func:`atomic_run_folder` and its :class:`RunFolderWriter`.

:func:`atomic_run_folder` builds the folder in a hidden sibling
``.<name>.<random>.partial`` (same parent, so the final rename is atomic) and
renames it to ``<name>`` only when the ``with`` block ends normally. On any
exception, ``KeyboardInterrupt`` included, the partial folder (and any parent
folder it had to create) is removed and the exception propagates: a failed
or interrupted run leaves nothing behind. An existing folder of the same name
is replaced only if it is empty or is a run folder (it holds the marker file
:data:`~twin.runs.folder.layout.RUN_MARKER`); it is renamed aside, the new
folder renamed in, then the old one deleted. (Between those two renames the
name is briefly absent; POSIX has no portable atomic exchange of two directories.)
"""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
from pathlib import Path, PurePosixPath
from typing import Iterator, Mapping

from twin.errors import ParameterError
from twin.process.interrupts import deferred_signals
from twin.runs.folder.jsonio import json_bytes, metrics_document
from twin.runs.folder.layout import (FIGURE_DIR, FOLDER_MODE, METRICS_FILE, PNG_SIGNATURE, RUN_MARKER,
                                     RUN_OWNED, RunKey, SCENARIO_FILE)
from twin.runs.metrics import StepMetrics
from twin.runs.trajectory import Trajectory
from twin.scenario import Scenario, save_scenario
from twin.scenario.tomlio import check_writable_folder, stale_siblings, temp_prefix, write_bytes_atomic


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

    def write_trajectory(self, trajectory: Trajectory, *, controller: str, plant_kind: str,
                         case: str) -> Path:
        """Write ``trajectories/<controller>__<plant_kind>__<case>.csv``."""
        key = RunKey(controller, plant_kind, case)
        path = self.path_for(key.trajectory_path)
        trajectory.write_csv(path)
        return path

    def write_metrics(self, metrics: Mapping[RunKey, StepMetrics], design_set=None) -> Path:
        """Write ``metrics.json`` as :func:`metrics_document` ``(metrics, design_set)``."""
        return self.write_json(METRICS_FILE, metrics_document(metrics, design_set))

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


def check_run_folder_target(out: str | os.PathLike) -> Path:
    """The checks of ``out`` that :func:`atomic_run_folder` makes before it creates anything (a name, not a file
    or a link, not a folder of other files), for a command to refuse a bad ``--out`` before its work; the
    absolute path. Whether its parent can be written is checked when the folder is made.

    Raises
    ------
    ParameterError
        ``--out``, as :func:`atomic_run_folder` would.
    """
    if not isinstance(out, (str, os.PathLike)) or not os.fspath(out):
        raise _out_error(out, "a path is needed")
    final = Path(os.path.abspath(os.fspath(out)))
    _check_target(final, out)
    return final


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
    final = check_run_folder_target(out)
    created = _make_parents(final.parent, out)
    try:
        check_writable_folder(final.parent, name="--out", value=out)
    except ParameterError:
        _remove_empty(created)
        raise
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
