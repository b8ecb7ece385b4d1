"""The job-kind registry: every module in ``service.jobs.kinds`` defines one ``KIND``.

A kind is one request model and one result model (``api_schemas.kinds.<kind>``) and one run
function (``service.jobs.kinds.<kind>``); adding a kind is those two modules and nothing else.
The registry checks that both sides name the same kinds with the same models.
"""

from __future__ import annotations

import importlib
import pkgutil
from collections.abc import Callable
from dataclasses import dataclass
from functools import cache
from typing import TYPE_CHECKING, Any

from pydantic import BaseModel

from api_schemas.errors import ContractError
from api_schemas.kinds import kind_models, request_union
from service.jobs.context import JobContext
from service.jobs.progress import StageTable

if TYPE_CHECKING:  # mypy's alone (PEP 747): nothing evaluates the annotation at run time
    from typing_extensions import TypeForm

__all__ = ["JobKind", "job_kinds", "job_request_union"]


@dataclass(frozen=True)
class JobKind:
    """One kind of job: what it accepts, what it returns and how it runs (in a worker)."""

    name: str
    request_model: type[BaseModel]
    result_model: type[BaseModel]
    run: Callable[[Any, JobContext], BaseModel]
    summary: str
    # the measured stage weights for a request (service.jobs.stage_tables): the kind's
    # progress reports are then each stage's own fraction; without, of the whole job
    stages: Callable[[Any], StageTable | None] | None = None


@cache
def job_kinds() -> dict[str, JobKind]:
    """All registered kinds by name, discovered from ``service.jobs.kinds``, sorted."""
    package = importlib.import_module("service.jobs.kinds")
    found: dict[str, JobKind] = {}
    for info in sorted(pkgutil.iter_modules(package.__path__), key=lambda m: m.name):
        if info.name.startswith("_"):
            continue
        module = importlib.import_module(f"{package.__name__}.{info.name}")
        kind: JobKind = module.KIND
        if kind.name in found:
            raise ContractError(f"job kind {kind.name!r} is defined twice ({info.name})")
        found[kind.name] = kind
    models = kind_models()
    if set(found) != set(models):
        raise ContractError(
            f"job kinds differ: api_schemas.kinds has {sorted(models)}, service.jobs.kinds has "
            f"{sorted(found)}"
        )
    for name, kind in found.items():
        if (kind.request_model, kind.result_model) != (models[name].request, models[name].result):
            raise ContractError(f"job kind {name!r}: service and api_schemas name other models")
    return dict(sorted(found.items()))


def job_request_union() -> TypeForm[BaseModel]:
    """The request body of ``POST /v1/jobs``: a union of the kinds' requests on ``kind`` (a type
    expression, ``Annotated[A | B | ..., Field(discriminator="kind")]``, made at run time)."""
    return request_union()
