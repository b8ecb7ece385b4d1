"""Schemathesis over the whole API (ASGI, in process, with a real API key): no failures."""

from __future__ import annotations

import atexit
import shutil
import tempfile
from pathlib import Path
from typing import Any

import pytest
import schemathesis
from hypothesis import HealthCheck, settings

from service.app import create_app
from service.auth import create_api_key
from service.settings import Settings

# The schema is loaded at collection time, so the app is built at import (pytest's fixtures
# are not available yet); its data dir is removed at exit. Anonymous access is off, as in
# production, so schemathesis also checks that requests without the key are refused.
_DATA = Path(tempfile.mkdtemp(prefix="thermoplan-schemathesis-"))
atexit.register(shutil.rmtree, _DATA, True)
_APP = create_app(
    Settings(data_dir=_DATA, max_upload_bytes=1 << 16, rate_limit_per_s=1e6, rate_limit_burst=10**6)
)
_KEY, _ = create_api_key(_APP.state.store, "schemathesis", ("admin",))
schema = schemathesis.openapi.from_asgi("/openapi.json", _APP)
pytestmark = pytest.mark.slow


@schema.parametrize()
@settings(
    max_examples=12,
    deadline=None,
    derandomize=True,
    suppress_health_check=list(HealthCheck),
)
def test_api_conforms(case: Any) -> None:
    # positive_data_acceptance is excluded: a schema cannot say that an opaque page token must
    # be one we issued, that an uploaded file must hold a mesh, or that a referenced cell must
    # exist; those schema-valid requests get specific 400/422 problems by design.
    case.call_and_validate(
        headers={"Authorization": f"Bearer {_KEY}"},
        excluded_checks=[schemathesis.checks.positive_data_acceptance],
    )
