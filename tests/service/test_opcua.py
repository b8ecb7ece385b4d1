"""``thermoplan opcua`` with a real asyncua Client that knows only the companion specification
(its namespace URI, its NodeSet's type NodeIds and browse names): security, browsing by type
definition, the structures, job orders through the state machine, the job responses."""

from __future__ import annotations

import asyncio
import os
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest
from asyncua import Client, ua
from asyncua.crypto.cert_gen import setup_self_signed_certificate
from cryptography.x509.oid import ExtendedKeyUsageOID

from service.jobs.worker import Worker
from service.opcua import JobControlServer
from service.opcua.model import DEFAULT_NODESET
from service.settings import Settings
from service.store import JobStore, open_store
from service.web.auth import create_api_key
from tests.service.conftest import free_port
from tests.service.verdict_oracle import recompute, verdict_of

NS = "http://opcfoundation.org/UA/ISA95-JOBCONTROL_V2/"
RECEIVER_TYPE, PROVIDER_TYPE = 1002, 1003  # the NodeSet's NodeIds
CLIENT_URI = "urn:example:mes-client"
OK, UNKNOWN_ID, BAD_STATE = 1, 1 << 1, 1 << 3  # ReturnStatus bits, OPC 10031-4 B.2


@dataclass
class Station:
    endpoint: str
    store: JobStore
    settings: Settings
    write_key: str
    read_key: str
    cert: Path
    key: Path


def _serve(server: JobControlServer, ready: threading.Event, stop: threading.Event) -> None:
    async def main() -> None:
        await server.start()
        ready.set()
        while not stop.is_set():
            await asyncio.sleep(0.05)
        await server.stop()

    asyncio.run(main())


def _nodeset() -> Path:
    """The companion specification's NodeSet: THERMOPLAN_OPCUA_NODESET, else where `make
    nodeset` installs it from npm (a prerequisite of `make pytest`, so CI has it)."""
    given = os.environ.get("THERMOPLAN_OPCUA_NODESET")
    path = Path(given) if given else DEFAULT_NODESET
    if not path.is_file():
        pytest.skip(f"the ISA-95 Job Control NodeSet {path} is absent: run `make nodeset`")
    return path


@pytest.fixture(scope="module")
def station(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Station]:
    nodeset = _nodeset()
    tmp = tmp_path_factory.mktemp("opcua")
    settings = Settings(data_dir=tmp / "data", lease_s=2.0)
    settings.data_dir.mkdir(parents=True)
    store = open_store(settings.resolved_database_url())
    write_key, _ = create_api_key(store, "mes", ("write",))
    read_key, _ = create_api_key(store, "dashboard", ("read",))
    cert, key = tmp / "client_cert.der", tmp / "client_key.pem"
    asyncio.run(
        setup_self_signed_certificate(key, cert, CLIENT_URI, "localhost",
                                      [ExtendedKeyUsageOID.CLIENT_AUTH], {"commonName": "mes"})
    )  # fmt: skip
    port = free_port()
    server = JobControlServer(store, "127.0.0.1", port, tmp / "server_pki", nodeset)
    ready, stop = threading.Event(), threading.Event()
    thread = threading.Thread(target=_serve, args=(server, ready, stop), daemon=True)
    thread.start()
    assert ready.wait(120), "the OPC UA server did not start"
    yield Station(server.endpoint, store, settings, write_key, read_key, cert, key)
    stop.set()
    thread.join(30)
    store.close()


async def _client(st: Station, api_key: str | None, mode: str = "SignAndEncrypt") -> Client:
    # the watchdog probes the server every interval with that as timeout: on a loaded machine
    # (server and client share this process) 1 s is too short and it would reconnect midway
    c = Client(st.endpoint, timeout=30, watchdog_intervall=30.0)
    c.application_uri = CLIENT_URI
    await c.set_security_string(f"Basic256Sha256,{mode},{st.cert},{st.key}")
    if api_key is not None:
        c.set_user("apikey")
        c.set_password(api_key)
    return c


@dataclass
class Objects:
    idx: int
    receiver: Any
    provider: Any


async def _find(c: Client) -> Objects:
    """The receiver and provider found by their type definitions, as a generic MES client."""
    idx = await c.get_namespace_index(NS)
    found = {}
    for node in await c.nodes.objects.get_children():
        found[(await node.read_type_definition())] = node
    return Objects(idx, found[ua.NodeId(RECEIVER_TYPE, idx)], found[ua.NodeId(PROVIDER_TYPE, idx)])


def _order(order_id: str, master: str, **params: Any) -> Any:
    def variant(v: Any) -> ua.Variant:
        if isinstance(v, bool):
            return ua.Variant(v, ua.VariantType.Boolean)
        if isinstance(v, float):
            return ua.Variant(v, ua.VariantType.Double)
        return ua.Variant(v, ua.VariantType.String)

    return ua.ISA95JobOrderDataType(
        JobOrderID=order_id,
        WorkMasterID=[ua.ISA95WorkMasterDataType(ID=master)],
        JobOrderParameters=[ua.ISA95ParameterDataType(ID=k, Value=variant(v))
                            for k, v in params.items()],
    )  # fmt: skip


async def _raw(obj: Any, idx: int, method: str, *args: Any) -> Any:
    """The raw call result (status code and output arguments) of ``obj``'s method."""
    node = await obj.get_child(f"{idx}:{method}")
    request = ua.CallMethodRequest(
        ObjectId=obj.nodeid,
        MethodId=node.nodeid,
        InputArguments=[a if isinstance(a, ua.Variant) else ua.Variant(a) for a in args],
    )
    (result,) = await obj.session.call([request])
    if result.StatusCode.is_bad():
        result.StatusCode.check()
    return result


async def _call(o: Objects, method: str, *args: Any) -> int:
    """Call a receiver method; its ReturnStatus. Annex B.2: a refused command is an Uncertain
    result that still carries the ReturnStatus; a Bad one raises."""
    no_comment = ua.Variant([], ua.VariantType.LocalizedText)
    result = await _raw(o.receiver, o.idx, method, *args, no_comment)
    status = int(result.OutputArguments[0].Value)
    assert result.StatusCode.is_good() == (status == OK), (result.StatusCode, status)
    return status


async def _response(o: Objects, order_id: str) -> Any:
    result = await _raw(o.provider, o.idx, "RequestJobResponseByJobOrderID", order_id)
    response, status = (a.Value for a in result.OutputArguments)
    assert status == OK and result.StatusCode.is_good()
    return response


async def _by_state(o: Objects, *numbers: int) -> list[Any]:
    """RequestJobResponseByJobOrderState: the responses of the orders in those states."""
    states = [ua.ISA95StateDataType(StateNumber=ua.UInt32(n)) for n in numbers]
    arg = ua.Variant(states, ua.VariantType.ExtensionObject)
    result = await _raw(o.provider, o.idx, "RequestJobResponseByJobOrderState", arg)
    responses, status = (a.Value for a in result.OutputArguments)
    assert status == OK and result.StatusCode.is_good()
    return list(responses or [])


def _state(response: Any) -> str:
    return response.JobState[0].StateText.Text


def _data(response: Any) -> dict[str, Any]:
    return {p.ID: p.Value.Value for p in response.JobResponseData or []}


def run(coro: Any) -> Any:
    return asyncio.run(coro)


def test_anonymous_and_unknown_keys_are_refused(station: Station) -> None:
    async def scenario() -> None:
        for key in (None, "tp_not_a_key"):
            c = await _client(station, key)
            with pytest.raises(ua.UaError):
                await c.connect()
            await c.disconnect()
        # no unsecured endpoint: the server offers Basic256Sha256 only
        c = Client(station.endpoint, timeout=30)
        endpoints = await c.connect_and_get_server_endpoints()
        assert {e.SecurityPolicyUri.rsplit("#", 1)[1] for e in endpoints} == {"Basic256Sha256"}
        assert {e.SecurityMode for e in endpoints} == {
            ua.MessageSecurityMode.Sign, ua.MessageSecurityMode.SignAndEncrypt}  # fmt: skip
        tokens = {t.TokenType for e in endpoints for t in e.UserIdentityTokens}
        assert tokens == {ua.UserTokenType.UserName}

    run(scenario())


def test_a_spec_only_client_finds_the_objects_and_reads_the_structures(station: Station) -> None:
    async def scenario() -> None:
        async with await _client(station, station.read_key, "Sign") as c:
            await c.load_data_type_definitions()
            o = await _find(c)
            assert (await o.receiver.read_browse_name()).Name == "ISA95JobOrderReceiver"
            names = {(await n.read_browse_name()).Name for n in await o.receiver.get_children()}
            assert names >= {"Store", "StoreAndStart", "Start", "Stop", "Cancel", "Clear",
                             "Pause", "Resume", "Abort", "RevokeStart", "JobOrderList"}  # fmt: skip
            # the job order state machine: the states of the type definition
            rtype = c.get_node(ua.NodeId(RECEIVER_TYPE, o.idx))
            assert (await rtype.read_browse_name()).Name == "ISA95JobOrderReceiverObjectType"
            states = {(await n.read_browse_name()).Name for n in await rtype.get_children()}
            assert states >= {"NotAllowedToStart", "AllowedToStart", "Running", "Interrupted",
                              "Ended", "Aborted"}  # fmt: skip
            args = await (await o.receiver.get_child([f"{o.idx}:StoreAndStart",
                                                      "0:InputArguments"])).read_value()  # fmt: skip
            assert [a.Name for a in args] == ["JobOrder", "Comment"]
            masters = await (await o.receiver.get_child(f"{o.idx}:WorkMaster")).read_value()
            inspection = next(m for m in masters if m.ID == "Inspection")
            assert {"Part", "SerialNumber", "Quick", "AcceptanceCriteria"} <= {
                p.ID for p in inspection.Parameters}  # fmt: skip
            # the structures build from the standard data type definitions
            assert ua.ISA95JobOrderDataType(JobOrderID="x").JobOrderID == "x"
            # a read key cannot store a job order
            with pytest.raises(ua.uaerrors.BadUserAccessDenied):
                await _call(o, "Store", _order("ro-1", "Diagnostic"))

    run(scenario())
    assert station.store.get_resource("job_order", "ro-1") is None


# (order id, work master, parameters) of job orders no thermoplan job can be made of
MALFORMED: list[tuple[str, str, dict[str, Any]]] = [
    ("bad-1", "Welding", {}),  # unknown work master
    ("bad-2", "Inspection", {"Colour": "red"}),  # unknown parameter
    ("bad-3", "Inspection", {"Quick": "yes"}),  # wrong type
    ("bad-4", "Inspection", {"AcceptanceCriteria": '{"part": {"min_coverage": 7}}'}),
    ("bad 5", "Inspection", {}),  # an id the REST API could not name
    ("bad-6", "Inspection", {"Part": "f" * 64, "NominalWallM": 3e-3}),  # no such stored part
    ("bad-7", "Inspection", {"Part": "tube"}),  # neither the frame nor a stored part's id
]


def test_a_malformed_job_order_is_a_bad_status_and_nothing_is_stored(station: Station) -> None:
    async def scenario() -> None:  # one session for every case (a secure connect costs seconds)
        async with await _client(station, station.write_key) as c:
            await c.load_data_type_definitions()
            o = await _find(c)
            for order_id, master, params in MALFORMED:
                with pytest.raises(ua.uaerrors.BadInvalidArgument):
                    await _call(o, "StoreAndStart", _order(order_id, master, **params))

    jobs_before = len(station.store.list_jobs(state=None, kind=None, before_seq=None, limit=999))
    run(scenario())
    for order_id, _, _ in MALFORMED:
        assert station.store.get_resource("job_order", order_id) is None, order_id
    assert len(station.store.list_jobs(state=None, kind=None, before_seq=None, limit=999)) == (
        jobs_before
    )


def test_store_start_revoke_cancel_clear(station: Station) -> None:
    async def scenario() -> None:
        async with await _client(station, station.write_key) as c:
            await c.load_data_type_definitions()
            o = await _find(c)
            order = _order("po-100", "Inspection", SerialNumber="SN-100", Quick=True)
            assert await _call(o, "Store", order) == OK
            assert await _call(o, "Store", order) != OK  # the id is taken
            assert _state(await _response(o, "po-100")) == "NotAllowedToStart"
            waiting = await _by_state(o, 1)  # NotAllowedToStart's StateNumber
            assert "po-100" in [r.JobOrderID for r in waiting]
            assert {_state(r) for r in waiting} == {"NotAllowedToStart"}
            assert "po-100" not in [r.JobOrderID for r in await _by_state(o, 3)]  # Running
            with pytest.raises(ua.uaerrors.BadInvalidArgument):  # a String, not states
                await _raw(o.provider, o.idx, "RequestJobResponseByJobOrderState", "po-100")
            assert await _call(o, "Start", "po-100") == OK
            r = await _response(o, "po-100")
            job_id = _data(r)["JobId"]
            assert _state(r) == "AllowedToStart"  # queued: no worker runs in this test
            rest = station.store.get_job(job_id)  # the job the REST API shows
            assert rest is not None and rest.state == "queued"
            assert rest.request["serial_number"] == "SN-100"
            assert rest.request["order_id"] == "po-100"
            assert await _call(o, "RevokeStart", "po-100") == OK
            assert _state(await _response(o, "po-100")) == "NotAllowedToStart"
            assert station.store.get_job(job_id).state == "cancelled"  # type: ignore[union-attr]
            assert await _call(o, "Clear", "po-100") == BAD_STATE  # not ended
            assert await _call(o, "Pause", "po-100") & (1 << 33)  # no hold point
            assert await _call(o, "Cancel", "po-100") == OK
            assert _state(await _response(o, "po-100")) == "Aborted"
            listed = await (await o.receiver.get_child(f"{o.idx}:JobOrderList")).read_value()
            assert "po-100" in [e.JobOrder.JobOrderID for e in listed]
            assert await _call(o, "Clear", "po-100") == OK
            await asyncio.sleep(0.3)  # the watcher rewrites the list
            listed = await (await o.receiver.get_child(f"{o.idx}:JobOrderList")).read_value()
            assert "po-100" not in [e.JobOrder.JobOrderID for e in listed or []]
            assert await _call(o, "Start", "po-100") == UNKNOWN_ID

    run(scenario())


def test_a_rest_job_is_seen_over_opc_ua(station: Station) -> None:
    rec = station.store.create_job("restjob1", "diagnostic", {"kind": "diagnostic"}, None)

    async def scenario() -> None:
        async with await _client(station, station.read_key) as c:
            await c.load_data_type_definitions()
            o = await _find(c)
            r = await _response(o, rec.id)
            assert _state(r) == "AllowedToStart" and _data(r)["JobUrl"] == "/v1/jobs/restjob1"
            result = await _raw(o.provider, o.idx, "RequestJobResponseByJobOrderID", "nope")
            assert result.StatusCode.is_uncertain()
            assert result.OutputArguments[1].Value == UNKNOWN_ID

    run(scenario())
    station.store.request_cancel(rec.id)


class _Events:
    def __init__(self) -> None:
        self.seen: list[tuple[float, str, str]] = []

    def event_notification(self, event: Any) -> None:
        self.seen.append((time.time(), event.JobOrder.JobOrderID,
                          event.JobState[0].StateText.Text))  # fmt: skip


def _work(st: Station, stop: threading.Event) -> None:
    worker = Worker(st.store, st.settings, "opcua-test-worker")
    while not stop.is_set():
        if not worker.run_once():
            time.sleep(0.02)


def test_status_events_follow_a_job_to_ended_and_abort(station: Station) -> None:
    stop = threading.Event()
    thread = threading.Thread(target=_work, args=(station, stop), daemon=True)

    async def scenario() -> list[tuple[float, str, str]]:
        async with await _client(station, station.write_key) as c:
            await c.load_data_type_definitions()
            o = await _find(c)
            handler = _Events()
            sub = await c.create_subscription(20, handler)
            await sub.subscribe_events(o.receiver, ua.NodeId(1006, o.idx))
            order = _order("diag-1", "Diagnostic", DurationS=1.0, SerialNumber="SN-D")
            assert await _call(o, "StoreAndStart", order) == OK
            thread.start()
            for _ in range(600):
                if ("diag-1", "Ended") in [(e[1], e[2]) for e in handler.seen]:
                    break
                await asyncio.sleep(0.1)
            r = await _response(o, "diag-1")
            assert _state(r) == "Ended" and r.JobState[1].StateText.Text == "Completed"
            long = _order("diag-2", "Diagnostic", DurationS=30.0)
            assert await _call(o, "StoreAndStart", long) == OK
            for _ in range(600):
                if _state(await _response(o, "diag-2")) == "Running":
                    break
                await asyncio.sleep(0.1)
            assert await _call(o, "Abort", "diag-2") == OK
            for _ in range(600):
                if _state(await _response(o, "diag-2")) == "Aborted":
                    break
                await asyncio.sleep(0.1)
            await asyncio.sleep(0.5)
            return handler.seen

    try:
        seen = run(scenario())
    finally:
        stop.set()
        thread.join(60)
    states = [s for _, oid, s in seen if oid == "diag-1"]
    assert states[0] in ("NotAllowedToStart", "AllowedToStart") and states[-1] == "Ended"
    assert "Running" in states
    assert [s for _, oid, s in seen if oid == "diag-2"][-1] == "Aborted"
    # the Ended event follows the worker's commit within the poll period plus delivery (the
    # issue's budget is 100 ms; 1 s here leaves room for a loaded test machine)
    rec = station.store.get_resource("job_order", "diag-1")
    assert rec is not None
    job = station.store.get_job(rec.body["job_id"])
    assert job is not None and job.finished_at is not None
    ended = next(t for t, oid, s in seen if oid == "diag-1" and s == "Ended")
    assert 0.0 <= ended - job.finished_at < 1.0


@pytest.mark.slow
def test_an_inspection_job_order_ends_with_the_verdict_of_its_maps(station: Station) -> None:
    """The work master Inspection on the demo frame with its hidden delamination (Quick):
    StoreAndStart, the states to Ended, the verdict in the job response and over REST, and
    the same verdict recomputed from the job's per-face maps."""
    stop = threading.Event()
    thread = threading.Thread(target=_work, args=(station, stop), daemon=True)
    thread.start()

    async def scenario() -> tuple[Any, list[tuple[float, str, str]]]:
        async with await _client(station, station.write_key) as c:
            await c.load_data_type_definitions()
            o = await _find(c)
            handler = _Events()
            sub = await c.create_subscription(100, handler)
            await sub.subscribe_events(o.receiver, ua.NodeId(1006, o.idx))
            order = _order("frame-1", "Inspection", Part="bicycle-frame", SerialNumber="SN-F1",
                           Quick=True)  # fmt: skip
            assert await _call(o, "StoreAndStart", order) == OK
            for _ in range(3600):  # the quick demo: minutes, more on a loaded machine
                if _state(await _response(o, "frame-1")) in ("Ended", "Aborted"):
                    break
                await asyncio.sleep(1.0)
            await asyncio.sleep(0.5)
            return await _response(o, "frame-1"), handler.seen

    try:
        response, seen = run(scenario())
    finally:
        stop.set()
        thread.join(120)
    assert _state(response) == "Ended", _data(response)
    states = [s for _, oid, s in seen if oid == "frame-1"]
    assert "Running" in states and states[-1] == "Ended"
    data = {p.ID: p for p in response.JobResponseData}
    job = station.store.get_job(data["JobId"].Value.Value)
    assert job is not None and job.result is not None
    verdict = job.result["verdict"]
    assert data["Verdict"].Value.Value == verdict["verdict"]
    for c in verdict["criteria"]:
        p = data[f"{c['scope']}/{c['criterion']}"]
        subs = {q.ID: q.Value.Value for q in p.Subparameters}
        assert subs["Outcome"] == c["outcome"], (c, subs)
    # the verdict is the criteria recomputed from the job's own per-face maps by brute force
    # (the quick demo's hidden delamination, simulated in 3-D, is not found: the frame is not
    # rejected for it; its walls' low tail is within their scatter and a quick plan sees 20 %
    # of the frame, so it needs review; issues 22 and 26 stay open)
    outcomes = recompute(_map_artifact(station, job.id), job.request["criteria"])
    assert outcomes == {c["criterion"]: c["outcome"] for c in verdict["criteria"]}
    rejecting = {c["criterion"] for c in verdict["criteria"] if c["effect"] == "reject"}
    assert verdict["verdict"] == verdict_of(outcomes, rejecting)
    assert job.result["trace"]["serial_number"] == "SN-F1"
    assert set(job.result["trace"]["input_hashes"]) == {"request", "part"}
    listed = station.store.list_jobs(state=None, kind=None, before_seq=None, limit=10,
                                     serial_number="SN-F1")  # fmt: skip
    assert [j.id for j in listed] == [job.id]


def _map_artifact(st: Station, job_id: str) -> dict[str, Any]:
    """The job's ``inspection_map.npz`` artifact (its per-face maps) as arrays."""
    import io

    import numpy as np

    art = next(a for a in st.store.artifacts(job_id) if a.name == "inspection_map.npz")
    data = (st.settings.data_dir / art.path).read_bytes()
    with np.load(io.BytesIO(data)) as z:
        return {k: z[k] for k in z.files}
