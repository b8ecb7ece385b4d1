"""Schemathesis over the whole API (ASGI, in process, with a real API key), every check on.

``positive_data_acceptance`` included: the schema declares what the server accepts (page
tokens by pattern, webhook URLs exactly, multipart fields without a null branch, unknown
query parameters refused, discriminator tags required). Kinds of 422 the schema cannot
foresee are told apart by their problem or error type and allowed for schema-valid
requests: a file whose *content* is not a mesh or a thermogram, a reference to a part,
cell, thermogram or job that does not exist, and the rules between two values below.
Every other cross-field rule is in the schema (``api_schemas.rules``), so a model
validator's ``value_error`` on a schema-valid request is a failure here.
"""

from __future__ import annotations

import atexit
import shutil
import tempfile
import uuid
from pathlib import Path
from typing import Any

import pytest
import schemathesis
from hypothesis import HealthCheck, settings

from api_schemas.rules import RELATION_ERRORS
from service.settings import Settings
from service.web.app import create_app
from service.web.auth import create_api_key

# The schema is loaded at collection time, so the app is built at import (pytest's fixtures
# are not available yet); its data dir is removed at exit. Anonymous access is off, as in
# production, so schemathesis also checks that requests without the key are refused.
# Every network is allow-listed: which webhook hosts are safe is the netguard tests' job.
_DATA = Path(tempfile.mkdtemp(prefix="thermoplan-schemathesis-"))
atexit.register(shutil.rmtree, _DATA, True)
_APP = create_app(
    Settings(
        data_dir=_DATA,
        max_upload_bytes=1 << 16,
        rate_limit_per_s=1e6,
        rate_limit_burst=10**6,
        # schemathesis sends bad keys on purpose, all from one client address: its
        # failed-auth budget would answer 429 after 30 (test_service_gate tests that).
        auth_failure_per_s=1e6,
        auth_failure_burst=10**6,
        max_loop_lag_s=60.0,
        webhook_allow_networks=["0.0.0.0/0", "::/0"],
    )
)
_KEY, _ = create_api_key(_APP.state.store, "schemathesis", ("admin",))
schema = schemathesis.openapi.from_asgi("/openapi.json", _APP)
pytestmark = pytest.mark.slow

# 422 problem types (and field-error types) that depend on data, not on the request's form.
_CONTENT_PROBLEMS = ("/invalid-part", "/invalid-thermogram")
_REFERENCE_ERRORS = {"not_found", "invalid_reference", "invalid_part"}
# Rules checked at submit (service.jobs.admission) that a JSON schema cannot state: a timing
# leg starts where the previous one ends (a relation between neighbouring values; stated
# in the field's description), and a file path in femu's spec.measured is a CLI-only input.
# A leg's shape and joint limits are in the schema (api_schemas.kinds.timing), and JSON
# has no NaN or Infinity to generate: those are not excused.
# Model-validator rules that relate two values, which JSON Schema (comparing a value only
# with constants) cannot state; each field's description states it. "unordered": a <= b
# between fields (camera min <= ideal <= max standoff, recheck <= resolution, a FEMU
# parameter's low < high, a box's min <= max); "length_mismatch": two arrays as long as
# each other (hand-eye pairs, FEMU fluxes per target); "duplicate_name": box names unique
# across table, fixture and keep_out (uniqueItems compares whole items of one array).
_ADMISSION_ERRORS = {"legs_disjoint", "cli_only", *RELATION_ERRORS}


def _undeclarable(response: Any) -> bool:
    if response.status_code != 422:
        return False
    problem = response.json()
    if problem["type"].endswith(_CONTENT_PROBLEMS):
        return True
    errors = problem.get("errors") or []
    allowed = _REFERENCE_ERRORS | _ADMISSION_ERRORS
    return bool(errors) and all(e.get("type") in allowed for e in errors)


@schema.parametrize()
@settings(
    max_examples=12,
    deadline=None,
    derandomize=True,
    suppress_health_check=list(HealthCheck),
)
def test_api_conforms(case: Any) -> None:
    if case.headers and "Idempotency-Key" in case.headers:
        # A key reused for another request is a 422 by design (the IETF draft); generated
        # keys repeat ("0"), so each case gets its own, as a client would.
        case.headers["Idempotency-Key"] = uuid.uuid4().hex
    response = case.call(headers={"Authorization": f"Bearer {_KEY}"})
    excluded = []
    if _undeclarable(response):
        excluded.append(schemathesis.checks.positive_data_acceptance)
    if response.status_code == 413:  # too large *is* a rejection (not in the check's list)
        excluded.append(schemathesis.checks.negative_data_rejection)
    case.validate_response(response, excluded_checks=excluded)
