"""How long logging a run folder to Rerun takes (a benchmark, no timing assertion).

``python tests/review/test_review_bench.py`` measures a reproduce-sized folder:
3 controllers x 2 plants x 5 cases = 30 trajectories of 5000 samples. The
test below runs the same code on a small folder and checks what it measured.
"""

from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from twin.review import SIGNALS, inspect_session, run_entity, write_session
from twin.runs.folder import RunKey, atomic_run_folder
from twin.runs.metrics import trajectory_metrics
from twin.runs.trajectory import Trajectory
from twin.scenario import Scenario

CONTROLLERS = ("hinf", "hinf_backlash", "robust_lq")
CASES = ("vertex1", "vertex2", "vertex3", "vertex4")


@dataclass(frozen=True)
class LoggingBenchmark:
    """One measurement of :func:`write_session` on a synthetic run folder."""

    trajectories: int
    samples: int  # per trajectory
    seconds: float  # wall time of write_session (mujoco and rerun already imported)
    rrd_bytes: int


def _signals(n: int, duration: float, *, lag: float, reference: float) -> Trajectory:
    """A smooth step response with a small ripple: only its size matters to the benchmark."""
    t = np.linspace(0.0, duration, n)
    theta_l = reference * (1 - np.exp(-t / lag) * np.cos(7.0 * t))
    theta_d = 4.0 * theta_l + 0.01 * np.sin(40.0 * t)
    omega_l, omega_d = np.gradient(theta_l, t), np.gradient(theta_d, t)
    tau = np.clip(2.0 * (reference - theta_l), -0.5, 0.5)
    return Trajectory(t=t, ref=np.full(n, reference), theta_d=theta_d, theta_l=theta_l,
                      omega_d=omega_d, omega_l=omega_l, tau=tau,
                      backlash_angle=0.021 * np.tanh(omega_l), friction_d=0.01 * np.tanh(omega_d / 0.02),
                      friction_l=0.05 * np.tanh(omega_l / 0.02))


def make_bench_folder(root: Path, *, controllers=CONTROLLERS, cases=CASES, samples: int = 5000) -> Path:
    scenario = Scenario(name="bench")
    out = root / "bench"
    with atomic_run_folder(out) as w:
        w.write_scenario(scenario)
        metrics = {}
        for i, controller in enumerate(controllers):
            for j, case in enumerate(cases):
                for k, plant_kind in enumerate(("twin", "reduced")):
                    traj = _signals(samples, scenario.duration, lag=0.3 + 0.05 * i + 0.01 * j + 0.002 * k,
                                    reference=scenario.reference)
                    w.write_trajectory(traj, controller=controller, plant_kind=plant_kind, case=case)
                    metrics[RunKey(controller, plant_kind, case)] = trajectory_metrics(traj)
        w.write_metrics(metrics)
    return out


def measure_logging(root: Path, *, controllers=CONTROLLERS, cases=CASES, samples: int = 5000) -> LoggingBenchmark:
    """Build a synthetic run folder under ``root`` and time :func:`write_session` on it."""
    import mujoco  # noqa: F401  (imported by every run before the review; not part of its cost)

    run = make_bench_folder(root, controllers=controllers, cases=cases, samples=samples)
    start = time.perf_counter()
    rrd = write_session(run)
    seconds = time.perf_counter() - start
    return LoggingBenchmark(len(controllers) * len(cases) * 2, samples, seconds, rrd.stat().st_size)


def test_benchmark_measures_a_complete_recording(tmp_path, monkeypatch):
    monkeypatch.setenv("HOME", str(tmp_path))
    result = measure_logging(tmp_path / "runs", controllers=("hinf",), cases=("vertex1", "vertex2"),
                             samples=300)
    assert result.trajectories == 4 and result.samples == 300
    assert math.isfinite(result.seconds) and result.seconds > 0 and result.rrd_bytes > 0
    summary = inspect_session(tmp_path / "runs" / "bench" / "session.rrd")
    for case in ("vertex1", "vertex2"):
        for plant_kind in ("twin", "reduced"):
            for s in SIGNALS:
                assert summary.entity(run_entity(RunKey("hinf", plant_kind, case), s.column)).samples == 300


if __name__ == "__main__":  # pragma: no cover
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        r = measure_logging(Path(tmp), samples=int(sys.argv[1]) if len(sys.argv) > 1 else 5000)
        print(f"{r.trajectories} trajectories x {r.samples} samples: {r.seconds:.3f} s, "
              f"{r.rrd_bytes / 1e6:.1f} MB")
