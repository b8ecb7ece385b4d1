"""End-to-end on 127.0.0.1: generated client against uvicorn + worker; SIGKILL recovery."""

from __future__ import annotations

import importlib
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import httpx
import pytest

from service.store import open_store

REPO = Path(__file__).resolve().parents[2]


def _generate_client(dest: Path) -> Any:
    pkg = dest / "thermoplan_e2e_client"
    env = {**os.environ, "PATH": f"{Path(sys.executable).parent}:{os.environ.get('PATH', '')}"}
    subprocess.run(
        [
            Path(sys.executable).parent / "openapi-python-client",
            "generate",
            "--path",
            str(REPO / "openapi.json"),
            "--meta",
            "none",
            "--output-path",
            str(pkg),
        ],
        check=True,
        capture_output=True,
        timeout=120,
        env=env,
    )
    sys.path.insert(0, str(dest))
    try:
        return importlib.import_module("thermoplan_e2e_client")
    finally:
        sys.path.remove(str(dest))


@pytest.mark.slow
def test_generated_client_drives_a_job(tmp_path: Path, live_stack: Any, wait: Any) -> None:
    client_pkg = _generate_client(tmp_path / "gen")
    models = importlib.import_module("thermoplan_e2e_client.models")
    stack = live_stack()
    stack.start_server()
    stack.start_worker("e2e-worker")
    client = client_pkg.Client(base_url=stack.base, timeout=httpx.Timeout(10.0))
    body = models.PartCheckJobRequest(
        kind="part_check",
        part=models.DemoPartRef(demo=models.DemoPartRefDemo.PLATE),
        options=models.PartCheckOptionsModel(sample_points=5, seed=1),
    )
    created = importlib.import_module("thermoplan_e2e_client.api.jobs.create_job").sync_detailed(
        client=client, body=body, idempotency_key="e2e-1"
    )
    assert created.status_code == 202
    job_id = created.parsed.id
    get_job = importlib.import_module("thermoplan_e2e_client.api.jobs.get_job")
    done = wait(
        lambda: (j := get_job.sync(job_id, client=client)) is not None and j.done and j,
        60,
        "the job to finish",
    )
    assert done.state == models.JobState.SUCCEEDED
    # Job.result is a discriminated union: the generated client parses the kind's own model
    assert isinstance(done.result, models.PartCheckResultModel)
    assert abs(done.result.area_m2 - 0.123) < 1e-9 and done.result.n_faces > 0
    assert isinstance(done.request, models.PartCheckJobRequest)
    listing = importlib.import_module("thermoplan_e2e_client.api.artifacts.list_artifacts").sync(
        job_id, client=client
    )
    assert {a.name for a in listing.artifacts} == {"part.ply", "points.csv", "result.json"}
    list_jobs = importlib.import_module("thermoplan_e2e_client.api.jobs.list_jobs")
    page = list_jobs.sync(client=client, page_size=10)
    assert [j.id for j in page.jobs] == [job_id]
    missing = get_job.sync_detailed("nope", client=client)
    assert missing.status_code == 404


@pytest.mark.slow
@pytest.mark.parametrize("backend", ["sqlite", "postgres"])
def test_sigkill_worker_and_server_loses_nothing_and_completes_once(
    backend: str, live_stack: Any, wait: Any, request: pytest.FixtureRequest
) -> None:
    env: dict[str, str] = {}
    if backend == "postgres":
        env["THERMOPLAN_DATABASE_URL"] = request.getfixturevalue("postgres_url")
    stack = live_stack(env)
    stack.start_server()
    worker_a = stack.start_worker("worker-a")
    http = httpx.Client(base_url=stack.base, timeout=10.0)
    slow = http.post(
        "/v1/jobs", json={"kind": "diagnostic", "options": {"duration_s": 4.0, "steps": 8}}
    ).json()["id"]
    quick = [http.post("/v1/jobs", json={"kind": "diagnostic"}).json()["id"] for _ in range(3)]

    def slow_running() -> bool:
        j = http.get(f"/v1/jobs/{slow}").json()
        return j["state"] == "running" and j["progress"]["fraction"] > 0

    wait(slow_running, 60, "the slow job to start on worker A")
    stack.kill(worker_a)  # mid-job, no chance to clean up
    assert stack.server is not None
    stack.kill(stack.server)
    http.close()
    stack.start_server()  # same data dir, same port
    http = httpx.Client(base_url=stack.base, timeout=10.0)
    late = http.post("/v1/jobs", json={"kind": "diagnostic"}).json()["id"]
    stack.start_worker("worker-b")
    all_ids = [slow, *quick, late]

    def all_done() -> bool:
        return all(http.get(f"/v1/jobs/{i}").json()["done"] for i in all_ids)

    wait(all_done, 90, "every job to finish after the restart")
    jobs = {i: http.get(f"/v1/jobs/{i}").json() for i in all_ids}
    http.close()
    assert {j["state"] for j in jobs.values()} == {"succeeded"}
    assert jobs[slow]["attempt"] == 2 and jobs[slow]["result"]["worker_id"] == "worker-b"
    assert jobs[slow]["result"]["attempt"] == 2
    sqlite_url = f"sqlite:///{stack.data_dir / 'thermoplan.sqlite3'}"
    store = open_store(env.get("THERMOPLAN_DATABASE_URL") or sqlite_url)
    try:
        assert store.count_jobs_by_state() == {"succeeded": len(all_ids)}  # nothing lost or extra
        for i in all_ids:
            finals = [
                e for e in store.job_events(i) if e[0] in ("succeeded", "failed", "cancelled")
            ]
            assert len(finals) == 1, (i, store.job_events(i))  # completed exactly once
        events = store.job_events(slow)
        # The sweeper requeues the dead lease unless worker B claimed the expired job first.
        assert [e for e in events if e[0] == "requeued"] in ([], [("requeued", 1, "worker-a")])
        assert [(e, a, w) for e, a, w in events if e != "requeued"] == [
            ("claimed", 1, "worker-a"),
            ("claimed", 2, "worker-b"),
            ("succeeded", 2, "worker-b"),
        ]
        # The dead attempt's half-written artifacts are never listed.
        assert [a.path.split("/")[2] for a in store.artifacts(slow)] == ["2", "2"]
    finally:
        store.close()
