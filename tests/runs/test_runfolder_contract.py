"""The run folder's refusals and checks, message by message (one clear line naming
the parameter, the value and what was expected; every problem of a folder listed).

Found by mutation testing (``mutmut``, docs/maintainers/mutation.md): the other run-folder tests
asserted that an error was raised, not what it said, and the folder check's problem list only
by count.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os

import pytest

from twin.errors import ParameterError
from twin.runs.folder import RunKey, atomic_run_folder, check_run_folder, json_bytes, json_ready, read_metrics
from twin.runs.folder.check import _check_controllers, _check_metrics
from twin.runs.metrics import StepMetrics

NAME_RULE = "a name of letters, digits, '_', '.', '-' without '__' or a leading '.'"
METRICS = ("settling_time_s, overshoot_pct, steady_state_error_rad, iae, peak_torque_nm, "
           "limit_cycle_pp_rad, tail_drift_rad")
GOOD_METRICS = dict(settling_time_s=0.5, overshoot_pct=1.0, steady_state_error_rad=0.0, iae=0.1,
                    peak_torque_nm=0.3, limit_cycle_pp_rad=0.0, tail_drift_rad=0.0)


@pytest.mark.parametrize("make, message", [
    (lambda: RunKey("a__b", "twin", "nominal"), f"controller = 'a__b': expected {NAME_RULE}"),
    (lambda: RunKey("hinf", "twin", ".hidden"), f"case = '.hidden': expected {NAME_RULE}"),
    (lambda: RunKey("hinf", "paper", "nominal"), "plant_kind = 'paper': expected one of twin, reduced"),
    (lambda: RunKey.from_stem("hinf__twin"), "trajectory = 'hinf__twin': expected a name "
                                             "<controller>__<plant_kind>__<case>"),
])
def test_run_key_refusals_say_what_was_expected(make, message):
    with pytest.raises(ParameterError) as info:
        make()
    assert str(info.value) == message


def test_writer_refusals_say_what_was_expected(tmp_path):
    with pytest.raises(ParameterError) as info:
        with atomic_run_folder(tmp_path / "run") as run:
            run.write_figure("a.png", b"GIF89a..")
    assert str(info.value) == "figure = 'a.png': expected PNG bytes"
    png = b"\x89PNG\r\n\x1a\n" + b"\0" * 8
    for name in ("a.jpg", "sub/a.png"):
        with pytest.raises(ParameterError) as info:
            with atomic_run_folder(tmp_path / "run") as run:
                run.write_figure(name, png)
        assert str(info.value) == f"figure = {name!r}: expected a file name ending in .png"
    for bad in ("../x.txt", "/abs.txt", "a/../b.txt", "a\\b.txt", "", "."):
        with pytest.raises(ParameterError) as info:
            with atomic_run_folder(tmp_path / "run") as run:
                run.write_text(bad, "x")
        assert str(info.value) == f"path = {bad!r}: expected a relative path inside the run folder"
    assert list(tmp_path.iterdir()) == []


def test_target_refusals_name_the_out_path_and_why(tmp_path):
    link = tmp_path / "link"
    link.symlink_to(tmp_path / "elsewhere")
    a_file = tmp_path / "file"
    a_file.write_text("x")
    busy = tmp_path / "busy"
    busy.mkdir()
    (busy / "keep.txt").write_text("mine")
    cases = [
        (link, "a writable folder (it is a symbolic link)"),
        (a_file, "a writable folder (it exists and is not a folder)"),
        (busy, "a new folder, an empty one or an earlier run folder (this one holds other files; not "
               "replaced)"),
    ]
    for out, expected in cases:
        with pytest.raises(ParameterError) as info:
            with atomic_run_folder(out):
                pytest.fail("the body must not run")
        assert (info.value.name, info.value.value, info.value.expected) == ("--out", str(out), expected)
    assert (busy / "keep.txt").read_text() == "mine"


def test_json_is_indented_strict_and_ends_with_a_newline():
    """Two-space indentation (diff-friendly files), non-finite as null, a final newline;
    objects with ``to_dict`` and plain dataclasses as objects."""

    @dataclasses.dataclass(frozen=True)
    class Plain:
        a: float
        b: tuple

    text = json_bytes({"m": StepMetrics(**GOOD_METRICS), "v": [1, 2], "x": float("nan")}).decode()
    assert text == json.dumps({"m": GOOD_METRICS, "v": [1, 2], "x": None}, indent=2) + "\n"
    assert json_ready(StepMetrics(**GOOD_METRICS)) == GOOD_METRICS
    assert json_ready(Plain(1.5, (2, float("inf")))) == {"a": 1.5, "b": [2, None]}
    with pytest.raises(TypeError):
        json_ready({1: "not a string key"})


def test_read_metrics_refusals_name_the_file(tmp_path):
    missing = tmp_path / "none.json"
    with pytest.raises(ParameterError) as info:
        read_metrics(missing)
    assert info.value.name == "metrics" and info.value.value == str(missing)
    assert info.value.expected.startswith("a readable metrics.json (") and "No such file" in info.value.expected
    bad = tmp_path / "bad.json"
    for doc in ({"hinf": {"twin": {"nominal": {**GOOD_METRICS, "iae": "0.1"}}}},
                {"hinf": {"twin": {"nominal": {"iae": 0.1}}}}, ["not", "an", "object"]):
        bad.write_text(json.dumps(doc))
        with pytest.raises(ParameterError) as info:
            read_metrics(bad)
        assert str(info.value) == (f"metrics = {str(bad)!r}: expected {{controller: {{plant_kind: {{case: "
                                   f"{{{METRICS}}}}}}}}}")
    good = tmp_path / "good.json"
    good.write_text(json.dumps({"hinf": {"twin": {"nominal": {**GOOD_METRICS, "settling_time_s": None}}}}))
    assert read_metrics(good) == {RunKey("hinf", "twin", "nominal"): StepMetrics(**{**GOOD_METRICS,
                                                                                     "settling_time_s": None})}


def _controller(**changes):
    m = [[1.0, 0.0], [0.0, 1.0]]
    record = dict(state_names=["x1", "x2"], K=[[1.0, 2.0]], sample_time=1e-3, objective=1.0,
                  solver_status="optimal", certificate={},
                  vertices=[dict(A=m, B1=[[0.0], [1.0]], B2=[[0.0], [1.0]], C2=[[1.0, 0.0]], D2=[[0.0]])])
    record.update(changes)
    return {k: v for k, v in record.items() if v is not ...}


@pytest.mark.parametrize("record, problems", [
    (_controller(), []),
    ("a gain", ["controllers.json: hinf: expected an object"]),
    (_controller(objective=..., certificate=...), ["controllers.json: hinf: missing keys objective, certificate"]),
    (_controller(K=[[1.0, float("inf")]]), ["controllers.json: hinf: K is not a matrix of finite numbers"]),
    (_controller(K=[[1.0], [1.0, 2.0]]), ["controllers.json: hinf: K is not a matrix of finite numbers"]),
    (_controller(K=[]), ["controllers.json: hinf: K is not a matrix of finite numbers"]),
    (_controller(state_names=["x1", 2]), ["controllers.json: hinf: state_names is not a list of names"]),
    (_controller(state_names=[]), ["controllers.json: hinf: state_names is not a list of names"]),
    (_controller(K=[[1.0, 2.0, 3.0]]), ["controllers.json: hinf: K has 3 columns for 2 state_names"]),
    (_controller(vertices=[]), ["controllers.json: hinf: vertices is not a list of objects"]),
    (_controller(vertices=[1]), ["controllers.json: hinf: vertices is not a list of objects"]),
    (_controller(vertices=[dict(A=[[1.0]])]),
     ["controllers.json: hinf: vertex 0: B1, B2, C2, D2 missing or not matrices"]),
])
def test_the_controllers_check_lists_each_problem(record, problems):
    found: list[str] = []
    assert _check_controllers({"hinf": record}, found) == {"hinf"}
    assert found == problems


def test_the_controllers_check_refuses_an_empty_or_non_object_file():
    for data in ({}, [], None):
        found: list[str] = []
        assert _check_controllers(data, found) == set()
        assert found == ["controllers.json: expected a non-empty object {controller: {...}}"]


@pytest.mark.parametrize("data, problems", [
    ({"hinf": {"twin": {"nominal": GOOD_METRICS}}}, []),
    ({"hinf": {"twin": {"nominal": {**GOOD_METRICS, "settling_time_s": None}}}}, []),
    ({"hinf": {"twin": {"nominal": {**GOOD_METRICS, "iae": None}}}},
     ["metrics.json: hinf/twin/nominal: iae = None is not a finite number"]),
    ({"hinf": {"twin": {"nominal": {**GOOD_METRICS, "settling_time_s": "soon"}}}},
     ["metrics.json: hinf/twin/nominal: settling_time_s = 'soon' is not a finite number or null"]),
    ({"hinf": {"twin": {"nominal": {**GOOD_METRICS, "iae": True, "overshoot_pct": float("inf")}}}},
     ["metrics.json: hinf/twin/nominal: overshoot_pct = inf is not a finite number",
      "metrics.json: hinf/twin/nominal: iae = True is not a finite number"]),
    ({"hinf": {"twin": {"nominal": {"iae": 0.1}, "vertex1": GOOD_METRICS}}},
     [f"metrics.json: hinf/twin/nominal: expected exactly the keys {METRICS}"]),
    ({"hinf": {"paper": {"nominal": GOOD_METRICS}}},
     ["metrics.json: hinf/paper/nominal: plant_kind = 'paper': expected one of twin, reduced"]),
    ({"hinf": {"twin": ["nominal"]}}, [f"metrics.json: expected {{controller: {{plant_kind: {{case: {{{METRICS}}}}}}}}}"]),
    ([], [f"metrics.json: expected {{controller: {{plant_kind: {{case: {{{METRICS}}}}}}}}}"]),
    ({"design_set": {"source": "matched", "designs": {"hinf": {"W_e": 1.0, "certified": True}}},
      "hinf": {"twin": {"nominal": GOOD_METRICS}}}, []),  # the designs that ran: not a controller
    ({"design_set": {"designs": {}}, "hinf": {"twin": {"nominal": GOOD_METRICS}}},
     ["metrics.json: design_set: expected its source and designs"]),
])
def test_the_metrics_check_lists_each_problem(data, problems):
    found: list[str] = []
    keys = _check_metrics(data, found)
    assert found == problems
    if not problems:
        assert keys == {RunKey("hinf", "twin", "nominal")}


def test_checking_a_file_that_is_not_a_folder(tmp_path):
    f = tmp_path / "file"
    f.write_text("x")
    check = check_run_folder(f)
    assert (check.path, check.runs, check.problems, check.ok) == (str(f), (), (f"{f}: not a folder",), False)


def _writes(run):
    """Every write path of the writer, each one call."""
    from twin.scenario import Scenario
    from twin.runs.trajectory import TRAJECTORY_COLUMNS, Trajectory

    data = [[k * 1e-3] + [0.0] * (len(TRAJECTORY_COLUMNS) - 1) for k in range(3)]
    png = b"\x89PNG\r\n\x1a\n" + b"\0" * 8
    return {
        "write_bytes": lambda: run.write_bytes("session.rrd", b"RRF2"),
        "write_text": lambda: run.write_text("report.md", "# report\n"),
        "write_json": lambda: run.write_json("controllers.json", {"hinf": {}}),
        "write_scenario": lambda: run.write_scenario(Scenario()),
        "write_trajectory": lambda: run.write_trajectory(Trajectory.from_array(data), controller="hinf",
                                                         plant_kind="twin", case="vertex1"),
        "write_metrics": lambda: run.write_metrics({RunKey("hinf", "twin", "vertex1"): StepMetrics(**GOOD_METRICS)}),
        "write_figure": lambda: run.write_figure("fig.png", png),
    }


def _tree(root):
    return {str(p.relative_to(root)): (p.read_bytes() if p.is_file() else None) for p in sorted(root.rglob("*"))}


@pytest.mark.parametrize("method", list(_writes(None)))
def test_a_write_that_fails_at_the_os_leaves_the_earlier_run_and_nothing_else(tmp_path, monkeypatch, method):
    """Each write path, failing in ``os.replace`` (a full disk): the error propagates, the earlier run
    folder is left as it was, and no partial or temporary file remains beside it or inside it."""
    import errno
    import os

    out = tmp_path / "runs" / "paper"
    with atomic_run_folder(out) as run:
        run.write_text("report.md", "earlier\n")
    before = _tree(tmp_path)
    real_replace = os.replace

    def full_disk(src, dst, *args, **kwargs):
        if ".partial" in str(dst):  # a file landing in the run being built
            raise OSError(errno.ENOSPC, "No space left on device")
        return real_replace(src, dst, *args, **kwargs)

    with pytest.raises(OSError, match="No space left on device"):
        with atomic_run_folder(out) as run:
            writes = _writes(run)
            for other, write in writes.items():  # the other paths work before the fault
                if other != method:
                    write()
            monkeypatch.setattr(os, "replace", full_disk)
            writes[method]()
    monkeypatch.undo()
    assert _tree(tmp_path) == before


def test_json_uses_to_dict_before_the_dataclass_fields():
    """``LinearModel.to_dict`` names ``J_d`` (the ``model --json`` layout), not the field ``J_d_star``."""
    from twin.scenario.parameters import PlantParams
    from twin.reduced.model import design_model

    model = design_model(PlantParams(), 4.0e-4, 6.5e-3, friction_states=False)
    ready = json_ready(model)
    assert sorted(ready) == ["A", "B1", "B2", "C", "J_d", "J_l"] and ready["J_d"] == 4.0e-4


def test_the_root_is_no_folder_name(tmp_path):
    with pytest.raises(ParameterError) as info:
        with atomic_run_folder("/"):
            pytest.fail("the body must not run")
    assert str(info.value) == "--out = '/': expected a writable folder (a folder name is needed)"


def test_the_metrics_check_goes_on_after_a_bad_case():
    found: list[str] = []
    _check_metrics({"hinf": {"twin": {"nominal": {"iae": 0.1}, "vertex1": {**GOOD_METRICS, "iae": None}}}}, found)
    assert found == [f"metrics.json: hinf/twin/nominal: expected exactly the keys {METRICS}",
                     "metrics.json: hinf/twin/vertex1: iae = None is not a finite number"]


def test_the_folder_check_lists_every_bad_trajectory_and_a_broken_json_once(tmp_path):
    """Three bad trajectories (a non-UTF-8 header, wrong columns, a NaN), an unreadable metrics.json:
    each trajectory reported, in file order, and the metrics once (not also as a bad layout)."""
    from twin.runs.trajectory import TRAJECTORY_COLUMNS

    root = tmp_path / "run"
    (root / "trajectories").mkdir(parents=True)
    (root / ".belt-twin-run").write_bytes(b"")
    header = ",".join(TRAJECTORY_COLUMNS)
    row = ",".join(["0.0"] * len(TRAJECTORY_COLUMNS))
    nan_row = ",".join(["0.001"] + ["nan"] * (len(TRAJECTORY_COLUMNS) - 1))
    (root / "trajectories" / "0_notes.txt").write_text("mine")
    (root / "trajectories" / "1bad.csv").write_text("t\n")
    (root / "trajectories" / "a__twin__vertex1.csv").write_bytes(b"t,\xff\xfe\n" + row.encode() + b"\n")
    (root / "trajectories" / "b__twin__vertex1.csv").write_text("t,theta\n0,0\n")
    (root / "trajectories" / "c__twin__vertex1.csv").write_text(f"{header}\n{row}\n{nan_row}\n")
    (root / "metrics.json").write_text("{not json")
    check = check_run_folder(root, required_files=())
    assert check.path == str(root)
    assert [k.controller for k in check.runs] == ["a", "b", "c"]
    assert [p for p in check.problems if p.startswith("trajectories/")] == [
        "trajectories/0_notes.txt: not a trajectory CSV",
        "trajectories/1bad.csv: trajectory = '1bad': expected a name <controller>__<plant_kind>__<case>",
        "trajectories/a__twin__vertex1.csv: columns 't,\ufffd\ufffd', expected " + header,
        "trajectories/b__twin__vertex1.csv: columns 't,theta', expected " + header,
        "trajectories/c__twin__vertex1.csv: non-finite values"]
    metric_problems = [p for p in check.problems if p.startswith("metrics.json")]
    assert metric_problems[0].startswith("metrics.json: not valid JSON (")
    assert metric_problems[1:] == [f"metrics.json: no metrics for the trajectory {c}__twin__vertex1" for c in "abc"]


def test_a_parent_that_cannot_be_created_is_named_with_the_reason():
    """``/sys`` refuses new entries for every user: the missing parent cannot be made."""
    out = f"/sys/belt-twin-{os.getpid()}/run"
    with pytest.raises(ParameterError) as info:
        with atomic_run_folder(out):
            pytest.fail("the body must not run")
    assert info.value.name == "--out" and info.value.value == out
    assert info.value.expected in ("a writable folder (Operation not permitted)",
                                   "a writable folder (Permission denied)")


def test_the_marker_lists_the_entries_the_run_wrote(tmp_path):
    """``.belt-twin-run`` names the run's own entries, one a line; empty when it wrote nothing."""
    empty = tmp_path / "empty"
    with atomic_run_folder(empty):
        pass
    assert (empty / ".belt-twin-run").read_bytes() == b""
    full = tmp_path / "full"
    with atomic_run_folder(full) as run:
        run.write_text("report.md", "x")
        run.write_figure("f.png", b"\x89PNG\r\n\x1a\n" + b"\0" * 8)
    assert (full / ".belt-twin-run").read_bytes() == b"figures\nreport.md\n"


def test_the_replaced_run_is_moved_aside_under_a_name_this_process_owns(tmp_path, monkeypatch):
    """If the clean-up of the replaced run never happens, what is left is ``.<name>.<pid>-*.old``."""
    import shutil

    out = tmp_path / "run"
    for _ in range(2):
        with atomic_run_folder(out) as run:
            if _ == 1:
                monkeypatch.setattr(shutil, "rmtree", lambda *a, **k: None)
            run.write_text("report.md", "x")
    monkeypatch.undo()
    left = [p.name for p in tmp_path.iterdir() if p.name != "run"]
    assert len(left) == 1
    assert left[0].startswith(f".run.{os.getpid()}-") and left[0].endswith(".old")


def test_metrics_name_the_design_set_first_and_read_back_as_runs_only(tmp_path):
    from twin.runs.folder import DESIGN_SET_KEY, metrics_document, read_metrics

    metrics = {RunKey("hinf", "twin", "vertex1"): StepMetrics(**GOOD_METRICS)}
    named = {"source": "hand", "designs": {"hinf": {"W_e": 1.5, "certified": False}}}
    doc = metrics_document(metrics, named)
    assert list(doc) == [DESIGN_SET_KEY, "hinf"] and doc[DESIGN_SET_KEY] == named
    path = tmp_path / "metrics.json"
    path.write_text(json.dumps(doc))
    assert read_metrics(path) == metrics
    assert list(metrics_document(metrics)) == ["hinf"]  # no set named: the plain layout


def test_every_refused_target_is_one_line_naming_out_and_why(tmp_path):
    """The run folder's refusals, word for word (a survivor class of the complete mutation run)."""
    (tmp_path / "file.txt").write_text("the user's")
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "notes.txt").write_text("the user's")
    os.symlink(tmp_path / "mine", tmp_path / "link")
    holds = "a new folder, an empty one or an earlier run folder (this one holds other files; not replaced)"
    cases = [("/", "a writable folder (a folder name is needed)"),
             (tmp_path / "link", "a writable folder (it is a symbolic link)"),
             (tmp_path / "file.txt", "a writable folder (it exists and is not a folder)"),
             (tmp_path / "mine", holds),
             (tmp_path / "file.txt" / "sub", f"a writable folder ({tmp_path / 'file.txt'} is not a folder)")]
    for out, expected in cases:
        with pytest.raises(ParameterError) as info:
            with atomic_run_folder(out):
                pass
        assert str(info.value) == f"--out = {str(out)!r}: expected {expected}", out
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file.txt", "link", "mine"]  # nothing written
    assert [p.name for p in (tmp_path / "mine").iterdir()] == ["notes.txt"]


def _law(**changes) -> dict:
    """A user's state-space law entry of controllers.json, every key present (``None``: the key dropped)."""
    record = {"law": "state_space", "A": [[0.5]], "B": [[1.0, 0.0]], "C": [[1.0]], "D": [[0.0, 2.0]],
              "inputs": ["theta_l", "reference"], "outputs": ["torque"], "sample_time": 1e-3,
              "loop_certificate": {"ok": True}} | changes
    return {k: v for k, v in record.items() if v is not None}


@pytest.mark.parametrize("record, problems", [
    (_law(), []),
    (_law(inputs=None, loop_certificate=None), ["controllers.json: mine: missing keys inputs, loop_certificate"]),
    (_law(B=[[1.0, math.nan]]), ["controllers.json: mine: B not matrices of finite numbers"]),
    (_law(A="0.5", D=[["x", 1.0]]), ["controllers.json: mine: A, D not matrices of finite numbers"]),
    (_law(C=None, D=[1.0]), ["controllers.json: mine: missing keys C; D not matrices of finite numbers"]),
    ([1, 2], ["controllers.json: mine: expected an object"]),
])
def test_the_controllers_check_lists_each_problem_of_a_users_law(record, problems):
    found: list[str] = []
    assert _check_controllers({"mine": record}, found) == {"mine"}
    assert found == problems
