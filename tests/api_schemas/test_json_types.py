"""A number or boolean field takes only its JSON type (api_schemas.common.Frozen).

pydantic's lax mode reads ``true`` as 1 for a number, ``0`` or ``"yes"`` for a boolean and
``"5"`` for a number; the JSON Schema (``"type": "number"`` / ``"boolean"``) refuses them. The
oracle is the schema itself, judged by ``jsonschema`` (draft 2020-12): pydantic must refuse
what the schema refuses, at any depth, and still take each type where it is declared.
"""

from __future__ import annotations

from typing import Any

import pytest
from jsonschema import Draft202012Validator
from pydantic import BaseModel, ValidationError

from api_schemas.kinds.measured_inspection import MeasuredInspectionJobRequest
from api_schemas.robot import BoxModel

_BOX = {"name": "post", "centre_m": [0.0, 0.0, 0.5], "size_m": [0.1, 0.1, 1.0]}
_INSPECTION = {"kind": "measured_inspection", "quick": True}

CASES: list[tuple[type[BaseModel], dict[str, Any], str]] = [
    (MeasuredInspectionJobRequest, {**_INSPECTION, "seed": False}, "seed"),
    (MeasuredInspectionJobRequest, {**_INSPECTION, "seed": "5"}, "seed"),
    (MeasuredInspectionJobRequest, {**_INSPECTION, "femu": 0}, "femu"),
    (MeasuredInspectionJobRequest, {**_INSPECTION, "quick": "yes"}, "quick"),
    (BoxModel, {**_BOX, "centre_m": [True, 0.0, 0.5]}, "centre_m[0]"),
    (BoxModel, {**_BOX, "size_m": [0.1, 0.1, False]}, "size_m[2]"),
    (
        MeasuredInspectionJobRequest,
        {**_INSPECTION, "criteria": {"part": {"min_wall_fraction": True}}},
        "min_wall_fraction",
    ),
    (
        MeasuredInspectionJobRequest,
        {**_INSPECTION, "criteria": {"regions": {"down_tube": {"min_wall_m": True}}}},
        "min_wall_m",
    ),
]


def _schema_errors(model: type[BaseModel], body: dict[str, Any]) -> list[str]:
    validator = Draft202012Validator(model.model_json_schema(mode="validation"))
    return [e.message for e in validator.iter_errors(body)]


@pytest.mark.parametrize(("model", "body", "where"), CASES)
def test_another_json_type_is_refused_as_the_schema_refuses_it(
    model: type[BaseModel], body: dict[str, Any], where: str
) -> None:
    assert _schema_errors(model, body), f"the schema took {body}"
    with pytest.raises(ValidationError) as err:
        model.model_validate(body)
    assert any(e["type"] == "json_type" for e in err.value.errors()), err.value
    assert where in str(err.value)


@pytest.mark.parametrize(
    ("model", "body"),
    [
        (MeasuredInspectionJobRequest, {**_INSPECTION, "femu": False, "twin_defect": True}),
        (MeasuredInspectionJobRequest, {**_INSPECTION, "seed": 3}),
        (BoxModel, _BOX),
    ],
)
def test_each_json_type_where_it_is_declared_passes(
    model: type[BaseModel], body: dict[str, Any]
) -> None:
    assert not _schema_errors(model, body)
    model.model_validate(body)
