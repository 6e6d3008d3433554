"""The bench's report: the machine, the targets judged, the JSON document and the table."""

from __future__ import annotations

import dataclasses
import os
import platform
from dataclasses import dataclass
from pathlib import Path

import mujoco

from twin.bench.calibration import CalibrationBench
from twin.bench.commands import CommandTime
from twin.bench.closed_loop import ClosedLoopBench
from twin.bench.monte_carlo import MonteCarloBench
from twin.bench.render import RenderBench
from twin.bench.reproduce import ReproduceBench
from twin.bench.synthesis import SynthesisBench
from twin.bench.timing import BenchSizes, TARGET_SAMPLES
from twin.bench.warp import WarpBench


@dataclass(frozen=True)
class Machine:
    """Where the bench ran."""

    cores: int  # twin.process.cores.cores()
    cpu: str  # /proc/cpuinfo model name (platform.processor() elsewhere)
    platform: str
    python: str
    mujoco: str
    numpy: str
    load_before: float | None  # 1-minute load average when the bench started (None where unknown)
    load_after: float | None
    date_utc: str | None = None  # when the bench started, ISO 8601
    commit: str | None = None  # the checkout's commit (git), "+" when it had uncommitted changes; None: not a checkout


def cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def checkout_commit() -> str | None:
    """The short commit of the checkout this package runs from, ``+`` if it has changes; ``None`` outside git."""
    import subprocess

    root = Path(__file__).resolve().parents[2]
    if not (root / ".git").exists():
        return None
    try:
        head = subprocess.run(["git", "-C", str(root), "rev-parse", "--short=10", "HEAD"], capture_output=True,
                              text=True, timeout=10, check=True).stdout.strip()
        dirty = subprocess.run(["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True, timeout=10, check=True).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return None
    return head + ("+" if dirty else "")


def load_average() -> float | None:
    try:
        return float(os.getloadavg()[0])
    except (AttributeError, OSError):
        return None


@dataclass(frozen=True)
class TargetCheck:
    """One target of the benchmark issue: ``value <= limit``; ``met`` is ``None`` under ``--quick``."""

    name: str
    value: float
    limit: float
    unit: str
    met: bool | None


@dataclass(frozen=True)
class BenchReport:
    """Every figure of one ``belt-twin bench`` run."""

    quick: bool
    scenario: str
    sizes: BenchSizes
    machine: Machine
    synthesis: tuple[SynthesisBench, ...]
    closed_loop: ClosedLoopBench
    monte_carlo: MonteCarloBench
    reproduce: ReproduceBench
    render: RenderBench
    calibration: CalibrationBench
    targets: tuple[TargetCheck, ...]
    total_s: float
    warp: WarpBench | None = None  # the Warp backend, timed on a CUDA device only
    commands: tuple[CommandTime, ...] = ()

    def to_dict(self) -> dict:
        """JSON-ready: nested dicts and lists; ``synthesis`` keyed by controller."""
        data = dataclasses.asdict(self)
        data["synthesis"] = {s.controller: dataclasses.asdict(s) for s in self.synthesis}
        data["targets"] = {t.name: dataclasses.asdict(t) for t in self.targets}
        data["commands"] = {c.command: dataclasses.asdict(c) for c in self.commands}
        return data


def _target_text(t: TargetCheck) -> str:
    mark = "n/a (quick)" if t.met is None else ("met" if t.met else "MISSED")
    return f"<= {t.limit:g} {t.unit}: {mark}"


def warp_rows(w: WarpBench, targets: dict[str, str]) -> list[tuple[str, str, str]]:
    """The Warp backend's rows: its times where it ran on a CUDA device, else why not (never a CPU figure)."""
    label = f"Monte Carlo on the warp backend ({w.samples} samples x {w.controllers} runs of {w.seconds:g} s)"
    if not w.ran:
        return [(label, w.status, "")]
    return [(label, f"{w.twin_s:.2f} s ({w.us_per_world_step:.3f} us per world-step)", f"twin runs only, {w.device}"),
            ("  the sweep on it, one chunk", f"{w.sweep_s:.2f} s",
             targets.get(f"monte_carlo_warp_{TARGET_SAMPLES}", "with the predictions")),
            ("  its first call (kernels loaded or compiled)", f"{w.warm_up_s:.2f} s", "")]


def bench_table(report: BenchReport) -> str:
    """The report as a plain-text table: measurement, figure, target."""
    r, cl, mc, rp, rd = report, report.closed_loop, report.monte_carlo, report.reproduce, report.render
    cb = report.calibration
    targets = {t.name: _target_text(t) for t in r.targets}
    rows: list[tuple[str, str, str]] = []
    for s in r.synthesis:
        rows.append((f"synthesis {s.controller}: first / repeated",
                     f"{s.first_s:.3f} s / {s.repeated_s:.3f} s (LMI {s.synthesis_s:.3f} s; "
                     f"margins {s.margins_s:.3f} s)",
                     "LMI " + targets[f"synthesis_{s.controller}"]))  # the target judges the LMI alone
        rows.append((f"refinement {s.controller} (with its certificate)",
                     f"{s.refinement_s:.3f} s (bound / true worst case {s.refined_tightness:.4f})",
                     targets[f"refinement_{s.controller}"]))
    rows += [
        (f"twin closed loop, {cl.seconds:g} s {cl.case} ({cl.physics_steps} steps)",
         f"{cl.twin_s:.3f} s (model build {cl.build_s:.3f} s)", ""),
        ("raw mj_step, the run's torques replayed", f"{cl.raw_step_s:.3f} s ({cl.raw_step_us:.2f} us/step)",
         "same final state" if cl.replay_exact else "final state differs"),
        ("twin / raw stepping", f"{cl.twin_over_raw:.2f} x", targets["twin_over_raw"]),
        ("raw mj_step from rest, zero torque", f"{cl.raw_rest_s:.3f} s (twin / it {cl.twin_over_raw_rest:.2f} x)",
         ""),
        (f"reduced closed loop, {cl.seconds:g} s", f"{cl.reduced_s:.3f} s ({cl.reduced_over_twin:.2f} x twin)",
         ""),
        (f"Monte Carlo one by one ({mc.samples} samples x {mc.controllers} runs of {mc.seconds:g} s)",
         f"{mc.one_by_one_per_s:.2f} samples/s", "twin runs only"),
        ("Monte Carlo batched (mujoco.batch, 1 thread)", f"{mc.batched_per_s:.2f} samples/s", "twin runs only"),
        ("Monte Carlo sweep, one process", f"{mc.sweep_serial_per_s:.2f} samples/s", "with the predictions"),
        (f"Monte Carlo sweep, all cores ({mc.workers} processes)", f"{mc.sweep_all_cores_per_s:.2f} samples/s",
         "with the predictions"),
        (f"Monte Carlo sweep of {TARGET_SAMPLES} samples, projected", f"{mc.projected_s:.1f} s",
         f"at {mc.integrator} {mc.physics_step:g} s"),
        (f"  its C stepping alone at {mc.integrator} {mc.physics_step:g} s, perfectly parallel",
         f"{mc.stepping_floor_s:.1f} s ({mc.stepping_s:.3f} s per run)", "the floor"),
        ("  share of the one-process sweep outside C (mj_step)", f"{100 * mc.outside_c_share:.0f} %",
         "controllers, predictions, metrics"),
        (f"belt-twin validate --samples {mc.command_samples}, whole command", f"{mc.command_s:.1f} s",
         "design, consistency, budget at the reference step, Monte Carlo, report"),
        ("  of which what does not grow with the samples", f"{mc.fixed_s:.1f} s",
         "design, consistency, budget at the reference step, report"),
        (f"belt-twin validate --samples {TARGET_SAMPLES}, projected", f"{mc.command_projected_s:.1f} s",
         targets[f"monte_carlo_{TARGET_SAMPLES}"]),
        ("  its floor: that fixed part + the C stepping floor", f"{mc.command_floor_s:.1f} s",
         f"{mc.integrator} {mc.physics_step:g} s, {mc.workers} processes"),
        *(warp_rows(r.warp, targets) if r.warp is not None else []),
        (f"reproduce ({rp.runs} runs of {rp.seconds:g} s)", f"{rp.reproduce_s:.2f} s", targets["reproduce"]),
        ("  of which the fair comparison", f"{rp.comparison_s:.2f} s ({100 * rp.comparison_s / rp.reproduce_s:.1f} %)",
         ""),
        ("  of which Rerun logging", f"{rp.session_s:.2f} s ({100 * rp.session_share:.1f} %)", ""),
        (f"rendering {rd.width}x{rd.height} ({rd.backend})",
         f"{rd.render_fps:.1f} frames/s, {rd.video_fps:.1f} with encoding", ""),
        (f"calibration: {cb.parameters} parameter{'' if cb.parameters == 1 else 's'}, {cb.log_s:g} s log "
         f"({cb.physics_steps} steps a rollout)",
         f"{cb.fit_s:.1f} s ({cb.iterations} iterations, {cb.rollouts} rollouts)",
         f"worst error {cb.worst_error_pct:.2g} %, truth in {cb.truth_in_interval}/{cb.parameters} intervals"),
        ("  one rollout of the log", f"{cb.rollout_s:.3f} s (fit / rollouts {cb.fit_over_rollouts:.2f} x)",
         f"residual {cb.residual_counts:.3f} counts"),
        ("belt-twin review FOLDER --check (the reproduce folder)",
         "failed" if rp.review_check_s is None else f"{rp.review_check_s:.2f} s", ""),
    ]
    for c in report.commands:
        rows.append((f"belt-twin {c.command}", "not run (quick)" if c.code is None else
                     (f"{c.seconds:.2f} s" if c.seconds is not None else f"exit {c.code}"), "whole command"))
    w0 = max(len(a) for a, _, _ in rows)
    w1 = max(len(b) for _, b, _ in rows)
    m = r.machine
    load = ("" if m.load_before is None or m.load_after is None
            else f", load average {m.load_before:.2f} -> {m.load_after:.2f}")
    when = "" if m.date_utc is None else f", {m.date_utc}"
    commit = "" if m.commit is None else f", commit {m.commit}"
    lines = [f"belt-twin bench{' --quick' if r.quick else ''}: scenario {r.scenario}, {m.cores} cores, "
             f"{m.cpu}, Python {m.python}, MuJoCo {m.mujoco}{load}{when}{commit}", ""]
    lines += [f"{a:<{w0}}  {b:<{w1}}  {c}".rstrip() for a, b, c in rows]
    lines += ["", f"bench total {r.total_s:.1f} s"]
    return "\n".join(lines) + "\n"
