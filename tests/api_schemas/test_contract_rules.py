"""Every cross-field rule of the contract is in its JSON schema, and the schema is true.

For each rule a body that breaks it and one that keeps it are judged twice: by the model's
validator (pydantic) and by a JSON Schema validator (``jsonschema``, draft 2020-12) on the
committed ``openapi.json`` (``test_service_contract`` holds it equal to the app's). Both must
agree. Rules between two values (an order, equal lengths, distinct names) cannot be stated in
JSON Schema: there the schema accepts the breaking body and the validator refuses it with the
rule's own error type (``api_schemas.rules.RELATION_ERRORS``), which schemathesis excuses.
"""

from __future__ import annotations

import importlib
import json
import pkgutil
from functools import cache
from pathlib import Path
from typing import Any

import pytest
from jsonschema import Draft202012Validator
from pydantic import BaseModel, ValidationError

import api_schemas
from api_schemas.camera import CameraModel
from api_schemas.coverage import CandidateOptionsModel, EmissivityModelSpec
from api_schemas.kinds.calibration import CalibrationJobRequest, HandEyePairsModel
from api_schemas.kinds.coverage import CoverageJobRequest
from api_schemas.kinds.femu import FemuSpecModel
from api_schemas.kinds.inspection import InspectionJobRequest
from api_schemas.kinds.measured_inspection import MeasuredInspectionJobRequest
from api_schemas.motion import TransitionOptionsModel
from api_schemas.parts import BoxSelectorModel, NominalRegionModel, PlaneSelectorModel
from api_schemas.robot import CellSpecModel
from api_schemas.rules import RELATION_ERRORS
from api_schemas.thermal import LaminateModel
from api_schemas.twin import TwinOptionsModel

REPO = Path(__file__).resolve().parents[2]
_EYE = [[1.0, 0, 0, 0], [0, 1.0, 0, 0], [0, 0, 1.0, 0], [0, 0, 0, 1.0]]
_LAYER = {
    "thickness_m": 1e-3,
    "conductivity_w_mk": 0.6,
    "density_kg_m3": 1500.0,
    "heat_capacity_j_kgk": 1000.0,
}
_CAM = {"camera": {}}
_PART = {"demo": "plate"}
_LAM = {"preset": "paper_cfrp"}
_BOX = {"min_m": [0, 0, 0], "max_m": [1, 1, 1]}


def _femu(**fields: Any) -> dict[str, Any]:
    return {"laminate": _LAM, **fields}


_STORED = {"part_id": "0" * 64}
_DESIGN = {"mode": "design", "parameters": {"power_w": [100, 500]}, "target_thickness_m": 2e-3}
_MATERIAL = {"mode": "material", "parameters": {"h_w_m2k": [1, 20]}}

# (model, good bodies, bad bodies): each rule stated in the schema.
STATED: list[tuple[type[BaseModel], list[dict[str, Any]], list[dict[str, Any]]]] = [
    (
        LaminateModel,
        [_LAM, {"layers": [_LAYER]}, {"layers": [_LAYER], "preset": None}],
        [{}, {"layers": None, "preset": None}, {"layers": [_LAYER], **_LAM}],
    ),
    (
        CalibrationJobRequest,
        [
            {"kind": "calibration", "pairs": {"world_from_flange": [_EYE] * 3,
                                              "camera_from_target": [_EYE] * 3}},
            {"kind": "calibration", "observations": {"width_px": 64, "height_px": 48,
                                                     "image_points_px": [[[1.0, 2.0]] * 54] * 3},
             "pairs": None},
        ],
        [{"kind": "calibration"}, {"kind": "calibration", "observations": None, "pairs": None}],
    ),
    (
        CoverageJobRequest,
        [
            {"kind": "coverage", "part": _PART, "options": _CAM},
            {"kind": "coverage", "part": _PART, "calibration_job_id": "j1"},
            {"kind": "coverage", "part": _PART, "calibration_job_id": "j1",
             "options": {"camera": None}},
        ],
        [{"kind": "coverage", "part": _PART, "calibration_job_id": "j1", "options": _CAM}],
    ),
    (
        InspectionJobRequest,
        [
            {"kind": "inspection", "part": _PART, "options": {"coverage": _CAM}},
            {"kind": "inspection", "part": _PART, "calibration_job_id": "j1",
             "options": {"coverage": {}}},
        ],
        [{"kind": "inspection", "part": _PART, "calibration_job_id": "j1",
          "options": {"coverage": _CAM}}],
    ),
    (
        EmissivityModelSpec,
        [{"kind": "table", "angles_rad": [0.0, 1.0], "values": [0.9, 0.5]}, {"values": []}],
        [{"kind": "table"}, {"kind": "table", "angles_rad": [0.0], "values": []},
         {"kind": "table", "angles_rad": None, "values": [0.9]}],
    ),
    (
        CandidateOptionsModel,
        [{"tilts_rad": [0.0, 1.5], "refill_tilts_rad": [0.2], "refill_standoff_scales": [0.5]}],
        [{"tilts_rad": [-0.1]}, {"refill_tilts_rad": [1.5707963267948966]},
         {"refill_standoff_scales": [0.0]}],
    ),
    (
        FemuSpecModel,
        [
            _femu(**_DESIGN),
            _femu(**_DESIGN, solver="ars", absorbed_flux_per_watt_w_m2=[3.0]),
            _femu(**{**_DESIGN, "target_thickness_m": [2e-3, 3e-3]},
                  absorbed_flux_per_watt_w_m2=[3.0, 2.0]),
            _femu(**_MATERIAL, solver="least_squares"),
            _femu(**_MATERIAL, target_thickness_m=-1.0),  # ignored by the material mode
        ],
        [
            _femu(**{**_DESIGN, "parameters": {"h_w_m2k": [1, 20]}}),
            _femu(**{**_MATERIAL, "parameters": {"power_w": [100, 500]}}),
            _femu(**_DESIGN, solver="least_squares"),
            _femu(**{k: v for k, v in _DESIGN.items() if k != "target_thickness_m"}),
            _femu(**{**_DESIGN, "target_thickness_m": None}),
            _femu(**{**_DESIGN, "target_thickness_m": []}),
            _femu(**{**_DESIGN, "target_thickness_m": 0.0}),
            _femu(**{**_DESIGN, "target_thickness_m": [2e-3, -1e-3]}),
            _femu(**_DESIGN, absorbed_flux_per_watt_w_m2=0.0),
            _femu(**_DESIGN, absorbed_flux_per_watt_w_m2=[]),
        ],
    ),
    (
        NominalRegionModel,
        [{"name": "a", "thickness_m": 1e-3, "label": "x"},
         {"name": "a", "thickness_m": 1e-3, "box": _BOX, "label": None}],
        [{"name": "a", "thickness_m": 1e-3},
         {"name": "a", "thickness_m": 1e-3, "label": "x", "box": _BOX}],
    ),
    (
        PlaneSelectorModel,
        [{"point_m": [0, 0, 0], "normal": [0, 0, 1e-9]}],
        [{"point_m": [0, 0, 0], "normal": [0, 0, 0]}, {"point_m": [0, 0, 0],
                                                         "normal": [-0.0, 0.0, 0]}],
    ),
    (
        TwinOptionsModel,
        [{}, {"excitation": {"footprint": {"kind": "beam"}}}],
        [{"excitation": {"absorbed_flux_w_m2": 100.0}},
         {"excitation": {"footprint": {"kind": "gaussian"}}}],
    ),
    (
        MeasuredInspectionJobRequest,
        [{"kind": "measured_inspection"},
         {"kind": "measured_inspection", "part": "bicycle-frame", "nominal_wall_m": None},
         {"kind": "measured_inspection", "part": _STORED, "nominal_wall_m": 2e-3},
         {"kind": "measured_inspection", "part": _STORED, "nominal_wall_m": 2e-3,
          "twin_defect": False, "femu": False}],
        [{"kind": "measured_inspection", "part": _STORED},
         {"kind": "measured_inspection", "part": _STORED, "nominal_wall_m": None},
         {"kind": "measured_inspection", "part": _STORED, "nominal_wall_m": 2e-3,
          "twin_defect": True},
         {"kind": "measured_inspection", "part": _STORED, "nominal_wall_m": 2e-3, "femu": True},
         {"kind": "measured_inspection", "nominal_wall_m": 2e-3},
         {"kind": "measured_inspection", "part": "bicycle-frame", "nominal_wall_m": 2e-3}],
    ),
]  # fmt: skip

# (model, good body, bad body, error type): rules between values, not statable.
RELATIONS: list[tuple[type[BaseModel], dict[str, Any], dict[str, Any], str]] = [
    (CameraModel, {"min_standoff_m": 0.3, "ideal_standoff_m": 0.3},
     {"min_standoff_m": 0.6, "ideal_standoff_m": 0.5}, "unordered"),
    (TransitionOptionsModel, {"resolution_m": 0.01, "recheck_resolution_m": 0.01},
     {"resolution_m": 0.01, "recheck_resolution_m": 0.02}, "unordered"),
    (HandEyePairsModel, {"world_from_flange": [_EYE] * 3, "camera_from_target": [_EYE] * 3},
     {"world_from_flange": [_EYE] * 4, "camera_from_target": [_EYE] * 3}, "length_mismatch"),
    (CellSpecModel, {"keep_out": [{"name": "a", "centre_m": [2, 2, 2], "size_m": [1, 1, 1]}]},
     {"keep_out": [{"name": "a", "centre_m": [2, 2, 2], "size_m": [1, 1, 1]}] * 2},
     "duplicate_name"),
    (BoxSelectorModel, _BOX, {"min_m": [0, 2, 0], "max_m": [1, 1, 1]}, "unordered"),
    (FemuSpecModel, _femu(**_DESIGN), _femu(**{**_DESIGN, "parameters": {"power_w": [5, 5]}}),
     "unordered"),
    (FemuSpecModel, _femu(**_DESIGN, absorbed_flux_per_watt_w_m2=3.0),
     _femu(**_DESIGN, absorbed_flux_per_watt_w_m2=[3.0, 2.0]), "length_mismatch"),
]  # fmt: skip


@cache
def _openapi() -> dict[str, Any]:
    return json.loads((REPO / "openapi.json").read_text())


@cache
def _schema_validator(model: type[BaseModel]) -> Draft202012Validator:
    """The model's schema from openapi.json (its refs resolve there); the model's own
    ``model_json_schema`` for models the API does not use."""
    spec = _openapi()
    if model.__name__ in spec["components"]["schemas"]:
        root = {**spec, "$ref": f"#/components/schemas/{model.__name__}"}
    else:
        root = model.model_json_schema()
    Draft202012Validator.check_schema(root)
    return Draft202012Validator(root)


def _pydantic_errors(model: type[BaseModel], body: dict[str, Any]) -> list[str]:
    try:
        model.model_validate_json(json.dumps(body))
    except ValidationError as exc:
        return [e["type"] for e in exc.errors()]
    return []


def _schema_errors(model: type[BaseModel], body: dict[str, Any]) -> list[str]:
    return [e.message for e in _schema_validator(model).iter_errors(body)]


@pytest.mark.parametrize(("model", "good", "bad"), STATED, ids=[m.__name__ for m, _, _ in STATED])
def test_a_stated_rule_is_judged_alike_by_the_validator_and_the_schema(
    model: type[BaseModel], good: list[dict[str, Any]], bad: list[dict[str, Any]]
) -> None:
    for body in good:
        assert _pydantic_errors(model, body) == [], body
        assert _schema_errors(model, body) == [], body
    for body in bad:
        assert _pydantic_errors(model, body), f"the validator took {body}"
        assert _schema_errors(model, body), f"the schema took {body}"


@pytest.mark.parametrize(
    ("model", "good", "bad", "kind"), RELATIONS, ids=[r[3] + "-" + r[0].__name__ for r in RELATIONS]
)
def test_a_relation_is_refused_by_the_validator_with_its_own_type(
    model: type[BaseModel], good: dict[str, Any], bad: dict[str, Any], kind: str
) -> None:
    assert kind in RELATION_ERRORS
    assert _pydantic_errors(model, good) == [] and _schema_errors(model, good) == []
    assert _pydantic_errors(model, bad) == [kind]
    # What schemathesis would send: schema-valid, refused for the relation alone.
    assert _schema_errors(model, bad) == []


def test_every_model_validator_of_the_contract_has_its_rule_here() -> None:
    """A new model validator (a new cross-field rule) must come with its schema and a case."""
    with_validators = set()
    for info in pkgutil.walk_packages(api_schemas.__path__, "api_schemas."):
        for obj in vars(importlib.import_module(info.name)).values():
            if (
                isinstance(obj, type)
                and issubclass(obj, BaseModel)
                and obj.__module__ == info.name
                # Frozen's own validator is a type rule (the schema's "type" of a number or
                # a boolean); the rules here relate fields
                and set(obj.__pydantic_decorators__.model_validators) - {"_json_types_as_declared"}
            ):
                with_validators.add(obj)
    covered = {m for m, _, _ in STATED} | {r[0] for r in RELATIONS}
    assert with_validators <= covered, sorted(m.__name__ for m in with_validators - covered)
