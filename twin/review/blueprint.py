"""The recording's default layout (blueprint)."""

from __future__ import annotations

from pathlib import Path
from typing import Iterable, Mapping

import rerun.blueprint as rrb

from twin.review.inputs import (_SIGNAL, REFERENCE_ENTITY, REPORT_ENTITY, SUMMARY_ENTITY, TIMELINE,
                                ReviewInputs, _part, mismatch_entity, run_entity)
from twin.review.mismatch import Mismatch


def session_blueprint(folder: ReviewInputs, *, deltas: Iterable[Mismatch] = (), mechanism: bool = False,
                      cameras: Mapping[Path, str] | None = None) -> rrb.Blueprint:
    """The default layout: one tab per case, plus the figures when there are any.

    Each case tab: the load angle of twin, reduced model and reference
    overlaid; the input torque; the backlash angle; the drive and load
    friction; the load-angle mismatch; beside them the 3D mechanism, the
    camera (when the run has video) and the summary document.
    """
    cameras = dict(cameras or {})
    deltas = tuple(deltas)
    tabs = []
    for case in folder.cases:
        keys = [k for k in folder.keys() if k.case == case]

        def series(column: str, title: str | None = None, extra=()) -> rrb.TimeSeriesView:
            s = _SIGNAL[column]
            return rrb.TimeSeriesView(
                name=f"{title or s.label} ({s.unit}), {case}", origin="/",
                contents=[*extra, *(run_entity(k, column) for k in keys)],
                plot_legend=rrb.PlotLegend(visible=True))

        plots = [
            series("theta_l", "load angle: twin, reduced, reference", extra=[REFERENCE_ENTITY]),
            series("tau"),
            series("backlash_angle"),
            rrb.Horizontal(series("friction_d"), series("friction_l")),
        ]
        case_deltas = [m for m in deltas if m.case == case]
        if case_deltas:
            plots.append(rrb.TimeSeriesView(
                name=f"load angle mismatch twin - reduced (rad), {case}", origin="/",
                contents=[mismatch_entity(m.controller, m.case, "theta_l") for m in case_deltas],
                plot_legend=rrb.PlotLegend(visible=True)))
        side = []
        if mechanism and any(k.plant_kind == "twin" for k in keys):
            side.append(rrb.Spatial3DView(name=f"mechanism (twin), {case}", origin=f"/mechanism/{case}"))
        for entity in (e for e in cameras.values() if e.startswith(f"/camera/{case}/")
                       or not any(e.startswith(f"/camera/{c}/") for c in folder.cases)):
            side.append(rrb.Spatial2DView(name=f"camera {entity.removeprefix('/camera/')}",
                                          origin=entity))
        side.append(rrb.TextDocumentView(name="scenario and metrics", origin=SUMMARY_ENTITY))
        tabs.append(rrb.Horizontal(
            rrb.Vertical(*plots, row_shares=[2.0] + [1.0] * (len(plots) - 1)),
            rrb.Vertical(*side),
            column_shares=[3.0, 2.0], name=case))
    if folder.figures:
        tabs.append(rrb.Grid(*(rrb.Spatial2DView(name=p.stem, origin=f"/figures/{_part(p.stem)}")
                               for p in folder.figures), name="figures"))
    if folder.report is not None:
        tabs.append(rrb.TextDocumentView(name="report", origin=REPORT_ENTITY))
    return rrb.Blueprint(rrb.Tabs(*tabs), rrb.TimePanel(timeline=TIMELINE),
                         auto_layout=False, auto_views=False)
