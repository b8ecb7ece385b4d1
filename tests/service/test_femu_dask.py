"""FE batches on a real dask.distributed cluster: a scheduler and two workers as subprocesses.

The cluster runs from this venv (``dask scheduler`` / ``dask worker``) on free local ports with
no dashboards; the workers exit on their own if the scheduler disappears (``--death-timeout``),
and the fixture terminates (then kills) every process it started.
"""

from __future__ import annotations

import dataclasses
import os
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import cloudpickle
import numpy as np
import pytest

from api_schemas.kinds.femu import FemuJobRequest, FemuSpecModel
from api_schemas.thermal import LaminateModel, SimulationSpecModel
from service.jobs.context import JobContext
from service.jobs.executor import dask_executor
from service.jobs.kinds.femu import run as run_job
from service.settings import Settings
from thermal.femu import ars_minimize
from thermal.femu.material import with_diffusivity
from thermal.femu.objective import CameraNoise, add_camera_noise
from thermal.femu.problem import run_femu
from thermal.io import write_thermogram
from thermal.laminate import Laminate
from thermal.simulate import simulate_spec

pytest.importorskip("distributed")
from distributed import Client

pytestmark = pytest.mark.slow
REPO = Path(__file__).resolve().parents[2]
DASK = Path(sys.executable).parent / "dask"
# Pickle this module's test function by value: the workers cannot import test modules.
cloudpickle.register_pickle_by_value(sys.modules[__name__])


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class Cluster:
    def __init__(self, log_dir: Path) -> None:
        self.address = f"tcp://127.0.0.1:{_free_port()}"
        self.log_dir = log_dir
        self.procs: dict[str, subprocess.Popen[bytes]] = {}
        self.env = {
            **os.environ,
            "PYTHONPATH": str(REPO),
            "DASK_DISTRIBUTED__WORKER__DAEMON": "False",
        }

    def _spawn(self, name: str, *args: str) -> None:
        log = open(self.log_dir / f"{name}.log", "ab")  # a respawned worker appends
        self.procs[name] = subprocess.Popen(
            [str(DASK), *args], cwd=REPO, env=self.env, stdout=log, stderr=subprocess.STDOUT
        )

    def start(self, n_workers: int = 2, timeout_s: float = 90.0) -> None:
        port = self.address.rsplit(":", 1)[1]
        self._spawn(
            "scheduler", "scheduler", "--host", "127.0.0.1", "--port", port, "--no-dashboard"
        )
        for i in range(n_workers):
            self._spawn_worker(f"w{i}")
        self.wait_for_workers(n_workers, timeout_s)

    def _spawn_worker(self, name: str) -> None:
        self._spawn(
            name,
            "worker",
            self.address,
            "--name",
            name,
            "--nthreads",
            "1",
            "--no-nanny",
            "--no-dashboard",
            "--host",
            "127.0.0.1",
            "--death-timeout",
            "60",
        )

    def wait_for_workers(self, n_workers: int, timeout_s: float = 90.0) -> None:
        with Client(self.address, timeout=timeout_s) as client:
            client.wait_for_workers(n_workers, timeout=timeout_s)
            # a killed worker leaves the scheduler's list only after its heartbeat times out
            deadline = time.monotonic() + timeout_s
            while len(client.scheduler_info()["workers"]) != n_workers:
                assert time.monotonic() < deadline, "the scheduler still lists a dead worker"
                time.sleep(0.1)

    def respawn_dead_workers(self) -> None:
        """Each test starts on the full cluster: a worker a test killed is started again."""
        dead = [n for n, p in self.procs.items() if n != "scheduler" and p.poll() is not None]
        for name in dead:
            self._spawn_worker(name)
        if dead:
            self.wait_for_workers(len(self.procs) - 1)

    def kill(self, name: str) -> None:
        self.procs[name].kill()
        self.procs[name].wait(timeout=20)

    def close(self) -> None:
        for proc in reversed(list(self.procs.values())):
            if proc.poll() is None:
                proc.terminate()
        for proc in self.procs.values():
            try:
                proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait(timeout=20)


@pytest.fixture(scope="module")
def _module_cluster(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Cluster]:
    # one scheduler and its workers for the module: a start-up costs 20-50 s under load
    c = Cluster(tmp_path_factory.mktemp("dask"))
    try:
        c.start()
        yield c
    finally:
        c.close()


@pytest.fixture
def cluster(_module_cluster: Cluster) -> Cluster:
    _module_cluster.respawn_dead_workers()
    return _module_cluster


def _material_spec(tmp_path: Path) -> tuple[FemuSpecModel, object]:
    sim = SimulationSpecModel(laminate=LaminateModel(preset="paper_cfrp", thickness_m=2.64e-3))
    tg = simulate_spec(sim, laminate=with_diffusivity(Laminate.from_schema(sim.laminate), 4.2e-7))
    measured = add_camera_noise(tg, CameraNoise(pixels=4, seed=2))
    write_thermogram(measured, tmp_path / "m.npz")
    spec = FemuSpecModel.model_validate(
        {
            **sim.model_dump(mode="json"),
            "mode": "material",
            "parameters": {"diffusivity_m2s": [2e-7, 8e-7], "h_w_m2k": [2.0, 30.0]},
            "budget": 24,
        }
    )
    return spec, measured


def _history(result) -> list[tuple[dict[str, float], float]]:  # type: ignore[no-untyped-def]
    return [(h.inputs, h.objective) for h in result.history]


def test_femu_on_dask_equals_the_local_pool(cluster: Cluster, tmp_path: Path) -> None:
    spec, measured = _material_spec(tmp_path)
    with ProcessPoolExecutor(2) as pool:
        local = run_femu(spec, measured, pool)  # type: ignore[arg-type]
    dask = dask_executor(cluster.address)
    try:
        remote = run_femu(spec, measured, dask)  # type: ignore[arg-type]
        with Client(cluster.address) as client:
            assert len(client.scheduler_info()["workers"]) == 2
    finally:
        dask.shutdown()
    assert _history(remote) == _history(local)
    assert remote.optimum == local.optimum and remote.fe_batches == local.fe_batches
    # The service path: THERMOPLAN_DASK_ADDRESS -> Settings.dask_address -> ctx.executor.
    spec_design = FemuSpecModel.model_validate(
        {
            "laminate": {"preset": "paper_cfrp"},
            "mode": "design",
            "parameters": {"pulse_s": [2, 20], "cooling_s": [3, 30]},
            "target_thickness_m": 2.05e-3,
            "budget": 12,
        }
    )
    settings = Settings(data_dir=tmp_path / "data", dask_address=cluster.address)
    ctx = JobContext("j", 1, "w", None, settings)  # type: ignore[arg-type]
    ctx.add_artifact = lambda *a: None  # type: ignore[assignment, method-assign]
    try:
        on_dask = run_job(FemuJobRequest(kind="femu", spec=spec_design), ctx)
    finally:
        ctx.close()
    here = run_femu(spec_design)
    assert _history(on_dask) == _history(here)


@dataclasses.dataclass(frozen=True)
class SlowSphere:
    """A deterministic FE stand-in that takes long enough to be killed mid-batch."""

    seconds: float = 0.4

    def __call__(self, x: np.ndarray) -> float:
        time.sleep(self.seconds)
        return float(np.sum((x - np.array([0.3, -0.2])) ** 2))


def test_a_worker_killed_mid_batch_changes_nothing(cluster: Cluster) -> None:
    bounds = [[-1.0, 1.0], [-1.0, 1.0]]
    reference = ars_minimize(SlowSphere(0.0), bounds, budget=14, seed=4)
    dask = dask_executor(cluster.address)
    seen: dict[str, object] = {}

    def kill_when_busy() -> None:
        client = dask._client  # type: ignore[attr-defined]
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            busy = {w: tasks for w, tasks in client.processing().items() if tasks}
            if len(busy) == 2:  # both workers hold tasks of the first batch
                seen["busy"] = busy
                cluster.kill("w1")
                return
            time.sleep(0.02)

    killer = threading.Thread(target=kill_when_busy)
    killer.start()
    try:
        result = ars_minimize(SlowSphere(0.4), bounds, budget=14, seed=4, executor=dask)
        killer.join(timeout=60)
        with Client(cluster.address) as client:
            workers = client.scheduler_info()["workers"]
    finally:
        dask.shutdown()
    assert "busy" in seen, "the kill did not happen during a batch"
    assert cluster.procs["w1"].poll() is not None and len(workers) == 1
    assert [(r.x.tolist(), r.objective) for r in result.runs] == [
        (r.x.tolist(), r.objective) for r in reference.runs
    ]
    assert np.array_equal(result.x, reference.x)
