"""Shared fixtures (the reference-data folder, seeded random generators, the demo cell) and the
order the modules run in (longest first, so that no worker is left alone with a long one), and
the quick demo's run, made once per session for every xdist worker."""

from __future__ import annotations

import json
import os
import pickle
from collections import defaultdict
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pytest

from planning.cell import Cell, build_cell
from planning.parts import bicycle_frame
from planning.robot import load_robot
from tests.session_once import once_per_session, snapshot

if TYPE_CHECKING:
    from service.virtual.demo import DemoResult

REPO = Path(__file__).resolve().parents[1]
SHARED_DATA = Path(os.environ.get("THERMOPLAN_SHARED_DATA", REPO.parent / "shared" / "data"))
# Seconds per test module (setup + call + teardown, 2 xdist workers), written by
# `pytest -n 2 --store-durations`. Only the order of the run depends on it, never a result.
DURATIONS = Path(__file__).with_name("durations.json")
# A module not in DURATIONS yet (a new one): its guessed seconds per test, per slow test.
NEW_TEST_S, NEW_SLOW_TEST_S = 0.3, 15.0


def pytest_addoption(parser: pytest.Parser) -> None:
    parser.addoption(
        "--store-durations",
        action="store_true",
        help=f"record each module's seconds of this run in {DURATIONS.name} (merged)",
    )


def _module(nodeid: str) -> str:
    return nodeid.split("::", 1)[0]


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """Modules longest first, each kept whole and in its own order (module fixtures are built
    once). xdist's ``--dist loadscope --no-loadscope-reorder`` (pyproject.toml) hands modules to
    the workers in this order, as each asks for more: longest-processing-time-first scheduling,
    so the run does not end with one worker idle while the other runs a long module."""
    known: dict[str, float] = json.loads(DURATIONS.read_text()) if DURATIONS.is_file() else {}
    modules: dict[str, list[pytest.Item]] = defaultdict(list)
    for item in items:
        modules[_module(item.nodeid)].append(item)

    def seconds(name: str) -> float:
        if name in known:
            return known[name]
        slow = sum(item.get_closest_marker("slow") is not None for item in modules[name])
        return NEW_SLOW_TEST_S * slow + NEW_TEST_S * (len(modules[name]) - slow)

    order = sorted(modules, key=seconds, reverse=True)  # stable: ties keep collection order
    items[:] = [item for name in order for item in modules[name]]


class DurationStore:
    """``--store-durations``: sums each module's report durations; the controller writes them."""

    def __init__(self) -> None:
        self.seconds: dict[str, float] = defaultdict(float)

    def pytest_runtest_logreport(self, report: pytest.TestReport) -> None:
        self.seconds[_module(report.nodeid)] += report.duration

    def pytest_sessionfinish(self, session: pytest.Session) -> None:
        if hasattr(session.config, "workerinput"):  # an xdist worker: the controller writes
            return
        known = json.loads(DURATIONS.read_text()) if DURATIONS.is_file() else {}
        known.update({name: round(s, 1) for name, s in self.seconds.items()})
        existing = {k: v for k, v in sorted(known.items()) if (REPO / k).is_file()}
        DURATIONS.write_text(json.dumps(existing, indent=1) + "\n")


def pytest_configure(config: pytest.Config) -> None:
    if config.getoption("store_durations"):
        config.pluginmanager.register(DurationStore(), "thermoplan-duration-store")


@pytest.fixture(scope="session")
def shared_data() -> Path:
    """``../shared/data`` (TSPLIB, OR-Library, thermography); skips when absent."""
    if not SHARED_DATA.is_dir():
        pytest.skip(f"reference data folder {SHARED_DATA} is absent (set THERMOPLAN_SHARED_DATA)")
    return SHARED_DATA


@pytest.fixture(scope="session")
def demo_cell() -> Cell:
    """The demo cell (KR 16-2 with the thermography tool, the demo bicycle frame at its default
    pose), built once per worker (~2 s): a Cell only answers queries (``with_part_pose`` makes
    a new one), so the modules that need it can share it."""
    return build_cell(load_robot("kr16_2"), bicycle_frame())


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20180618)


@pytest.fixture(scope="session")
def quick_demo_run(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[Path, DemoResult]]:
    """``run_demo(out, quick=True)``'s folder and result, run once per session however many
    modules and xdist workers use it (minutes under load). Every user, the builder too, gets
    the result back from its pickle (what another worker sees). Read-only: the folder must be
    unchanged when the session ends."""
    from service.virtual.demo import run_demo

    def build(folder: Path) -> None:
        result = run_demo(folder / "demo", quick=True)
        (folder / "result.pickle").write_bytes(pickle.dumps(result))

    folder = once_per_session(tmp_path_factory, "quick-demo", build)
    result = pickle.loads((folder / "result.pickle").read_bytes())
    before = snapshot(folder / "demo")
    yield folder / "demo", result
    assert snapshot(folder / "demo") == before, "a test wrote into the shared quick demo folder"
