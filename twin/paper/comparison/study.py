"""The whole effort-matched comparison, and its ``comparison.json``.

:func:`run_comparison` tunes each design to the budget
(:mod:`twin.paper.comparison.matching`), runs the matched designs on the twin at
every case of the scenario (the code's single list,
:meth:`~twin.scenario.parameters.InertiaBox.cases`) twice: the **effort runs**, with
exact angles like the matching (:func:`~twin.paper.comparison.family.effort_effects`),
and the runs with every effect of the scenario (encoder counts included). Everything
the comparison judges is judged on the effort runs, the runs whose effort was matched:
each design's worst vertex (largest IAE among
:meth:`~twin.scenario.parameters.InertiaBox.vertices`), the metrics, the backlash
sensitivity (against the same exact-angle twin with the backlash closed), the verdicts
and the fronts (:mod:`twin.paper.comparison.front`). The encoder-count runs are kept
beside them with their own effort: a one-count step of an angle is a velocity
spike the law turns into a torque spike, so their peak is the counts' noise on top
of the effort (``docs/comparison.md``).

With ``synthesis = "refined"`` (default) the paper's LMI family is matched to
the same budget too and kept beside it (:mod:`twin.paper.comparison.families`);
each H-infinity design's performance channel is also scored on the sampled loop.

The worst-vertex comparison is at equal effort only if every design's effort run
there peaks within ``acceptance`` of the budget without saturating; otherwise it is
labelled "not at equal effort" (the budget is set at the paper's case).
The tasks are pure functions of their inputs and run on any executor (a
process pool over the local cores by default, or in the calling process):
the result does not depend on where they ran.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import dataclasses
from dataclasses import dataclass

from controllers.cross_objective import CrossObjectives, cross_objectives
from controllers.design import Design
from controllers.registry import controller_kind, controller_names, paper_names
from twin.paper.claims import Verdict, backlash_sensitivity_verdict, converges_earlier
from twin.paper.comparison.baseline import over_baselines
from twin.paper.comparison.effort import SATURATION_RTOL, Effort, run_effort
from twin.paper.comparison.families import lmi_family, lmi_settings, sampled_norms
from twin.paper.comparison.front import (BacklashSensitivity, FrontPoint, backlash_sensitivity,
                                         case_run_task, certificate_status, front_point_task, front_weights)
from twin.paper.comparison.matching import MatchedDesign, match_design
from twin.process.progress import Progress, timed
from twin.design.loop_models import with_margins
from twin.design.designs import dense_servo_models
from twin.runs.metrics import METRIC_KEYS, StepMetrics
from twin.runs.trajectory import Trajectory
from twin.scenario import Scenario


@dataclass(frozen=True, eq=False)
class DesignComparison:
    """One design at the matched effort."""

    matched: MatchedDesign
    worst_vertex: str
    runs: dict[str, tuple[Trajectory, StepMetrics]]  # case name -> the twin run (scenario effects)
    effort_runs: dict[str, tuple[Trajectory, StepMetrics]]  # case name -> the twin run, exact angles
    backlash_sensitivity: BacklashSensitivity
    front: tuple[FrontPoint, ...]

    def effort(self, case: str, torque_limit: float, *, exact_angles: bool = True) -> Effort:
        """The :class:`Effort` of the twin run at ``case``: the effort run, or the encoder-count run."""
        traj = (self.effort_runs if exact_angles else self.runs)[case][0]
        return run_effort(traj, torque_limit)

    @property
    def design(self) -> Design:
        return self.matched.design


@dataclass(frozen=True, eq=False)
class Comparison:
    """The effort-matched comparison of a scenario."""

    scenario: Scenario
    budget: float  # N m
    paper_case: str
    designs: dict[str, DesignComparison]
    cross_objectives: CrossObjectives | None = None  # every matched gain on every design's objective
    sampled: dict | None = None  # name -> the sampled loop's worst case (families.sampled_norms)
    lmi_family: dict | None = None  # the LMI family at equal effort (families.lmi_family), if refined is compared

    def case_of(self, name: str, which: str) -> str:
        """The case ``which`` (``"paper_case"`` or ``"worst_vertex"``) names for design ``name``."""
        return self.paper_case if which == "paper_case" else self.designs[name].worst_vertex

    def metrics(self, name: str, which: str, *, exact_angles: bool = True) -> StepMetrics:
        """``which`` = ``"paper_case"`` or ``"worst_vertex"`` metrics of design ``name`` (twin):
        of the effort run (judged), or of the encoder-count run."""
        d = self.designs[name]
        return (d.effort_runs if exact_angles else d.runs)[self.case_of(name, which)][1]

    def efforts(self, name: str) -> dict:
        """Per case (paper's, worst vertex) the effort of both runs, exact angles and encoder counts."""
        d, limit = self.designs[name], self.scenario.plant.torque_limit
        return {which: {"case": self.case_of(name, which),
                        **{angles: d.effort(self.case_of(name, which), limit, exact_angles=exact).to_dict()
                           for angles, exact in (("exact_angles", True), ("encoder_counts", False))}}
                for which in ("paper_case", "worst_vertex")}

    def worst_vertex_at_equal_effort(self) -> bool:
        """Every paper design's effort run at its worst vertex within ``acceptance`` of the budget, unsaturated
        (a baseline's is said beside it: ``over_baselines``)."""
        limit, tol = self.scenario.plant.torque_limit, self.scenario.comparison.acceptance
        runs = [d.effort(d.worst_vertex, limit) for n, d in self.designs.items() if controller_kind(n).paper]
        return all(not e.saturated and abs(e.peak_torque_nm / self.budget - 1) <= tol for e in runs)

    def to_dict(self) -> dict:
        """The ``comparison.json`` document."""
        cmp = self.scenario.comparison
        out = {
            "budget_nm": self.budget,
            "budget_fraction": cmp.budget_fraction,
            "torque_limit_nm": self.scenario.plant.torque_limit,
            "paper_case": self.paper_case,
            "family": {"parameter": "W_e", "W_x": list(cmp.W_x), "W_x_friction": list(cmp.W_x_friction),
                       "W_u": cmp.W_u, "effort": "peak |tau| of the paper's step on the twin at the paper's "
                                                 "case, exact angles (no encoder counts)",
                       "judged_on": "the effort runs: the twin with exact angles (effort/), the runs whose "
                                    "effort was matched",
                       "hinf_bristle_feedback": cmp.bristle_feedback,
                       "hinf_friction_free_vertices": cmp.friction_free_vertices},
            "metric_keys": list(METRIC_KEYS),
            "saturation": {"rule": "at least one sample with |tau| >= torque_limit * (1 - rtol)",
                           "rtol": SATURATION_RTOL},
            "torque_energy": "integral of tau^2 dt over the run, zero-order hold (left rectangles), N^2 m^2 s",
            "worst_vertex_comparison": ("at equal effort" if self.worst_vertex_at_equal_effort()
                                        else "not at equal effort"),
            "designs": {},
            "fronts": {},
        }
        for name, d in self.designs.items():
            m, design = d.matched, d.design
            status, reason = certificate_status(design)
            loop = design.loop_certificate
            out["designs"][name] = {
                "W_e": m.W_e,
                "spec": {"W_x": list(design.spec.W_x), "W_e": design.spec.W_e, "W_u": design.spec.W_u,
                         **({"bristle_feedback": design.spec.bristle_feedback,
                             "friction_free_vertices": design.spec.friction_free_vertices}
                            if controller_kind(name).friction_states else {})},
                "paper": controller_kind(name).paper,
                "twin_peak_torque_nm": m.twin_peak,
                "reduced_peak_torque_nm": m.reduced_peak,
                "tuning": [e.to_dict() for e in m.evaluations],
                "worst_vertex": d.worst_vertex,
                "effort": self.efforts(name),
                "metrics": {"paper_case": self.metrics(name, "paper_case").to_dict(),
                            "worst_vertex": self.metrics(name, "worst_vertex").to_dict()},
                "metrics_encoder_counts": {w: self.metrics(name, w, exact_angles=False).to_dict()
                                           for w in ("paper_case", "worst_vertex")},
                "backlash_sensitivity": d.backlash_sensitivity.to_dict(),
                "synthesis": None if design.synthesis_record is None else design.synthesis_record.to_dict(),
                "sampled_loop": None if self.sampled is None else self.sampled[name],
                "certificate": {
                    "status": status, "reason": reason,
                    "design_model_ok": design.certificate.ok,
                    "bound_name": design.bound_name, "bound": design.bound,
                    "lyapunov_condition": design.lyapunov_condition,
                    "loop_ok": loop.ok, "relies_on_friction": loop.relies_on_friction,
                    "loop_min_decay_rate": loop.min_decay_rate, "loop_radius_bound": loop.radius_bound,
                    "loop_points": loop.points,
                    "worst_with_friction": loop.worst(friction=True).spectral_radius,
                    "worst_without_friction": loop.worst(friction=False).spectral_radius,
                    "loop_failures": list(loop.failures),
                    "margins": None if loop.margins is None else [b.to_dict() for b in loop.margins]},
            }
            out["fronts"][name] = [p.to_dict() for p in d.front]
            out["designs"][name]["saturates_from_W_e"] = {
                w: min((p.W_e for p in d.front if p.to_dict()["saturated"][w]), default=None)
                for w in ("paper_case", "worst_vertex")}
        if self.cross_objectives is not None:
            out["cross_objectives"] = self.cross_objectives.to_dict()
        out["synthesis"] = cmp.synthesis
        if self.lmi_family is not None:
            out["lmi_family"] = self.lmi_family
        out["verdicts"] = [dataclasses.asdict(v) for v in self.verdicts()]
        out["over_baselines"] = over_baselines(out["designs"], budget=self.budget, acceptance=cmp.acceptance)
        return out

    def verdicts(self) -> list[Verdict]:
        """The paper's claims 1 and 2 judged on the paper's matched designs' effort runs (twin, exact angles,
        paper's case); a baseline beside them (the PID) is measured, not judged."""
        paper = [n for n in self.designs if controller_kind(n).paper]
        at = {name: self.metrics(name, "paper_case") for name in paper}
        judged = [converges_earlier(at, plant_kind="twin", case=self.paper_case),
                  backlash_sensitivity_verdict({n: self.designs[n].backlash_sensitivity.to_dict() for n in paper},
                                               plant_kind="twin", case=self.paper_case)]
        return [dataclasses.replace(v, definition=f"{v.definition} Judged on the effort runs (exact angles), "
                                                  f"at equal effort.") for v in judged]


def _executor(workers: int | None):
    if workers == 1:
        from twin.process.executors import InlineExecutor

        return contextlib.nullcontext(InlineExecutor())
    from twin.process.executors import open_executor

    return open_executor("local", workers=workers)


def comparison_steps(scenario: Scenario) -> int:
    """The progress lines :func:`run_comparison` counts: per design its matching, its twin runs at
    every case (with and without exact angles), its backlash sensitivity and its front's points;
    then the LMI family's matchings."""
    names = controller_names() if scenario.comparison.baselines else paper_names()
    n_cases, n_front = len(scenario.box.cases()), len(front_weights(scenario, 1.0)) - 1
    lmi = 0 if lmi_settings(scenario) is None else len(paper_names())
    return len(names) * (2 * n_cases + 1 + n_front) + lmi


def run_comparison(scenario: Scenario, *, workers: int | None = 1,
                   progress: Progress | None = None) -> Comparison:
    """The effort-matched comparison of ``scenario`` (module docstring).

    Parameters
    ----------
    workers
        ``1`` (default) runs every task in the calling process; ``None`` a
        process pool over every local core
        (:func:`twin.process.executors.open_executor`), or that many
        worker processes. The result is the same.
    progress
        Progress display (its ``total`` is raised by this comparison's steps).

    Raises
    ------
    ParameterError
        ``comparison.<design>``: a design cannot be matched to the budget.
    """
    progress = progress or Progress(0, enabled=False)
    # every registered controller: the paper's and the baselines beside them ([comparison] baselines)
    names = controller_names() if scenario.comparison.baselines else paper_names()
    cases = scenario.box.cases()
    paper = scenario.box.paper_case()
    vertices = scenario.box.vertices()
    n_front = len(front_weights(scenario, 1.0)) - 1
    progress.total += len(names) * (2 * len(cases) + 1 + n_front)  # match, case runs, backlash, front
    # (the LMI family's matchings are added below: comparison_steps counts both)
    with _executor(workers) as ex:
        # every task through timed: each progress line shows the task's own time, measured where it ran
        matched_f = {name: ex.submit(timed, match_design, scenario, name) for name in names}
        lmi = lmi_settings(scenario)  # the paper's LMI family, matched beside the refined one
        lmi_f = {} if lmi is None else {name: ex.submit(timed, match_design, lmi, name) for name in paper_names()}
        progress.total += len(lmi_f)
        # Each design's runs follow its own matching, its front its own runs (the workers stay busy while
        # the slower matchings finish); the results are keyed by design, so the order they finish in
        # changes nothing but the progress lines. A design that cannot be matched is reported in the
        # designs' order, whichever finished first.
        matched, failed, order = {}, {}, []
        runs_f, closed_f, margins_f = {}, {}, {}
        by_future = {f: name for name, f in matched_f.items()}
        for f in cf.as_completed(by_future):
            name = by_future[f]
            if f.exception() is not None:
                failed[name] = f.exception()
                continue
            m, seconds = f.result()
            matched[name] = m
            order.append(name)
            progress.step(f"matched {name}: W_e = {m.W_e:.4g}, twin peak {m.twin_peak:.3g} N m", seconds=seconds)
            # the effort run at the paper's case is the matching's accepted twin run (the same loop)
            runs_f.update({(name, c.name, exact): ex.submit(timed, case_run_task, scenario, m.design, c, False, exact)
                           for c in cases for exact in (True, False) if not (exact and c.name == paper.name)})
            closed_f[name] = ex.submit(timed, case_run_task, scenario, m.design, paper, True, True)
            margins_f[name] = ex.submit(with_margins, scenario, m.design)
        if failed:
            raise failed[next(n for n in names if n in failed)]
        runs = {}
        effort_runs = {(name, paper.name): (matched[name].twin_trajectory, matched[name].twin_metrics)
                       for name in names}
        worst, front_f = {}, {}
        for name in order:
            for (n, case, exact), f in runs_f.items():
                if n == name:
                    (effort_runs if exact else runs)[(name, case)], seconds = f.result()
                    progress.step(f"{name} on the twin at {case}" + (", exact angles" if exact else ""),
                                  seconds=seconds)
            worst[name] = max(vertices, key=lambda c: effort_runs[(name, c.name)][1].iae)
            front_f[name] = [ex.submit(timed, front_point_task, scenario, name, W, matched[name].W_e,
                                       (paper, worst[name]))
                             for W in front_weights(scenario, matched[name].W_e) if W != matched[name].W_e]
        sensitivity = {}
        for name in names:
            with_traj, with_m = effort_runs[(name, paper.name)]
            (closed_traj, closed_m), seconds = closed_f[name].result()
            sensitivity[name] = backlash_sensitivity(with_traj, closed_traj, iae_with_backlash=with_m.iae,
                                                     iae_backlash_closed=closed_m.iae)
            progress.step(f"{name}: backlash sensitivity", seconds=seconds)
        fronts = {}
        for name in names:
            points = []
            for f in front_f[name]:
                point, seconds = f.result()
                points.append(point)
                progress.step(f"{name}: front at W_e = {point.W_e:.4g}", seconds=seconds)
            m = matched[name]
            status, reason = certificate_status(m.design)
            (pc_traj, pc_m), (wv_traj, wv_m) = effort_runs[(name, paper.name)], effort_runs[(name, worst[name].name)]
            limit = scenario.plant.torque_limit
            points.append(FrontPoint(m.W_e, True, status, reason, m.design.loop_certificate.relies_on_friction,
                                     pc_m, wv_m, run_effort(pc_traj, limit), run_effort(wv_traj, limit)))
            fronts[name] = tuple(sorted(points, key=lambda p: p.W_e))
        matched = {name: dataclasses.replace(matched[name], design=margins_f[name].result()) for name in names}
        lmi_matched = {}
        for name, f in lmi_f.items():
            lmi_matched[name], seconds = f.result()
            progress.step(f"LMI family: matched {name}, W_e = {lmi_matched[name].W_e:.4g}", seconds=seconds)
    designs = {name: DesignComparison(matched=matched[name], worst_vertex=worst[name].name,
                                      runs={c.name: runs[(name, c.name)] for c in cases},
                                      effort_runs={c.name: effort_runs[(name, c.name)] for c in cases},
                                      backlash_sensitivity=sensitivity[name], front=fronts[name]) for name in names}
    dense = {n: dense_servo_models(scenario, n) for n in names}
    cross = cross_objectives({n: matched[n].design for n in names if matched[n].design.bound is not None}, dense,
                             gains={n: matched[n].design for n in names})
    return Comparison(scenario=scenario, budget=matched[names[0]].budget, paper_case=paper.name,
                      designs=designs, cross_objectives=cross,
                      sampled={n: sampled_norms(matched[n].design, dense[n]) for n in names},
                      lmi_family=lmi_family(lmi_matched, dense, paper.name) if lmi_matched else None)
