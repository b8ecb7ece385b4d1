"""One module per job kind, each defining ``REQUEST`` and ``RESULT`` (pydantic models).

``REQUEST`` has ``kind: Literal[name]`` and the kind's inputs; ``RESULT`` carries the same
``kind`` literal, so ``Job.request`` and ``Job.result`` are discriminated unions over every kind
(``oneOf`` of ``$ref`` with a ``kind`` discriminator in ``openapi.json``) and a generated client
gets typed results. Adding a kind is one module here and its run function in
``service/jobs/kinds/<kind>.py``; nothing else changes.
"""

from __future__ import annotations

import importlib
import pkgutil
from dataclasses import dataclass
from functools import cache
from typing import Annotated, Any, Union

from pydantic import BaseModel, Field

from api_schemas.errors import ContractError

__all__ = ["KindModels", "kind_models", "request_union", "result_union"]


@dataclass(frozen=True)
class KindModels:
    """The request and result model of one job kind."""

    name: str
    request: type[BaseModel]
    result: type[BaseModel]


def _literal(model: type[BaseModel]) -> str:
    (value,) = model.model_fields["kind"].annotation.__args__  # type: ignore[union-attr]
    return str(value)


@cache
def kind_models() -> dict[str, KindModels]:
    """Every kind's models by name (sorted), discovered from this package's modules."""
    found: dict[str, KindModels] = {}
    for info in sorted(pkgutil.iter_modules(__path__), key=lambda m: m.name):
        if info.name.startswith("_"):
            continue
        module = importlib.import_module(f"{__name__}.{info.name}")
        request, result = module.REQUEST, module.RESULT
        name = _literal(request)
        if _literal(result) != name or name in found:
            raise ContractError(f"api_schemas.kinds.{info.name}: kind {name!r} is inconsistent")
        found[name] = KindModels(name, request, result)
    return dict(sorted(found.items()))


def _union(models: tuple[type[BaseModel], ...]) -> Any:
    if len(models) == 1:
        return models[0]
    return Annotated[Union[models], Field(discriminator="kind")]  # noqa: UP007 - runtime tuple


@cache
def request_union() -> Any:
    """The body of ``POST /v1/jobs``: every kind's request, discriminated on ``kind``."""
    return _union(tuple(k.request for k in kind_models().values()))


@cache
def result_union() -> Any:
    """``Job.result``: every kind's result model, discriminated on ``kind``."""
    return _union(tuple(k.result for k in kind_models().values()))
