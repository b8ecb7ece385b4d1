"""``thermoplan opcua``: an OPC UA server speaking ISA-95 Job Control on the service's store.

The job order receiver's methods act on job orders (``service.opcua.receiver``) and wake a
watcher that otherwise polls the store every ``POLL_S`` (a worker's commit in another process
gives no signal on SQLite) and, on every state change of a job order (whoever caused it: a
method, a worker, a REST cancel), rewrites ``JobOrderList`` and ``JobOrderResponseList`` and
emits an ``ISA95JobOrderStatusEventType`` event from the receiver.

Method answers follow OPC 10031-4 Annex B.2: a refused command is an Uncertain call result
with its ReturnStatus bits; a job order that cannot be read as a thermoplan job (unknown work
master, unknown parameter, wrong type, invalid criteria) is BadInvalidArgument and nothing is
stored; a command without write scope is BadUserAccessDenied.
"""

from __future__ import annotations

import asyncio
import logging
import re
from collections.abc import Awaitable, Callable
from pathlib import Path
from typing import Any

from asyncua import Server, ua
from asyncua.server import EventGenerator

from api_schemas.kinds._base import JOB_ID_PATTERN, JobRequestBase
from service.opcua import receiver as book
from service.opcua.model import STATE_NUMBERS, WRITE_METHODS, Model, ReturnStatus, build_model
from service.opcua.model import code as _code
from service.opcua.responses import (
    job_order,
    job_response,
    order_and_state,
    parameter,
    state_of_job,
)
from service.opcua.security import (
    ApiKeyRuleset,
    ApiKeyUserManager,
    TrustedCertificates,
    current_user,
    has_scope,
    server_certificate,
)
from service.opcua.structures import (
    ISA95JobOrderAndStateDataType,
    ISA95JobResponseDataType,
    ISA95WorkMasterDataType,
    structure,
)
from service.store import JobStore

__all__ = ["APP_URI", "POLL_S", "JobControlServer", "work_masters"]

APP_URI = "urn:thermoplan:opcua"
# 25 ms: a state change is seen 12 ms after its commit on average, leaving the rest of the
# issue's 100 ms to the event's delivery; a poll reads only the jobs of the started orders.
POLL_S = 0.025
FULL_EVERY = 80  # polls between full re-reads of the order list (2 s)
_FINAL = frozenset({"Ended", "Aborted"})
_log = logging.getLogger(__name__)
_ID = re.compile(JOB_ID_PATTERN)
# what a method callback answers asyncua: its output arguments, or a status code (Bad...), or
# both (Uncertain with the ReturnStatus bits)
MethodResult = list[ua.Variant] | ua.StatusCode | ua.CallMethodResult
# (JobOrderList entry, JobOrderResponseList entry) of one order
Entries = tuple[ISA95JobOrderAndStateDataType, ISA95JobResponseDataType]


def _status(bits: int) -> MethodResult:
    out = [ua.Variant(bits, ua.VariantType.UInt64)]
    if bits == ReturnStatus.NO_ERROR:
        return out
    return ua.CallMethodResult(StatusCode=_code(ua.StatusCodes.Uncertain),
                               OutputArguments=out)  # fmt: skip


def _order_parts(order: object) -> tuple[str, str, list[dict[str, Any]], JobRequestBase]:
    """(id, work master, parameters, thermoplan request) of an ISA95JobOrderDataType."""
    if not isinstance(order, structure("ISA95JobOrderDataType")):
        raise book.JobOrderError("JobOrder: not an ISA95JobOrderDataType")
    oid = order.JobOrderID or ""
    if not _ID.match(oid):
        raise book.JobOrderError(f"JobOrderID {oid!r}: 1-64 of A-Z a-z 0-9 _ -")
    masters = order.WorkMasterID or []
    if len(masters) != 1:
        raise book.JobOrderError("WorkMasterID: exactly one work master (e.g. 'Inspection')")
    params = [{"id": p.ID, "value": p.Value.Value} for p in order.JobOrderParameters or []]
    values = {p["id"]: p["value"] for p in params}
    if len(values) != len(params):
        raise book.JobOrderError("JobOrderParameters: an ID is given twice")
    master = masters[0].ID or ""
    return oid, master, params, book.request_of(oid, master, values)


class JobControlServer:
    """The server on ``store``; ``start``/``stop`` around a running event loop."""

    def __init__(self, store: JobStore, host: str, port: int, cert_dir: Path, nodeset: Path,
                 trusted_certs: Path | None = None, poll_s: float = POLL_S) -> None:  # fmt: skip
        self.store, self.host, self.port, self.nodeset = store, host, port, nodeset
        self.cert_dir, self.trusted_certs, self.poll_s = cert_dir, trusted_certs, poll_s
        self.server = Server(user_manager=ApiKeyUserManager(store))
        self.model: Model | None = None
        self._views: dict[str, book.OrderView] = {}
        self._wake = asyncio.Event()
        self._touched: set[str] = set()  # orders a method changed since the last poll
        self._cache: dict[str, Entries] = {}  # order id -> its two list entries
        self._watcher: asyncio.Task[None] | None = None
        self._events: EventGenerator | None = None

    @property
    def endpoint(self) -> str:
        return f"opc.tcp://{self.host}:{self.port}"

    async def start(self) -> None:
        s = self.server
        await s.init()
        s.set_endpoint(self.endpoint)
        s.set_server_name("thermoplan ISA-95 Job Control")
        await s.set_application_uri(APP_URI)
        s.set_security_policy(
            [ua.SecurityPolicyType.Basic256Sha256_Sign,
             ua.SecurityPolicyType.Basic256Sha256_SignAndEncrypt],
            permission_ruleset=ApiKeyRuleset(),  # type: ignore[arg-type]
        )  # fmt: skip
        s.set_identity_tokens([ua.UserNameIdentityToken])  # no anonymous token is offered
        cert, key = await server_certificate(self.cert_dir, APP_URI)
        await s.load_certificate(str(cert))
        await s.load_private_key(str(key))
        if self.trusted_certs is not None:
            s.set_certificate_validator(TrustedCertificates(self.trusted_certs))
        self.model = await build_model(s, self.nodeset)
        self._link(self.model)
        await self.model.work_master.write_value(
            ua.Variant(work_masters(), ua.VariantType.ExtensionObject)
        )
        # the receiver emits the status events (made an event source of the Server object too)
        self._events = await s.get_event_generator(self.model.status_event_type,
                                                   self.model.receiver.nodeid)  # fmt: skip
        for name in ("JobOrder", "JobState", "JobResponse"):  # structures: no default to type
            self._events.event.add_property(name, None, ua.VariantType.ExtensionObject)
        await self._refresh(emit=False)
        await s.start()
        self._watcher = asyncio.create_task(self._watch())

    async def stop(self) -> None:
        if self._watcher is not None:
            self._watcher.cancel()
        await self.server.stop()

    # ----------------------------------------------------------------- methods
    def _link(self, m: Model) -> None:
        for name, node in m.methods.items():
            self.server.link_method(node, self._method(name))
        self.server.link_method(m.request_by_id, self._guard(False, self._by_id))
        self.server.link_method(m.request_by_state, self._guard(False, self._by_state))

    def _guard(
        self, write: bool, fn: Callable[..., Awaitable[MethodResult]]
    ) -> Callable[..., Awaitable[MethodResult]]:
        """``fn`` (called with the arguments' values) as a method callback of asyncua."""

        async def call(parent: ua.NodeId, *args: ua.Variant) -> MethodResult:
            if not has_scope(current_user.get(), "write" if write else "read"):
                return _code(ua.StatusCodes.BadUserAccessDenied)
            try:
                result = await fn(*[a.Value for a in args])
            except book.JobOrderError as exc:
                _log.info("job order refused: %s", exc)
                return _code(ua.StatusCodes.BadInvalidArgument)
            return result

        return call

    def _method(self, name: str) -> Callable[..., Awaitable[MethodResult]]:
        # first: the JobOrder (Store, StoreAndStart, Update) or the JobOrderID; comment unused
        async def run(first: object, comment: object = None) -> MethodResult:
            if name in ("Store", "StoreAndStart"):
                oid, master, params, request = _order_parts(first)
                bits = await asyncio.to_thread(book.store_order, self.store, oid, master,
                                               params, request, name == "StoreAndStart")  # fmt: skip
            elif name == "Update":
                oid, _, params, request = _order_parts(first)
                bits = await asyncio.to_thread(book.update_order, self.store, oid, params,
                                               request)  # fmt: skip
            else:
                if not isinstance(first, str):
                    raise book.JobOrderError("JobOrderID: a String")
                oid = first
                bits = await asyncio.to_thread(book.command, self.store, name, first)
            self._touched.add(oid)  # the watcher reads it again at once
            self._wake.set()
            return _status(bits)

        return self._guard(name in WRITE_METHODS, run)

    async def _by_id(self, job_order_id: object) -> MethodResult:
        if not isinstance(job_order_id, str):
            raise book.JobOrderError("JobOrderID: a String")
        response = await asyncio.to_thread(self._response_of, job_order_id)
        if response is None:
            return ua.CallMethodResult(
                StatusCode=_code(ua.StatusCodes.Uncertain),
                OutputArguments=[
                    ua.Variant(structure("ISA95JobResponseDataType")(JobOrderID=job_order_id)),
                    ua.Variant(ReturnStatus.UNKNOWN_JOB_ORDER_ID, ua.VariantType.UInt64),
                ],
            )
        return [ua.Variant(response), ua.Variant(ReturnStatus.NO_ERROR, ua.VariantType.UInt64)]

    async def _by_state(self, states: object) -> MethodResult:
        given = [] if states is None else states
        if not isinstance(given, list):
            raise book.JobOrderError("JobOrderState: an array of ISA95StateDataType")
        wanted = set()
        for s in given:
            if not isinstance(s, structure("ISA95StateDataType")):
                raise book.JobOrderError("JobOrderState: an array of ISA95StateDataType")
            wanted.add(int(s.StateNumber))
        views = await asyncio.to_thread(book.list_orders, self.store)
        idx = self._idx
        out = [
            job_response(idx, v.body["job_order_id"], v.state, v.substate, v.job)
            for v in views
            if not wanted or STATE_NUMBERS[v.state] in wanted
        ]
        return [ua.Variant(out, ua.VariantType.ExtensionObject),
                ua.Variant(ReturnStatus.NO_ERROR, ua.VariantType.UInt64)]  # fmt: skip

    @property
    def _idx(self) -> int:
        assert self.model is not None
        return self.model.idx

    def _response_of(self, job_order_id: str) -> ISA95JobResponseDataType | None:
        """The response of a job order, or of a REST job by its id; None if neither."""
        rec = self.store.get_resource(book.RESOURCE, job_order_id)
        if rec is not None and not rec.body["cleared"]:
            v = book.order_view(self.store, rec.body)
            return job_response(self._idx, job_order_id, v.state, v.substate, v.job)
        job = self.store.get_job(job_order_id)
        if job is None:
            return None
        state, sub = state_of_job(job)
        return job_response(self._idx, job_order_id, state, sub, job)

    # ----------------------------------------------------------------- watcher
    async def _watch(self) -> None:
        polls = 0
        while True:
            # every FULL_EVERY polls all orders are listed again (another server on this store
            # may have stored some); between, the orders a method touched are read again and
            # the jobs of the orders in progress, so a poll costs what is in progress
            touched, self._touched = self._touched, set()
            self._wake.clear()
            try:
                await self._refresh(emit=True, full=polls % FULL_EVERY == 0, touched=touched)
            except Exception:  # a store hiccup must not end the watcher; the next poll retries
                _log.exception("OPC UA watcher: refresh failed")
                self._touched |= touched
            polls += 1
            try:
                await asyncio.wait_for(self._wake.wait(), self.poll_s)
            except TimeoutError:
                pass

    def _again(self, body: dict[str, Any]) -> book.OrderView:
        """The view of a stored order body; an ended or aborted order's unchanged body keeps
        its view (its job can change no more), so a full read does not re-read its job."""
        old = self._views.get(body["job_order_id"])
        if old is not None and old.state in _FINAL and old.body == body:
            return old
        return book.order_view(self.store, body)

    def _read(self, full: bool, touched: set[str]) -> list[book.OrderView]:
        if full:
            rows = self.store.list_resources(book.RESOURCE, before_seq=None, limit=1000)
            return [self._again(r.body) for r in reversed(rows) if not r.body["cleared"]]
        # between full reads an order's stored body changes only by this server's methods
        # (which name the orders they touched); the others need their job read, if running
        views = dict(self._views)
        for oid in touched:
            rec = self.store.get_resource(book.RESOURCE, oid)
            if rec is None or rec.body["cleared"]:
                views.pop(oid, None)
            else:
                views[oid] = book.order_view(self.store, rec.body)
        out = []
        for oid, v in views.items():
            if oid in touched or v.state in _FINAL or v.body["job_id"] is None:
                out.append(v)
            else:
                out.append(book.view_of(v.body, self.store.get_job(v.body["job_id"])))
        return out

    def _structures(self, idx: int, v: book.OrderView, changed: bool) -> Entries:
        """(JobOrderList entry, JobOrderResponseList entry) of ``v``, built again only when
        its state changed (each list holds every order: rebuilding all per change is O(n))."""
        oid = v.body["job_order_id"]
        if changed or oid not in self._cache:
            self._cache[oid] = (
                order_and_state(idx, v),
                job_response(idx, oid, v.state, v.substate, v.job),
            )
        return self._cache[oid]

    async def _refresh(
        self, emit: bool, full: bool = True, touched: set[str] | None = None
    ) -> None:
        m = self.model
        assert m is not None
        views = await asyncio.to_thread(self._read, full, touched or set())
        before = {oid: (v.state, v.substate) for oid, v in self._views.items()}
        now = {v.body["job_order_id"]: (v.state, v.substate) for v in views}
        changed = {oid for oid, sv in now.items() if before.get(oid) != sv}
        rebuilt = changed | ((touched or set()) & now.keys())  # an Update: new parameters
        self._views = {v.body["job_order_id"]: v for v in views}
        if emit:  # the events first: they are what a client waits for
            for v in views:
                if v.body["job_order_id"] in changed:
                    await self._event(m, v)
        if now.keys() != before.keys() or rebuilt or not emit:
            pairs = [self._structures(m.idx, v, v.body["job_order_id"] in rebuilt) for v in views]
            self._cache = {v.body["job_order_id"]: p for v, p in zip(views, pairs, strict=True)}
            await m.job_order_list.write_value(
                ua.Variant([p[0] for p in pairs], ua.VariantType.ExtensionObject))  # fmt: skip
            await m.response_list.write_value(
                ua.Variant([p[1] for p in pairs], ua.VariantType.ExtensionObject))  # fmt: skip

    async def _event(self, m: Model, v: book.OrderView) -> None:
        gen = self._events
        assert gen is not None  # made by start
        oid = v.body["job_order_id"]
        gen.event.JobOrder = job_order(v.body)
        gen.event.JobState = order_and_state(m.idx, v).State
        gen.event.JobResponse = job_response(m.idx, oid, v.state, v.substate, v.job)
        gen.event.Severity = 500 if v.state == "Aborted" else 100
        await gen.trigger(message=f"job order {oid}: {v.state}")


def work_masters() -> list[ISA95WorkMasterDataType]:
    """The ``WorkMaster`` list: each work master with its parameters (value: the type)."""
    return [
        structure("ISA95WorkMasterDataType")(
            ID=name,
            Description=ua.LocalizedText(f"thermoplan job kind {kind}", "en"),
            Parameters=[
                parameter(p, t.__name__)
                for p, (_, t, _) in {**book.TRACE_PARAMETERS, **spec}.items()
            ],
        )
        for name, (kind, spec) in book.WORK_MASTERS.items()
    ]
