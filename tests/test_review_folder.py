"""A small synthetic run folder that follows the run folder's contract (docs/run-folder.md), for the review tests.

Written with the run-folder writer (:mod:`twin.runs.folder`) so that it is the
contract exactly. The trajectories come from the reduced model's nonlinear
ODE under a saturated PD law: the ``reduced`` plant with the dead zone, the
``twin`` stand-in without it (so that the mismatch is a real signal). Only
the review reads them; the twin's physics is tested elsewhere.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from twin.reduced.model import ReducedPlant
from twin.runs.folder import RunKey, atomic_run_folder, check_run_folder
from twin.runs.metrics import trajectory_metrics
from twin.runs.trajectory import TRAJECTORY_COLUMNS, Trajectory, read_trajectory
from twin.scenario import ReducedOptions, Scenario

GAINS = {"hinf": (2.0, 0.08), "robust_lq": (1.2, 0.05)}  # (kp, kd) on the load angle, N m/rad, N m s/rad


def simulate(scenario: Scenario, *, case: str, dead_zone: bool, kp: float, kd: float,
             duration: float, dt: float, every: int) -> Trajectory:
    """Semi-implicit Euler of the reduced ODE under ``tau = sat(kp e - kd omega_l)``,
    sampled every ``every`` steps of ``dt``."""
    plant = scenario.plant
    sim = ReducedPlant(plant, scenario.box.case(case), ReducedOptions(dead_zone=dead_zone))
    x = [0.0] * 6
    r = scenario.reference
    rows = []
    for i in range(int(round(duration / dt)) + 1):
        tau = max(-plant.torque_limit, min(plant.torque_limit, kp * (r - x[1]) - kd * x[3]))
        if i % every == 0:
            f_d, f_l = sim.friction(x)
            rows.append((i * dt, r, x[0], x[1], x[2], x[3], tau,
                         sim.backlash_angle(x[0], x[1]), f_d, f_l))
        d = sim.derivatives(x, tau)
        w_d, w_l = x[2] + dt * d[2], x[3] + dt * d[3]
        x = [x[0] + dt * w_d, x[1] + dt * w_l, w_d, w_l, x[4] + dt * d[4], x[5] + dt * d[5]]
    return Trajectory.from_array(np.array(rows))


def controller_record(controller: str) -> dict:
    kp, kd = GAINS[controller]
    eye = [[1.0 if i == j else 0.0 for j in range(5)] for i in range(5)]
    return {
        "state_names": ["theta_d", "theta_l", "omega_d", "omega_l", "int_e"],
        "K": [[0.0, -kp, 0.0, -kd, 0.0]], "sample_time": 1e-3,
        "objective": "gamma", "gamma": 1.5 if controller == "hinf" else 2.5, "solver_status": "optimal",
        "certificate": {"stable": True, "max_real_pole": -3.2},
        "vertices": [{"A": eye, "B1": [[0.0]] * 5, "B2": [[1.0]] * 5, "C2": [eye[1]], "D2": [[0.0]]}],
    }


def make_run_folder(root: Path, *, cases=("vertex1", "vertex4"), controllers=("hinf", "robust_lq"),
                    duration: float = 0.12, offset_grid_case: str | None = "vertex4",
                    name: str = "run") -> Path:
    """A run folder ``root/name``: scenario, controllers, metrics, trajectories, a figure, a report.

    The twin is sampled every 1 ms; the reduced model too, except at
    ``offset_grid_case`` where it is sampled every 0.5 ms (the mismatch must
    interpolate).
    """
    scenario = Scenario(name="synthetic", duration=duration)
    with atomic_run_folder(root / name) as w:
        w.write_scenario(scenario)
        w.write_json("controllers.json", {c: controller_record(c) for c in controllers})
        metrics = {}
        for controller in controllers:
            kp, kd = GAINS[controller]
            for case in cases:
                for plant_kind, dead_zone in (("twin", False), ("reduced", True)):
                    every = 5 if (plant_kind == "reduced" and case == offset_grid_case) else 10
                    traj = simulate(scenario, case=case, dead_zone=dead_zone, kp=kp, kd=kd,
                                    duration=duration, dt=1e-4, every=every)
                    w.write_trajectory(traj, controller=controller, plant_kind=plant_kind, case=case)
                    metrics[RunKey(controller, plant_kind, case)] = trajectory_metrics(traj)
        w.write_metrics(metrics)
        w.write_text("report.md", "# Report\n\nSynthetic run for the review tests.\n")
        w.write_figure("fig5_load_angle.png", _tiny_png())
    return root / name


def _tiny_png() -> bytes:
    """A valid 2x2 PNG written by hand (zlib + CRC), so the fixture needs no image library."""
    import struct
    import zlib

    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    raw = b"".join(b"\x00" + bytes([200, 30, 30] * 2) for _ in range(2))
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", 2, 2, 8, 2, 0, 0, 0))
            + chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b""))


def test_fixture_follows_the_run_folder_contract(tmp_path):
    run = make_run_folder(tmp_path)
    check = check_run_folder(run, required_files=("scenario.toml", "controllers.json",
                                                  "metrics.json", "report.md"))
    assert check.ok, check.problems
    assert sorted(p.name for p in (run / "trajectories").iterdir()) == sorted(
        f"{c}__{p}__{k}.csv" for c in ("hinf", "robust_lq") for p in ("twin", "reduced")
        for k in ("vertex1", "vertex4"))
    for f in (run / "trajectories").iterdir():
        traj = read_trajectory(f)
        assert f.read_text().splitlines()[0] == ",".join(TRAJECTORY_COLUMNS)
        # the backlash angle stays in the backlash [-alpha, alpha] (load side)
        assert np.max(np.abs(traj.backlash_angle)) <= 0.021 + 1e-15
    twin = read_trajectory(run / "trajectories" / "hinf__twin__vertex1.csv")
    reduced = read_trajectory(run / "trajectories" / "hinf__reduced__vertex4.csv")
    assert len(twin) == round(0.12 / 1e-3) + 1 and len(reduced) == round(0.12 / 5e-4) + 1
    other = read_trajectory(run / "trajectories" / "hinf__reduced__vertex1.csv")
    # the two stand-in plants differ (the dead zone), so the mismatch is a real signal
    assert np.max(np.abs(twin.theta_l - other.theta_l)) > 1e-4
    assert math.isclose(twin.ref[0], math.pi / 2)
