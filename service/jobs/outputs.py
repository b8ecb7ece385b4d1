"""What a job leaves behind besides its artifacts: thermograms stored as resources, so an
analysis job can take them by id (the simulation job's record, the twin's captures)."""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

from service.jobs.context import JobContext
from thermal.io import write_thermogram
from thermal.thermogram import Thermogram

__all__ = ["store_thermogram", "thermogram_npz"]


def thermogram_npz(thermogram: Thermogram) -> bytes:
    """The thermogram as the bytes of an NPZ file (``thermal.io`` reads it back)."""
    with tempfile.TemporaryDirectory() as tmp:
        return write_thermogram(thermogram, Path(tmp) / "thermogram.npz").read_bytes()


def store_thermogram(
    thermogram: Thermogram, name: str, ctx: JobContext, data: bytes | None = None
) -> str:
    """Store ``thermogram`` (NPZ) as a thermogram resource; returns its id (sha256)."""
    data = thermogram_npz(thermogram) if data is None else data
    digest = ctx.blobs.put("thermogram", data, "npz")
    n, h, w = thermogram.frames.shape
    ctx.store.put_resource(
        "thermogram",
        digest,
        {
            "id": digest,
            "name": name,
            "file_type": "npz",
            "size_bytes": len(data),
            "n_frames": int(n),
            "height": int(h),
            "width": int(w),
            "frame_rate_hz": float(thermogram.frame_rate_hz),
            "created_at": time.time(),
        },
    )
    return digest
