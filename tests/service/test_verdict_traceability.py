"""Traceability over REST: serial number, order, station and operator on a job; list by serial
and by order; the contract version a result states is the committed contract's."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from api_schemas.traceability import CONTRACT_VERSION

REPO = Path(__file__).resolve().parents[2]


def _ids(client: Any, **params: str) -> list[str]:
    r = client.get("/v1/jobs", params=params)
    assert r.status_code == 200, r.text
    return [j["id"] for j in r.json()["jobs"]]


def test_jobs_carry_and_are_listed_by_serial_and_order(client: Any) -> None:
    made = {}
    for serial, order in (("SN-1", "PO-7"), ("SN-2", "PO-7"), ("SN-1", "PO-8")):
        body = {"kind": "diagnostic", "serial_number": serial, "order_id": order,
                "station": "cell 3", "operator": "A. Smith"}  # fmt: skip
        r = client.post("/v1/jobs", json=body)
        assert r.status_code == 202, r.text
        job = r.json()
        assert job["request"]["serial_number"] == serial and job["request"]["station"] == "cell 3"
        made[(serial, order)] = job["id"]
    client.post("/v1/jobs", json={"kind": "diagnostic"})  # no identifiers: in neither list
    assert _ids(client, serial_number="SN-1") == [made["SN-1", "PO-8"], made["SN-1", "PO-7"]]
    assert _ids(client, order_id="PO-7") == [made["SN-2", "PO-7"], made["SN-1", "PO-7"]]
    assert _ids(client, serial_number="SN-1", order_id="PO-7") == [made["SN-1", "PO-7"]]
    assert _ids(client, serial_number="SN-9") == []
    # a quote in a serial is a value, not SQL
    assert _ids(client, serial_number="x' OR '1'='1") == []


def test_identifiers_are_checked(client: Any) -> None:
    r = client.post("/v1/jobs", json={"kind": "diagnostic", "serial_number": "bad\nserial"})
    assert r.status_code == 422 and "serial_number" in json.dumps(r.json()["errors"])
    r = client.get("/v1/jobs", params={"order_id": "x" * 200})
    assert r.status_code == 422


def test_the_contract_version_is_the_committed_contracts() -> None:
    spec = json.loads((REPO / "openapi.json").read_text())
    assert spec["info"]["version"] == CONTRACT_VERSION


def test_a_measured_inspection_is_accepted_with_its_criteria_and_defaults(client: Any) -> None:
    body = {"kind": "measured_inspection", "serial_number": "SN-7", "quick": True,
            "criteria": {"regions": {"down_tube": {"min_wall_m": 0.0018}}}}  # fmt: skip
    r = client.post("/v1/jobs", json=body)
    assert r.status_code == 202, r.text
    req = r.json()["request"]
    assert req["part"] == "bicycle-frame" and req["twin_defect"] is True
    assert req["criteria"]["part"]["max_defect_area_m2"] == 2.5e-5  # the stated default
    assert req["criteria"]["regions"]["down_tube"]["min_wall_m"] == 0.0018
    bad = {"kind": "measured_inspection", "criteria": {"part": {"min_coverage": 2}}}
    assert client.post("/v1/jobs", json=bad).status_code == 422
    # the twin records in its own cell: a named cell is refused, not silently ignored
    r = client.post("/v1/jobs", json={**body, "cell_id": "c" * 32})
    assert r.status_code == 422 and "cell_id" in r.text, r.text
    # a boolean where a number is declared (pydantic's lax mode would read it as 0)
    r = client.post("/v1/jobs", json={**body, "seed": False})
    assert r.status_code == 422 and "seed" in r.json()["detail"], r.text


def test_the_input_hashes_name_the_inspection_not_the_serial() -> None:
    from hashlib import sha256

    from api_schemas.kinds.measured_inspection import MeasuredInspectionJobRequest
    from planning.parts import plate
    from service.jobs.kinds.measured_inspection import input_hashes

    part = plate()
    a = MeasuredInspectionJobRequest(kind="measured_inspection", serial_number="A", quick=True)
    b = MeasuredInspectionJobRequest(kind="measured_inspection", serial_number="B", quick=True)
    c = MeasuredInspectionJobRequest(kind="measured_inspection", quick=False)
    assert input_hashes(a, part) == input_hashes(b, part)
    assert input_hashes(a, part)["request"] != input_hashes(c, part)["request"]
    geometry = part.mesh.vertices.astype("<f8").tobytes() + part.mesh.faces.astype("<i8").tobytes()
    assert input_hashes(a, part)["part"] == sha256(geometry).hexdigest()


def test_a_measured_inspection_takes_a_stored_part_by_its_id(client: Any) -> None:
    import trimesh

    stl = bytes(trimesh.creation.box(extents=(0.2, 0.1, 0.05)).export(file_type="stl"))
    r = client.post("/v1/parts", files={"file": ("box.stl", stl, "application/octet-stream")},
                    data={"units": "m"})  # fmt: skip
    assert r.status_code in (200, 201), r.text
    part_id = r.json()["id"]
    body = {"kind": "measured_inspection", "part": {"part_id": part_id}, "nominal_wall_m": 0.003}
    r = client.post("/v1/jobs", json=body)
    assert r.status_code == 202, r.text
    req = r.json()["request"]
    assert req["part"] == {"part_id": part_id}
    assert req["twin_defect"] is False and req["femu"] is False  # the frame's steps only
    before = len(client.get("/v1/jobs").json()["jobs"])
    refused = [
        {**body, "part": {"part_id": "f" * 64}},  # no such part: 422, nothing stored
        {**body, "nominal_wall_m": None},  # an uploaded mesh states no wall
        {**body, "twin_defect": True},  # the demo delamination is the frame's
        {"kind": "measured_inspection", "nominal_wall_m": 0.003},  # the frame states its own
    ]
    for bad in refused:
        r = client.post("/v1/jobs", json=bad)
        assert r.status_code == 422, (bad, r.text)
    assert "part_id" in json.dumps(client.post("/v1/jobs", json=refused[0]).json()["errors"])
    assert len(client.get("/v1/jobs").json()["jobs"]) == before
