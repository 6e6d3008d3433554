"""The summary document and the flattening of records into recording properties."""

from __future__ import annotations

import dataclasses
import re
from typing import Iterable

import numpy as np

from twin.presentation.tables import format_cell
from twin.review.inputs import ReviewInputs
from twin.review.mismatch import Mismatch
from twin.runs.metrics import METRIC_KEYS


def _flatten(value, prefix: str, out: dict) -> None:
    """Scalars, strings and numeric arrays of nested dicts/lists under dotted keys."""
    if isinstance(value, dict):
        for k, v in value.items():
            _flatten(v, f"{prefix}.{k}" if prefix else str(k), out)
        return
    if value is None:
        return
    if isinstance(value, (bool, int, float, str)):
        out[prefix] = value
        return
    if isinstance(value, (list, tuple)):
        if all(isinstance(v, str) for v in value) and value:
            out[prefix] = list(value)
            return
        try:
            a = np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            a = None
        if a is not None and a.size and a.dtype != object:
            out[prefix] = a.ravel().tolist()
            if a.ndim > 1:
                out[f"{prefix}.shape"] = list(a.shape)
            return
        for i, v in enumerate(value):
            _flatten(v, f"{prefix}.{i}", out)


def _property_name(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]", "_", name)


def _fmt(value) -> str:
    return format_cell(value, missing="n/a")


def summary_markdown(folder: ReviewInputs, deltas: Iterable[Mismatch] = (), *,
                     title: str | None = None) -> str:
    """The scenario, the controllers, the metric table and the mismatch peaks as markdown."""
    sc = folder.scenario
    on = [f.name for f in dataclasses.fields(sc.effects) if getattr(sc.effects, f.name)]
    lines = [
        f"# Run `{title if title is not None else folder.path.name}`: scenario `{sc.name}`",
        "",
        f"Reference step {sc.reference:.6g} rad on the load disc, duration {sc.duration:g} s, "
        f"control period {sc.control_period * 1e3:g} ms, physics step {sc.physics_timestep * 1e3:g} ms.",
        "",
        f"Inertia box: J_d* in [{sc.box.J_d_star[0]:.4g}, {sc.box.J_d_star[1]:.4g}] kg m^2, "
        f"J_l in [{sc.box.J_l[0]:.4g}, {sc.box.J_l[1]:.4g}] kg m^2.",
        "",
        "Twin effects on: " + (", ".join(on) if on else "none (the consistent twin)") + ".",
        f"Reduced model: dead zone {'on' if sc.reduced.dead_zone else 'off'}, "
        f"LuGre {sc.reduced.lugre.value}.",
        "",
        "## Plant parameters",
        "",
        "| parameter | value | unit | source |",
        "|---|---|---|---|",
    ]
    lines += _parameter_rows(sc.plant, "")
    if folder.controllers:
        lines += ["", "## Controllers", "", "| controller | objective (gamma) | status | sample time (s) |",
                  "|---|---|---|---|"]
        for name, record in folder.controllers.items():
            objective = record.get(record.get("objective", "gamma"))
            status = record.get("solver_status")
            lines.append(f"| {name} | {_fmt(objective)} | {_fmt(status)} | "
                         f"{_fmt(record.get('sample_time'))} |")
    if folder.metrics:
        metric_names = list(METRIC_KEYS)
        lines += ["", "## Metrics", "", "| controller | plant | case | " + " | ".join(metric_names) + " |",
                  "|---|---|---|" + "---|" * len(metric_names)]
        for key, m in folder.metrics.items():
            values = m.to_dict()
            lines.append(f"| {key.controller} | {key.plant_kind} | {key.case} | "
                         + " | ".join(_fmt(values[name]) for name in metric_names) + " |")
    deltas = tuple(deltas)
    if deltas:
        lines += ["", "## Mismatch twin - reduced (load angle)", "",
                  "| controller | case | peak (rad) | RMS (rad) |", "|---|---|---|---|"]
        for m in deltas:
            lines.append(f"| {m.controller} | {m.case} | {m.peak('theta_l'):.4g} | "
                         f"{m.rms('theta_l'):.4g} |")
    return "\n".join(lines) + "\n"


def _parameter_rows(obj, prefix: str) -> list[str]:
    rows = []
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        if dataclasses.is_dataclass(value):
            rows += _parameter_rows(value, f"{prefix}{f.name}.")
        else:
            rows.append(f"| {prefix}{f.name} | {_fmt(value)} | {f.metadata.get('unit', '')} | "
                        f"{f.metadata.get('source', '')} |")
    return rows
