"""``Part`` as a stored part's id over OPC UA: a part uploaded with POST /v1/parts, run by an
Inspection job order through a real asyncua client (the station of ``test_opcua``)."""

from __future__ import annotations

import asyncio
import hashlib
import threading
from typing import Any

import pytest
from fastapi.testclient import TestClient

from service.web.app import create_app
from tests.service import test_opcua as t
from tests.service.verdict_oracle import recompute

station = t.station  # the module's own server on its own store (pytest's module scope)
OK = t.OK


def _plate_stl() -> bytes:
    """A 0.3 x 0.2 x 0.003 m plate (the demo plate's mesh) as STL bytes."""
    from planning.parts import demo_part

    return bytes(demo_part("plate").mesh.export(file_type="stl"))


@pytest.mark.slow
def test_an_inspection_job_order_runs_a_part_uploaded_over_rest(station: t.Station) -> None:
    """``Part`` = the id of a part uploaded with POST /v1/parts: the job order runs that part
    (the job's summary over REST names the uploaded file's SHA-256), REST shows the verdict
    the job response carries."""
    data = _plate_stl()
    auth = {"Authorization": f"Bearer {station.write_key}"}
    with TestClient(create_app(station.settings), headers=auth) as rest:
        r = rest.post("/v1/parts", files={"file": ("plate.stl", data, "application/octet-stream")},
                      data={"units": "m"})  # fmt: skip
        assert r.status_code in (200, 201), r.text
        part_id = r.json()["id"]
        n_faces = r.json()["n_faces"]
    assert part_id == hashlib.sha256(data).hexdigest()
    stop = threading.Event()
    thread = threading.Thread(target=t._work, args=(station, stop), daemon=True)
    thread.start()

    async def scenario() -> Any:
        async with await t._client(station, station.write_key) as c:
            await c.load_data_type_definitions()
            o = await t._find(c)
            # the plate's top is half its area, all a quick plan looks at
            order = t._order("plate-1", "Inspection", Part=part_id, NominalWallM=3e-3, Quick=True,
                           SerialNumber="SN-P1", min_coverage=0.4)  # fmt: skip
            assert await t._call(o, "StoreAndStart", order) == OK
            for _ in range(3600):
                if t._state(await t._response(o, "plate-1")) in ("Ended", "Aborted"):
                    break
                await asyncio.sleep(1.0)
            return await t._response(o, "plate-1")

    try:
        response = t.run(scenario())
    finally:
        stop.set()
        thread.join(120)
    assert t._state(response) == "Ended", t._data(response)
    job_id = t._data(response)["JobId"]
    with TestClient(create_app(station.settings), headers=auth) as rest:
        job = rest.get(f"/v1/jobs/{job_id}").json()
        summary = rest.get(f"/v1/jobs/{job_id}/artifacts/summary.json").json()
    assert job["request"]["part"] == {"part_id": part_id}
    assert job["request"]["twin_defect"] is False and job["request"]["femu"] is False
    assert summary["part"]["sha256"] == part_id and summary["part"]["faces"] == n_faces
    verdict = job["result"]["verdict"]
    assert t._data(response)["Verdict"] == verdict["verdict"]
    assert job["result"]["trace"]["serial_number"] == "SN-P1"
    outcomes = recompute(t._map_artifact(station, job_id), job["request"]["criteria"])
    assert outcomes == {c["criterion"]: c["outcome"] for c in verdict["criteria"]}
    # the twin's plate is sound and 3 mm everywhere: its walls read within the limits
    assert outcomes["min_wall_fraction"] == outcomes["max_wall_fraction"] == "pass"
