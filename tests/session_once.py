"""Build an expensive read-only result once per test session, across pytest-xdist workers.

The workers of one ``pytest -n N`` session share the parent of their base temp folders
(``<session basetemp>/popen-gwK``); the first worker to ask builds the result there under an
exclusive file lock while the others wait on it, then every worker reads the same folder. A
plain (no xdist) session builds in its own base temp folder. A build that raises is recorded,
so the other workers fail at once with its message instead of building it again.
"""

from __future__ import annotations

import fcntl
import os
import shutil
import traceback
from collections.abc import Callable
from pathlib import Path

import pytest

__all__ = ["once_in", "once_per_session", "snapshot"]

DONE, FAILED = ".done", ".failed"


def _session_root(tmp_path_factory: pytest.TempPathFactory) -> Path:
    base = tmp_path_factory.getbasetemp()
    # an xdist worker's base temp is <session basetemp>/<worker id>; the session's is shared
    return base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base


def once_per_session(
    tmp_path_factory: pytest.TempPathFactory, name: str, build: Callable[[Path], None]
) -> Path:
    """The folder ``name`` that ``build`` filled, built by exactly one worker of this session."""
    return once_in(_session_root(tmp_path_factory), name, build)


def once_in(root: Path, name: str, build: Callable[[Path], None]) -> Path:
    """``root / name`` filled by ``build`` unless a process did it before (or failed)."""
    target = root / name
    with open(root / f"{name}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # released when the file closes
        if (target / FAILED).is_file():
            pytest.fail(
                f"building {name} failed in another worker:\n{(target / FAILED).read_text()}"
            )
        if (target / DONE).is_file():
            return target
        shutil.rmtree(target, ignore_errors=True)
        target.mkdir()
        try:
            build(target)
        except BaseException:
            (target / FAILED).write_text(traceback.format_exc())
            raise
        (target / DONE).touch()
        return target


def snapshot(folder: Path) -> dict[str, tuple[int, int]]:
    """Each file's (size, mtime) under ``folder``: the users of a shared result compare it
    before and after to show they only read it."""
    return {
        str(p.relative_to(folder)): (p.stat().st_size, p.stat().st_mtime_ns)
        for p in sorted(folder.rglob("*"))
        if p.is_file()
    }
