"""What a job leaves behind besides its artifacts: thermograms stored as resources, so an
analysis job can take them by id (the simulation job's record, the twin's captures)."""

from __future__ import annotations

import tempfile
from pathlib import Path

from service.jobs.context import JobContext
from service.store.thermograms import put_thermogram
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
    rec, _ = put_thermogram(ctx.store, ctx.blobs, data, "npz", thermogram, name)
    return rec.id
