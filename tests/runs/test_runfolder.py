"""The atomic run folder and the run-folder contract check."""

from __future__ import annotations

import json
import math
import os
import struct
import zlib
from pathlib import Path

import numpy as np
import pytest

from twin.errors import ParameterError
from twin.runs.folder import (CONTROLLER_KEYS, RUN_FOLDER_FILES, RUN_MARKER, RunKey, atomic_run_folder,
                              check_run_folder, json_bytes, read_metrics)
from twin.runs.metrics import METRIC_KEYS, StepMetrics
from twin.runs.trajectory import TRAJECTORY_COLUMNS, Trajectory, read_trajectory
from twin.scenario import Scenario

KEYS = (RunKey("hinf", "reduced", "vertex1"), RunKey("hinf", "twin", "vertex1"))


def _png() -> bytes:
    """A valid 1x1 grey PNG, built by hand (no plotting library in this test)."""
    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", 1, 1, 8, 0, 0, 0, 0))
            + chunk(b"IDAT", zlib.compress(b"\x00\x80")) + chunk(b"IEND", b""))


def _trajectory(seed: int) -> Trajectory:
    rng = np.random.default_rng(seed)
    data = rng.standard_normal((50, len(TRAJECTORY_COLUMNS)))
    data[:, 0] = np.arange(50) * 1e-3
    return Trajectory.from_array(data)


def _controller_record() -> dict:
    eye = np.eye(2)
    return {"state_names": ["theta_l", "int_e"], "K": np.array([[1.0, 2.0]]), "sample_time": 1e-3,
            "objective": "gamma", "gamma": 0.5, "solver_status": "optimal", "certificate": {"stable": True},
            "vertices": [{"A": eye, "B1": eye[:, :1], "B2": eye[:, :1], "C2": eye[:1], "D2": eye[:1, :1]}]}


def _write_complete(run) -> None:
    run.write_scenario(Scenario())
    run.write_json("controllers.json", {"hinf": _controller_record()})
    metrics = {}
    for i, key in enumerate(KEYS):
        run.write_trajectory(_trajectory(i), controller=key.controller, plant_kind=key.plant_kind, case=key.case)
        metrics[key] = StepMetrics(None if i else 0.8, 1.0, 1e-3, 0.2, 0.5, 1e-4, 1e-5)
    run.write_metrics(metrics)
    run.write_figure("fig5_load_angle.png", _png())
    run.write_bytes("session.rrd", b"RRF2" + bytes(16))
    run.write_text("report.md", "# report\n")


@pytest.fixture
def good(tmp_path) -> Path:
    out = tmp_path / "runs" / "paper"
    with atomic_run_folder(out) as run:
        _write_complete(run)
    return out


def test_a_complete_run_folder_meets_the_contract(good):
    check = check_run_folder(good, required_figures=("fig5_load_angle.png",))
    assert check.ok, check.problems
    assert check.runs == tuple(sorted(KEYS))
    names = sorted(p.name for p in good.iterdir())
    assert names == sorted([*RUN_FOLDER_FILES, RUN_MARKER, "trajectories", "figures"])
    assert sorted(p.name for p in (good / "trajectories").iterdir()) == [
        "hinf__reduced__vertex1.csv", "hinf__twin__vertex1.csv"]
    assert list(good.parent.iterdir()) == [good]  # no hidden partial sibling
    assert read_trajectory(good / "trajectories" / "hinf__twin__vertex1.csv").equals(_trajectory(1))


def test_metrics_json_is_nested_strict_json_and_reads_back(good):
    text = (good / "metrics.json").read_text()
    data = json.loads(text)
    assert list(data) == ["hinf"] and list(data["hinf"]) == ["reduced", "twin"]
    assert tuple(data["hinf"]["twin"]["vertex1"]) == METRIC_KEYS
    assert data["hinf"]["twin"]["vertex1"]["settling_time_s"] is None
    back = read_metrics(good / "metrics.json")
    assert back[KEYS[0]].settling_time_s == 0.8 and back[KEYS[1]].settling_time_s is None


def test_json_keeps_insertion_order_and_writes_nan_as_null():
    data = {"z": 1, "a": [np.float64(math.nan), np.int64(3), math.inf], "m": np.eye(2), "b": (True, None)}
    text = json_bytes(data).decode()
    assert json.loads(text) == {"z": 1, "a": [None, 3, None], "m": [[1.0, 0.0], [0.0, 1.0]], "b": [True, None]}
    assert list(json.loads(text)) == ["z", "a", "m", "b"]
    assert "NaN" not in text and "Infinity" not in text
    with pytest.raises(TypeError):
        json_bytes({1: "not a string key"})


@pytest.mark.parametrize("error", [RuntimeError("boom"), KeyboardInterrupt()])
def test_a_failed_or_interrupted_run_leaves_nothing(tmp_path, error):
    out = tmp_path / "a" / "b" / "paper"
    with pytest.raises(type(error)):
        with atomic_run_folder(out) as run:
            _write_complete(run)
            assert run.partial.parent == out.parent and run.partial.name.startswith(".paper.")
            raise error
    assert list(tmp_path.iterdir()) == []  # the parents it created are gone too


def test_an_earlier_run_is_replaced_and_survives_a_failed_run(good):
    (good / "stale.txt").write_text("from the earlier run")
    with pytest.raises(RuntimeError):
        with atomic_run_folder(good) as run:
            run.write_text("report.md", "half")
            raise RuntimeError
    assert (good / "stale.txt").is_file() and (good / "report.md").read_text() == "# report\n"
    with atomic_run_folder(good) as run:
        _write_complete(run)
        run.write_text("report.md", "# second\n")
    # the replacement keeps what the run did not write (stale.txt) and replaces what it did
    assert (good / "stale.txt").read_text() == "from the earlier run"
    assert (good / "report.md").read_text() == "# second\n"
    assert list(good.parent.iterdir()) == [good]
    assert check_run_folder(good).ok


def test_a_failing_final_rename_puts_the_earlier_run_back(good, monkeypatch):
    real_rename = os.rename

    def failing_rename(src, dst):
        if Path(src).name.endswith(".partial"):
            raise OSError(28, "No space left on device")
        return real_rename(src, dst)

    monkeypatch.setattr(os, "rename", failing_rename)
    with pytest.raises(OSError):
        with atomic_run_folder(good) as run:
            _write_complete(run)
    assert (good / "report.md").read_text() == "# report\n"
    assert list(good.parent.iterdir()) == [good]


def test_a_first_write_shows_nothing_under_its_name_until_it_is_complete(tmp_path):
    """The folder does not exist yet: while the run writes, its name is absent and only the hidden partial
    sibling holds the files; the name appears, complete, when the block ends."""
    out = tmp_path / "new" / "paper"
    with atomic_run_folder(out) as run:
        _write_complete(run)
        assert not out.exists()
        assert [p.name for p in out.parent.iterdir()] == [run.partial.name]
        assert run.partial.name.startswith(".paper.") and run.partial.name.endswith(".partial")
        written = sorted(p.relative_to(run.partial).as_posix() for p in run.partial.rglob("*"))
    assert sorted(p.relative_to(out).as_posix() for p in out.rglob("*")) == written
    assert [p.name for p in out.parent.iterdir()] == ["paper"]
    assert check_run_folder(out).ok


@pytest.mark.parametrize("error", [OSError(28, "No space left on device"), KeyboardInterrupt()],
                         ids=["disk-full", "interrupted"])
def test_a_first_write_that_fails_at_its_final_rename_leaves_nothing(tmp_path, monkeypatch, error):
    """The last step of a first write (the partial folder renamed to the new name) fails or is interrupted:
    no folder under the name, no half-written one beside it, and the parents it created are gone."""
    out = tmp_path / "a" / "b" / "paper"
    real_rename = os.rename

    def failing_rename(src, dst):
        if Path(dst) == out or out in Path(dst).parents:  # the first move of anything to the new name
            raise error
        return real_rename(src, dst)

    monkeypatch.setattr(os, "rename", failing_rename)
    monkeypatch.setattr(os, "replace", failing_rename)
    with pytest.raises(type(error)):
        with atomic_run_folder(out) as run:
            _write_complete(run)
    assert list(tmp_path.iterdir()) == []


def test_a_first_write_that_fails_while_committing_its_marker_leaves_nothing(tmp_path, monkeypatch):
    """The marker (the list of what the run wrote) is the commit's last file: a failure writing it leaves
    neither the new folder nor the partial one (a folder without its marker could never be replaced)."""
    import twin.runs.folder.writer as writer

    out = tmp_path / "paper"
    real = writer.write_bytes_atomic

    def failing(payload, path):
        if Path(path).name == RUN_MARKER:
            raise OSError(28, "No space left on device")
        return real(payload, path)

    monkeypatch.setattr(writer, "write_bytes_atomic", failing)
    with pytest.raises(OSError, match="No space left"):
        with atomic_run_folder(out) as run:
            _write_complete(run)
    assert list(tmp_path.iterdir()) == []


def test_a_first_write_of_a_file_that_fails_mid_write_leaves_no_file(tmp_path, monkeypatch):
    """The run folder's files are written by a temporary sibling and a rename: a file that does not exist yet
    and whose write fails half-way (the disk full after some bytes) is not created, nor its temporary."""
    from twin.scenario import tomlio

    path = tmp_path / "metrics.json"
    real_fdopen = os.fdopen

    class HalfWrite:
        def __init__(self, fh):
            self.fh = fh

        def __enter__(self):
            return self

        def __exit__(self, *exc):
            self.fh.close()
            return False

        def write(self, payload):
            self.fh.write(payload[: len(payload) // 2])
            self.fh.flush()
            raise OSError(28, "No space left on device")

    monkeypatch.setattr(tomlio.os, "fdopen", lambda fd, mode: HalfWrite(real_fdopen(fd, mode)))
    with pytest.raises(OSError, match="No space left"):
        tomlio.write_bytes_atomic(b"{" + b"0" * 4096 + b"}", path)
    assert list(tmp_path.iterdir()) == []


def test_a_folder_that_is_not_a_run_folder_is_never_replaced(tmp_path):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "thesis.tex").write_text("precious")
    with pytest.raises(ParameterError) as info:
        with atomic_run_folder(out):
            pass
    assert info.value.name == "--out"
    assert (out / "thesis.tex").read_text() == "precious"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mine"]
    empty = tmp_path / "empty"
    empty.mkdir()
    with atomic_run_folder(empty) as run:
        run.write_text("report.md", "x")
    assert (empty / RUN_MARKER).is_file()


@pytest.mark.parametrize("make_out", [
    lambda tmp: (tmp / "file.txt", (tmp / "file.txt").write_text("x"))[0],  # a file
    lambda tmp: (tmp / "file.txt", (tmp / "file.txt").write_text("x"))[0] / "run",  # parent is a file
    lambda tmp: (tmp / "file.txt", (tmp / "file.txt").write_text("x"))[0] / "a" / "run",
    lambda tmp: Path(os.path.abspath(os.sep)),  # no folder name
    lambda tmp: "",
])
def test_an_invalid_location_is_a_parameter_error_and_creates_nothing(tmp_path, make_out):
    out = make_out(tmp_path)
    before = sorted(tmp_path.rglob("*"))
    with pytest.raises(ParameterError) as info:
        with atomic_run_folder(out):
            pytest.fail("the body must not run")
    assert info.value.name == "--out" and "a writable folder" in info.value.expected
    assert sorted(tmp_path.rglob("*")) == before


@pytest.fixture
def unwritable_parent(tmp_path):
    """A folder nobody may create entries in, for root too.

    Not root: a folder of mode 0555. Root ignores mode bits, so for root the parent is
    ``/sys``, a file system the kernel refuses to create entries in for every user
    (mkdir and create fail with EPERM).
    """
    if os.geteuid() != 0:
        parent = tmp_path / "ro"
        parent.mkdir()
        parent.chmod(0o555)
        yield parent
        parent.chmod(0o755)
        return
    parent = Path("/sys")
    probe = parent / f"belt-twin-probe-{os.getpid()}"
    with pytest.raises(OSError):
        probe.mkdir()
    yield parent


def test_a_read_only_parent_is_a_parameter_error(unwritable_parent):
    before = sorted(p.name for p in unwritable_parent.iterdir())
    with pytest.raises(ParameterError) as info:
        with atomic_run_folder(unwritable_parent / f"belt-twin-run-{os.getpid()}"):
            pytest.fail("the body must not run")
    assert info.value.name == "--out"
    assert sorted(p.name for p in unwritable_parent.iterdir()) == before


def test_a_refused_partial_folder_is_a_parameter_error_and_creates_nothing(tmp_path, monkeypatch):
    import tempfile

    def denied(**kwargs):
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(tempfile, "mkdtemp", denied)
    with pytest.raises(ParameterError) as info:
        with atomic_run_folder(tmp_path / "new" / "run"):
            pytest.fail("the body must not run")
    assert info.value.name == "--out" and "Permission denied" in info.value.expected
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("failure", ["run", "parents"])
def test_a_created_parent_that_cannot_be_removed_does_not_hide_the_failure(tmp_path, monkeypatch, failure):
    """The parents a run created are removed best-effort: if that removal fails at the OS
    too, the run's own error still propagates, and nothing but the empty parent is left."""
    created = tmp_path / "new"
    real_mkdir = Path.mkdir

    def rmdir_refused(self):
        raise PermissionError(13, "Permission denied", str(self))

    def mkdir(self, *args, **kwargs):
        if failure == "parents" and self.name == "deeper":
            raise OSError(28, "No space left on device", str(self))
        return real_mkdir(self, *args, **kwargs)

    monkeypatch.setattr(Path, "rmdir", rmdir_refused)  # shutil.rmtree calls os.rmdir, not this
    monkeypatch.setattr(Path, "mkdir", mkdir)
    if failure == "run":
        with pytest.raises(RuntimeError, match="^the run failed$"):
            with atomic_run_folder(created / "deeper" / "run") as run:
                run.write_text("notes.txt", "x")
                raise RuntimeError("the run failed")
    else:
        with pytest.raises(ParameterError) as info:
            with atomic_run_folder(created / "deeper" / "run"):
                pytest.fail("the body must not run")
        assert info.value.name == "--out" and "No space left on device" in info.value.expected
    monkeypatch.undo()
    left = [p.relative_to(tmp_path).as_posix() for p in sorted(tmp_path.rglob("*"))]
    assert left == (["new", "new/deeper"] if failure == "run" else ["new"])  # no partial folder


def test_paths_outside_the_folder_are_refused(tmp_path):
    with pytest.raises(ParameterError) as info:
        with atomic_run_folder(tmp_path / "r") as run:
            run.write_text("../escape.txt", "x")
    assert info.value.name == "path"
    assert list(tmp_path.iterdir()) == []


def test_run_key_names_follow_the_contract():
    assert RunKey.from_stem("robust_lq__twin__vertex3") == RunKey("robust_lq", "twin", "vertex3")
    assert RunKey("hinf_backlash", "reduced", "vertex1").trajectory_path == \
        "trajectories/hinf_backlash__reduced__vertex1.csv"
    for bad in (("hinf", "mujoco", "vertex1"), ("a__b", "twin", "vertex1"), ("", "twin", "x"),
                ("hinf", "twin", "../x"), ("hinf", "twin", ".hidden")):
        with pytest.raises(ParameterError):
            RunKey(*bad)
    with pytest.raises(ParameterError):
        RunKey.from_stem("hinf__twin")


def _csv_without_last_column(path: Path) -> None:
    lines = path.read_text().splitlines()
    path.write_text("\n".join(",".join(line.split(",")[:-1]) for line in lines) + "\n")


def _drop_metric(path: Path) -> None:
    data = json.loads(path.read_text())
    del data["hinf"]["twin"]["vertex1"]["iae"]
    path.write_text(json.dumps(data))


def _nan_metric(path: Path) -> None:
    path.write_text(path.read_text().replace('"iae": 0.2', '"iae": NaN', 1))


def _drop_controller_key(path: Path) -> None:
    data = json.loads(path.read_text())
    del data["hinf"]["solver_status"]
    path.write_text(json.dumps(data))


CORRUPTIONS = {
    "missing file": (lambda d: (d / "report.md").unlink(), "report.md: missing"),
    "empty file": (lambda d: (d / "controllers.json").write_text(""), "controllers.json: empty"),
    "csv column": (lambda d: _csv_without_last_column(d / "trajectories" / "hinf__twin__vertex1.csv"),
                   "trajectories/hinf__twin__vertex1.csv: columns"),
    "extra trajectory": (lambda d: _trajectory(5).write_csv(d / "trajectories" / "hinf__twin__vertex4.csv"),
                         "no metrics for the trajectory hinf__twin__vertex4"),
    "bad trajectory name": (lambda d: _trajectory(5).write_csv(d / "trajectories" / "hinf_twin.csv"),
                            "trajectories/hinf_twin.csv"),
    "lost trajectory": (lambda d: (d / "trajectories" / "hinf__twin__vertex1.csv").unlink(),
                        "metrics for hinf__twin__vertex1 without its trajectory"),
    "metric key": (lambda d: _drop_metric(d / "metrics.json"), "expected exactly the keys"),
    "metric nan": (lambda d: _nan_metric(d / "metrics.json"), "metrics.json: not valid JSON (NaN is not JSON"),
    "controller key": (lambda d: _drop_controller_key(d / "controllers.json"), "missing keys solver_status"),
    "unknown controller": (lambda d: (d / "controllers.json").write_text(
        json.dumps({"lq": _controller_record() | {"K": [[1.0, 2.0]], "vertices": []}})),
                           "no record for the controller hinf"),
    "scenario": (lambda d: (d / "scenario.toml").write_text("duration = -1.0\n"), "scenario.toml: "),
    "figure": (lambda d: (d / "figures" / "fig6_input.png").write_bytes(b"GIF89a"),
               "figures/fig6_input.png: not a PNG"),
    "session": (lambda d: (d / "session.rrd").write_bytes(b"junk"), "session.rrd: not a Rerun recording"),
    "leftover": (lambda d: (d / "figures" / ".fig.png.abc.tmp").write_bytes(b"x"), "left behind"),
    "marker": (lambda d: (d / RUN_MARKER).unlink(), RUN_MARKER),
}


@pytest.mark.parametrize("name", sorted(CORRUPTIONS))
def test_the_check_finds_each_breach_of_the_contract(good, name):
    corrupt, message = CORRUPTIONS[name]
    corrupt(good)
    check = check_run_folder(good)
    assert not check.ok
    assert any(message in p for p in check.problems), check.problems


def test_the_check_of_a_partial_contract_and_of_no_folder(tmp_path):
    with atomic_run_folder(tmp_path / "one") as run:
        run.write_scenario(Scenario())
        run.write_trajectory(_trajectory(0), controller="hinf", plant_kind="twin", case="vertex1")
    check = check_run_folder(tmp_path / "one", required_files=("scenario.toml",), min_figures=0)
    assert check.ok, check.problems
    full = check_run_folder(tmp_path / "one")
    assert {"controllers.json: missing", "metrics.json: missing", "session.rrd: missing",
            "report.md: missing"} <= set(full.problems)
    assert not check_run_folder(tmp_path / "nothing").ok
    assert set(CONTROLLER_KEYS) <= set(_controller_record())
