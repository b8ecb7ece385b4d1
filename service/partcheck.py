"""Validation of uploaded parts: inline for small files, as a background job for large ones.

A 1M-face STL takes ~7 s to validate and orient (~30 s with inconsistent winding) on one
core: too long to hold an upload open behind a factory proxy. ``POST /v1/parts`` therefore
checks files up to ``Settings.part_inline_max_bytes`` at once (the 422 explains a bad file
in the same answer) and only stores larger ones, answering 202 with the part in state
``checking`` while a ``part_validate`` job (leased, retried, visible) does the work.
"""

from __future__ import annotations

from typing import Any

from planning.errors import PartError
from planning.parts import Part, PartLimits, load_part
from service.errors import JobInputError
from service.settings import Settings
from service.store import JobStore
from service.store.blobs import BlobStore

__all__ = ["check_stored_part", "geometry_fields", "part_limits"]


def part_limits(settings: Settings) -> PartLimits:
    return PartLimits(max_faces=settings.max_part_faces)


def geometry_fields(part: Part) -> dict[str, Any]:
    """The part resource's geometry (SI units) from a validated part."""
    lo, hi = part.bounds
    return {
        "state": "ready",
        "error": None,
        "n_vertices": len(part.mesh.vertices),
        "n_faces": part.n_faces,
        "area_m2": float(part.area),
        "bounds_m": [list(map(float, lo)), list(map(float, hi))],
        "warnings": list(part.warnings),
    }


def check_stored_part(store: JobStore, settings: Settings, part_id: str) -> dict[str, Any]:
    """Validate a stored upload and write the outcome to its resource; return the body.

    Raises
    ------
    PartError
        The mesh is invalid (the resource then says ``invalid`` with the reason).
    JobInputError
        No part ``part_id`` is stored.
    """
    rec = store.get_resource("part", part_id)
    if rec is None:
        raise JobInputError(f"part_id: no part {part_id} is stored")
    body = dict(rec.body)
    path = BlobStore(settings.data_dir).path("part", part_id, body["file_type"])
    try:
        part = load_part(
            path,
            body["units"],
            file_type=body["file_type"],
            name=body["name"],
            limits=part_limits(settings),
        )
    except PartError as exc:
        body.update(state="invalid", error=str(exc))
        store.update_resource("part", part_id, body)
        raise
    body.update(geometry_fields(part))
    store.update_resource("part", part_id, body)
    return body
