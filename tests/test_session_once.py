"""tests/session_once.py: racing processes build a shared result exactly once; a failed build
fails the others at once instead of being rebuilt."""

from __future__ import annotations

import multiprocessing
import time
from pathlib import Path

import pytest

from tests.session_once import once_in, snapshot


def _slow_build(folder: Path) -> None:
    # each build leaves a mark outside the folder, so the test counts builds
    with open(folder.parent / "builds.log", "a") as log:
        log.write("built\n")
    time.sleep(0.3)  # long enough for the other processes to reach the lock
    (folder / "value.txt").write_text("42")


def _race(root: Path) -> str:
    return (once_in(root, "shared", _slow_build) / "value.txt").read_text()


def test_racing_processes_build_once_and_all_read_the_result(tmp_path: Path) -> None:
    with multiprocessing.get_context("fork").Pool(3) as pool:
        values = pool.map(_race, [tmp_path] * 3)
    assert values == ["42"] * 3
    assert (tmp_path / "builds.log").read_text() == "built\n"
    # a later call reads the same folder and builds nothing
    assert (once_in(tmp_path, "shared", _slow_build) / "value.txt").read_text() == "42"
    assert (tmp_path / "builds.log").read_text() == "built\n"


def test_a_failed_build_fails_the_next_caller_with_its_message(tmp_path: Path) -> None:
    def broken(folder: Path) -> None:
        raise RuntimeError("the demo broke")

    with pytest.raises(RuntimeError, match="the demo broke"):
        once_in(tmp_path, "shared", broken)
    with pytest.raises(pytest.fail.Exception, match="the demo broke"):
        once_in(tmp_path, "shared", _slow_build)
    assert not (tmp_path / "builds.log").exists()


def test_snapshot_sees_a_write(tmp_path: Path) -> None:
    (tmp_path / "a.txt").write_text("a")
    before = snapshot(tmp_path)
    assert snapshot(tmp_path) == before
    (tmp_path / "a.txt").write_text("ab")
    assert snapshot(tmp_path) != before
