"""A thermogram resource: the file in the blob store and its ``ThermogramModel`` record.

Uploads (``POST /v1/thermograms``) and the thermograms jobs make (a simulation's record, the
digital twin's captures) are stored the same way, so an analysis job takes either by id.
"""

from __future__ import annotations

import time

from api_schemas.resources import ThermogramModel
from service.store.base import JobStore, ResourceRecord
from service.store.blobs import BlobStore
from thermal.thermogram import Thermogram

__all__ = ["put_thermogram"]


def put_thermogram(
    store: JobStore,
    blobs: BlobStore,
    data: bytes,
    file_type: str,
    thermogram: Thermogram,
    name: str,
) -> tuple[ResourceRecord, bool]:
    """Store the file ``data`` (format ``file_type``; ``thermogram`` is what it holds) under
    its sha256; (record, True when it was not stored before)."""
    digest = blobs.put("thermogram", data, file_type)
    n, h, w = thermogram.frames.shape
    model = ThermogramModel(
        id=digest,
        name=name,
        file_type=file_type,  # type: ignore[arg-type]  # checked by the model
        size_bytes=len(data),
        n_frames=int(n),
        height=int(h),
        width=int(w),
        frame_rate_hz=thermogram.frame_rate_hz if thermogram.times_s.size > 1 else None,
        created_at=time.time(),
    )
    return store.put_resource("thermogram", digest, model.model_dump())
