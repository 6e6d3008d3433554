"""Reading a recording back: what an ``.rrd`` holds."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from rerun.chunk import RrdReader

from twin.errors import ParameterError
from twin.review.inputs import TIMELINE


@dataclass(frozen=True)
class EntitySummary:
    """What a recording holds for one entity."""

    path: str
    samples: int  # rows on the time timeline
    static: bool  # has static data (styling, geometry, documents)
    components: tuple[str, ...]
    time_range: tuple[float, float] | None  # s, first and last sample; None without samples


@dataclass(frozen=True)
class ViewSummary:
    """One view of a blueprint."""

    kind: str  # TimeSeries, Spatial3D, Spatial2D, TextDocument, ...
    name: str
    origin: str
    contents: tuple[str, ...]  # the view's entity-path query


@dataclass(frozen=True)
class SessionSummary:
    """What :func:`inspect_session` found in an ``.rrd``."""

    path: Path
    application_id: str
    recording_id: str
    entities: tuple[EntitySummary, ...]
    properties: tuple[str, ...]  # recording property names
    views: tuple[ViewSummary, ...]  # of the blueprint stored in the recording

    @property
    def has_blueprint(self) -> bool:
        return bool(self.views)

    @property
    def time_range(self) -> tuple[float, float] | None:
        """First and last instant over every entity, s."""
        ranges = [e.time_range for e in self.entities if e.time_range is not None]
        if not ranges:
            return None
        return min(r[0] for r in ranges), max(r[1] for r in ranges)

    def entity(self, path: str) -> EntitySummary:
        """The entity ``path``; :class:`KeyError` if the recording lacks it."""
        for e in self.entities:
            if e.path == path:
                return e
        raise KeyError(path)

    def format(self) -> str:
        """A text listing: ids, time range, blueprint views, properties, entities and counts."""
        tr = self.time_range
        lines = [f"{self.path}: application {self.application_id}, recording {self.recording_id}",
                 "time range: " + (f"{tr[0]:.6g} .. {tr[1]:.6g} s" if tr else "none"),
                 f"blueprint: {len(self.views)} views" if self.views else "blueprint: none",
                 f"properties: {', '.join(self.properties) or 'none'}",
                 f"entities: {len(self.entities)}"]
        for v in self.views:
            lines.append(f"  view {v.kind:<12} {v.name!r} origin {v.origin}")
        for e in self.entities:
            when = f"{e.time_range[0]:.6g} .. {e.time_range[1]:.6g} s" if e.time_range else "static"
            lines.append(f"  {e.path}  samples={e.samples}  {when}")
        return "\n".join(lines)


def inspect_session(path: str | Path) -> SessionSummary:
    """Read a recording back with ``rerun.chunk.RrdReader`` and summarize it.

    Raises
    ------
    ParameterError
        The file is missing, not an ``.rrd``, or holds no recording.
    """
    path = Path(path)
    if not path.is_file():
        raise ParameterError("session", str(path), "an existing .rrd file")
    try:
        reader = RrdReader(path)
        recordings = reader.recordings()
        if not recordings:
            raise ParameterError("session", str(path), "an .rrd with a recording")
        entry = recordings[0]
        chunks = list(reader.store(store=entry).stream())  # needs the footer a complete file has
        views = _views(reader) if reader.blueprints() else ()
    except ParameterError:
        raise
    except (RuntimeError, ValueError, OSError) as err:  # what the reader raises on a bad file
        raise ParameterError("session", str(path), f"a readable .rrd ({err})") from None
    samples: dict[str, int] = {}
    static: dict[str, bool] = {}
    components: dict[str, set] = {}
    ranges: dict[str, tuple[int, int]] = {}
    properties = []
    for ch in chunks:
        p = ch.entity_path
        if p.startswith("/__properties"):
            name = p.removeprefix("/__properties").lstrip("/")
            if name and name not in properties:
                properties.append(name)
            continue
        batch = ch.to_record_batch()
        names = [n for n in batch.schema.names if ":" in n]
        components.setdefault(p, set()).update(names)
        static[p] = static.get(p, False) or ch.is_static
        samples.setdefault(p, 0)
        if not ch.is_static and TIMELINE in ch.timeline_names:
            samples[p] += ch.num_rows
            ns = batch.column(TIMELINE).cast("int64").to_numpy()
            lo, hi = int(ns.min()), int(ns.max())
            old = ranges.get(p)
            ranges[p] = (lo, hi) if old is None else (min(old[0], lo), max(old[1], hi))
    entities = tuple(EntitySummary(
        p, samples[p], static[p], tuple(sorted(components[p])),
        None if p not in ranges else (ranges[p][0] * 1e-9, ranges[p][1] * 1e-9))
        for p in sorted(samples))
    return SessionSummary(path, entry.application_id, entry.recording_id, entities,
                          tuple(sorted(properties)), views)


def _views(reader: RrdReader) -> tuple[ViewSummary, ...]:
    fields: dict[str, dict] = {}
    for ch in reader.store(store=reader.blueprints()[0]).stream():
        p = ch.entity_path
        if not p.startswith("/view/"):
            continue
        view = p.removeprefix("/view/").split("/")[0]
        batch = ch.to_record_batch()
        record = fields.setdefault(view, {})
        for n in batch.schema.names:
            if n.startswith(("ViewBlueprint:", "ViewContents:")):
                value = batch.column(n).to_pylist()[-1]
                record[n] = value
    out = []
    for record in fields.values():
        def first(key):
            value = record.get(key) or [""]
            return value[0] if isinstance(value, list) else value
        out.append(ViewSummary(first("ViewBlueprint:class_identifier"),
                               first("ViewBlueprint:display_name"),
                               first("ViewBlueprint:space_origin"),
                               tuple(record.get("ViewContents:query") or ())))
    return tuple(sorted(out, key=lambda v: (v.kind, v.name, v.origin)))


def read_scalar_series(path: str | Path, entities) -> dict[str, tuple]:
    """The ``Scalars`` logged on the time timeline for each of ``entities``, read back.

    Returns ``{entity: (t_ns, values)}`` (int64 nanoseconds and float64, in
    time order) for the entities the recording holds; a row that is not one
    scalar becomes NaN. Raises :class:`ParameterError` like :func:`inspect_session`.
    """
    import numpy as np

    wanted = set(entities)
    parts: dict[str, list] = {}
    try:
        reader = RrdReader(Path(path))
        for ch in reader.store(store=reader.recordings()[0]).stream():
            p = ch.entity_path
            if p not in wanted or ch.is_static or TIMELINE not in ch.timeline_names:
                continue
            batch = ch.to_record_batch()
            if SCALARS_COLUMN not in batch.schema.names:
                continue
            column = batch.column(SCALARS_COLUMN)
            lengths = column.value_lengths().to_numpy(zero_copy_only=False)
            flat = column.flatten().to_numpy(zero_copy_only=False).astype(float)
            values = np.full(len(lengths), np.nan)
            single = lengths == 1
            starts = np.concatenate(([0], np.cumsum(np.nan_to_num(lengths, nan=0))[:-1])).astype(int)
            values[single] = flat[starts[single]]
            parts.setdefault(p, []).append((batch.column(TIMELINE).cast("int64").to_numpy(), values))
    except (RuntimeError, ValueError, OSError, IndexError) as err:
        raise ParameterError("session", str(path), f"a readable .rrd ({err})") from None
    out = {}
    for p, chunks in parts.items():
        t = np.concatenate([c[0] for c in chunks])
        v = np.concatenate([c[1] for c in chunks])
        order = np.argsort(t, kind="stable")
        out[p] = (t[order], v[order])
    return out


SCALARS_COLUMN = "Scalars:scalars"  # rr.Scalars' component in an .rrd (Rerun 0.41)
