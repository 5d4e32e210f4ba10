"""Decode what a test wrote into an .rrd file (rerun 0.41's RrdReader, pyarrow columns)."""
from __future__ import annotations

import numpy as np
from rerun.chunk import RrdReader


def rows(path, entity: str, component: str, timeline: "str | None" = None) -> list:
    """[(time or None, value)] of one component of one entity, sorted by time; values are
    the per-row python lists (a batch of instances)."""
    out = []
    for chunk in RrdReader(str(path)).stream():
        if chunk.entity_path != "/" + entity.strip("/"):
            continue
        batch = chunk.to_record_batch()
        if component not in batch.schema.names:
            continue
        times = batch.column(timeline).to_pylist() if timeline and timeline in batch.schema.names else [None] * batch.num_rows
        out += [(t, v) for t, v in zip(times, batch.column(component).to_pylist()) if v is not None]
    return sorted(out, key=lambda tv: -1 if tv[0] is None else tv[0])


def image(path, entity: str, archetype: str, frame: int, dtype) -> np.ndarray:
    """The image an ``archetype`` ("Image", "DepthImage", "SegmentationImage") logged at ``frame``."""
    buf = dict(rows(path, entity, f"{archetype}:buffer", "frame"))[frame][0]
    fmt = dict(rows(path, entity, f"{archetype}:format", "frame"))[frame][0]
    a = np.frombuffer(bytes(buf), dtype=dtype)
    return a.reshape(fmt["height"], fmt["width"], -1).squeeze(-1) if a.size == fmt["height"] * fmt["width"] \
        else a.reshape(fmt["height"], fmt["width"], -1)


def views(path) -> list:
    """[(class identifier, space origin)] of the views in the file's blueprint."""
    reader = RrdReader(str(path))
    found = []
    for chunk in reader.stream(store=reader.blueprints()[0]):
        batch = chunk.to_record_batch()
        if "ViewBlueprint:class_identifier" in batch.schema.names:
            cls = batch.column("ViewBlueprint:class_identifier").to_pylist()[0][0]
            origin = batch.column("ViewBlueprint:space_origin").to_pylist()[0][0]
            found.append((cls, origin))
    return found
