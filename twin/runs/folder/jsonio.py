"""The run folder's JSON files, written and read back.

Layout (insertion order kept, non-finite floats as ``null``):

- ``metrics.json``: ``{controller: {plant_kind: {case: {metric: value}}}}`` with
  the keys of :data:`twin.runs.metrics.METRIC_KEYS` (:func:`metrics_document`),
  and first, where the writer names them, the designs that ran under
  :data:`DESIGN_SET_KEY` (:meth:`twin.design.design_set.DesignSet.to_dict`:
  the source, each design's ``W_e`` and whether it is certified);
- ``controllers.json``: ``{controller: {...}}`` with at least
  :data:`~twin.runs.folder.layout.CONTROLLER_KEYS`, ``vertices`` a list of
  objects with at least :data:`~twin.runs.folder.layout.VERTEX_KEYS`.
"""

from __future__ import annotations

import dataclasses
import enum
import json
import math
from pathlib import Path
from typing import Mapping

import numpy as np

from twin.errors import ParameterError
from twin.runs.folder.layout import RunKey
from twin.runs.metrics import METRIC_KEYS, StepMetrics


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


def reject_json_constant(name: str):
    raise ValueError(f"{name} is not JSON (write null)")


DESIGN_SET_KEY = "design_set"  # metrics.json's entry naming the designs that ran (not a controller)


def metrics_document(metrics: Mapping[RunKey, StepMetrics], design_set=None) -> dict:
    """The ``metrics.json`` object ``{controller: {plant_kind: {case: metrics}}}``, in insertion order.

    ``design_set`` (a :class:`~twin.design.design_set.DesignSet` or its dict) comes first,
    under :data:`DESIGN_SET_KEY`.
    """
    doc: dict = {} if design_set is None else {DESIGN_SET_KEY: json_ready(design_set)}
    for key, m in metrics.items():
        doc.setdefault(key.controller, {}).setdefault(key.plant_kind, {})[key.case] = m.to_dict()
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
        data = json.loads(path.read_text(encoding="utf-8"), parse_constant=reject_json_constant)
    except (OSError, ValueError) as err:
        raise ParameterError("metrics", str(path), f"a readable metrics.json ({err})") from None
    expected = "{controller: {plant_kind: {case: {" + ", ".join(METRIC_KEYS) + "}}}}"
    out = {}
    try:
        for controller, plants in data.items():
            if controller == DESIGN_SET_KEY:
                continue
            for plant_kind, cases in plants.items():
                for case, values in cases.items():
                    m = StepMetrics.from_dict(values)
                    if not all(v is None or (isinstance(v, (int, float)) and not isinstance(v, bool))
                               for v in values.values()):
                        raise ParameterError("metrics", values, "numbers or null")
                    out[RunKey(controller, plant_kind, case)] = m
    except (AttributeError, ParameterError):
        raise ParameterError("metrics", str(path), expected) from None
    return out
