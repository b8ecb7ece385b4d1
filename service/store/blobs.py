"""The blob store: every file the service keeps (parts, thermograms, job artifacts) under one
data folder, with one layout and atomic writes. Routers and jobs both go through it.

Layout (relative to the data folder)::

    parts/<sha256>.<ext>                     uploaded part meshes, as uploaded
    thermograms/<sha256>.<ext>               uploaded or simulated thermograms
    artifacts/<job id>/<attempt>/<name>      result files of one attempt of a job

Artifact records store the path relative to the data folder, so a data folder can move.
"""

from __future__ import annotations

import hashlib
import os
import shutil
from pathlib import Path
from typing import Literal

from service.errors import StoreError

__all__ = ["BlobKind", "BlobStore"]

BlobKind = Literal["part", "thermogram"]
_FOLDERS: dict[str, str] = {"part": "parts", "thermogram": "thermograms"}


class BlobStore:
    """Files under ``data_dir``; content-addressed blobs and per-attempt artifact folders."""

    def __init__(self, data_dir: Path) -> None:
        self.data_dir = Path(data_dir)

    def path(self, kind: BlobKind, blob_id: str, ext: str) -> Path:
        """Absolute path of a stored part or thermogram."""
        return self.data_dir / _FOLDERS[kind] / f"{blob_id}.{ext}"

    def put(self, kind: BlobKind, data: bytes, ext: str) -> str:
        """Store ``data`` under its sha256 (atomic: readers never see a partial file)."""
        digest = hashlib.sha256(data).hexdigest()
        write_atomic(self.path(kind, digest, ext), data)
        return digest

    def artifact_dir(self, job_id: str, attempt: int) -> Path:
        """Relative folder of one attempt's artifacts (a re-run never overwrites a served file)."""
        return Path("artifacts") / job_id / str(attempt)

    def write_artifact(self, job_id: str, attempt: int, name: str, data: bytes) -> Path:
        """Write one artifact; returns its path relative to the data folder."""
        if "/" in name or name.startswith(".") or not name:
            raise StoreError(f"artifact name must be a plain file name, got {name!r}")
        rel = self.artifact_dir(job_id, attempt) / name
        write_atomic(self.data_dir / rel, data)
        return rel

    def resolve(self, relative: str | Path) -> Path:
        """Absolute path of a stored artifact path."""
        return self.data_dir / relative

    def remove_attempt(self, job_id: str, attempt: int) -> None:
        shutil.rmtree(self.data_dir / self.artifact_dir(job_id, attempt), ignore_errors=True)

    def remove_job(self, job_id: str) -> None:
        shutil.rmtree(self.data_dir / "artifacts" / job_id, ignore_errors=True)


def write_atomic(path: Path, data: bytes) -> None:
    """Write via a temporary file in the same folder and rename it into place."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(path.suffix + f".{os.getpid()}.tmp")
    tmp.write_bytes(data)
    os.replace(tmp, path)
