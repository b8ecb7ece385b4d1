"""Shared API types: poses and the RFC 9457 problem document."""

from __future__ import annotations

from collections.abc import Callable
from types import UnionType
from typing import Annotated, Any, Literal, Union, get_args, get_origin

from pydantic import BaseModel, ConfigDict, Field, model_validator
from pydantic_core import PydanticCustomError

# --- pydantic's lax mode reads JSON true/false as 1/0 for a declared number, 0/1 or "yes" for
# a declared boolean and "5" for a number; the contract states the JSON type, so a value of
# another JSON type is refused as the schema refuses it. Strict mode would do it, but it also
# refuses a JSON array for a tuple on the Python-mode path FastAPI validates by.
# A check is built once per annotation (None: nothing in it is a number or a boolean).
Check = Callable[[object, str], "str | None"]
_NOT_NUMBER = frozenset({bool, str})  # JSON types pydantic would coerce into a number
_NOT_BOOL = frozenset({int, float, str})  # ... into a boolean


def _takes(tp: object, kinds: tuple[type, ...]) -> bool:
    origin = get_origin(tp)
    if origin is Annotated:
        return _takes(get_args(tp)[0], kinds)
    if origin in (Union, UnionType):
        return any(_takes(a, kinds) for a in get_args(tp))
    if origin is Literal:
        return any(isinstance(a, kinds) for a in get_args(tp))
    return tp is Any or tp in kinds


def _leaf(wrong: frozenset[type]) -> Check:
    def check(value: object, loc: str) -> str | None:
        return loc if type(value) in wrong else None

    check.wrong = wrong  # type: ignore[attr-defined]  # the list scan below reads it
    return check


_NUMBER, _BOOL = _leaf(_NOT_NUMBER), _leaf(_NOT_BOOL)


def _items(each: Check) -> Check:
    wrong = getattr(each, "wrong", None)

    def check(value: object, loc: str) -> str | None:
        if not isinstance(value, list | tuple):
            return None
        if wrong is not None:  # a list of numbers or booleans: one scan, no call per element
            bad = next((i for i, v in enumerate(value) if type(v) in wrong), None)
            return None if bad is None else f"{loc}[{bad}]"
        return next((w for i, v in enumerate(value) if (w := each(v, f"{loc}[{i}]"))), None)

    return check


def _positions(checks: list[Check | None]) -> Check:
    def check(value: object, loc: str) -> str | None:
        if not isinstance(value, list | tuple):
            return None
        pairs = zip(value, checks, strict=False)
        return next((w for i, (v, c) in enumerate(pairs) if c and (w := c(v, f"{loc}[{i}]"))), None)

    return check


def _values(each: Check) -> Check:
    def check(value: object, loc: str) -> str | None:
        if not isinstance(value, dict):
            return None
        return next((w for k, v in value.items() if (w := each(v, f"{loc}.{k}"))), None)

    return check


def _json_check(tp: object) -> Check | None:
    """The check that finds a value of another JSON type where ``tp`` declares a number or a
    boolean, at any depth of lists, tuples and string-keyed objects."""
    origin, args = get_origin(tp), get_args(tp)
    if origin is Annotated:
        return _json_check(args[0])
    number, boolean, text = _takes(tp, (int, float)), _takes(tp, (bool,)), _takes(tp, (str,))
    if number and not boolean and not text:
        return _NUMBER
    if boolean and not number and not text:
        return _BOOL
    if origin in (Union, UnionType):
        inner = [c for c in map(_json_check, args) if c is not None]
        return inner[0] if len(inner) == 1 else None
    if origin is list or (origin is tuple and len(args) == 2 and args[1] is Ellipsis):
        each = _json_check(args[0]) if args else None
        return None if each is None else _items(each)
    if origin is tuple:
        checks = [_json_check(a) for a in args]
        if all(c is _NUMBER for c in checks):  # a vector of numbers: one scan
            return _items(_NUMBER)
        return _positions(checks) if any(checks) else None
    if origin is dict and len(args) == 2:
        each = _json_check(args[1])
        return None if each is None else _values(each)
    return None


_JSON_NAMES = {"bool": "a boolean", "int": "a number", "float": "a number", "str": "a string"}


def _at(value: object, path: str) -> object:
    """The value at ``path`` ("[2].name[0]") below ``value``."""
    for part in filter(None, path.replace("]", "").replace("[", ".").split(".")):
        value = value[int(part)] if isinstance(value, list | tuple) else value[part]  # type: ignore[index]
    return value


_MODEL_CHECKS: dict[type, list[tuple[str, Check]]] = {}


class Frozen(BaseModel):
    """Base of every API model: immutable, unknown fields are an error, not ignored, and a
    number or boolean field takes only its JSON type (pydantic's lax mode would coerce)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    @model_validator(mode="before")
    @classmethod
    def _json_types_as_declared(cls, data: Any) -> Any:
        if isinstance(data, dict):
            checks = _MODEL_CHECKS.get(cls)
            if checks is None:  # built once per model class
                checks = [(f.alias or n, c) for n, f in cls.model_fields.items()
                          if (c := _json_check(f.annotation)) is not None]  # fmt: skip
                _MODEL_CHECKS[cls] = checks
            for key, check in checks:
                if key in data and (where := check(data[key], key)):
                    got = type(_at(data[key], where[len(key) :])).__name__
                    raise PydanticCustomError(
                        "json_type", "{where}: got {got}, not the JSON type the contract states",
                        {"where": where, "got": _JSON_NAMES.get(got, got)},
                    )  # fmt: skip
        return data


class Pose(Frozen):
    """A rigid transform ``parent_from_child``: position in metres, unit quaternion (w, x, y, z)."""

    position: tuple[float, float, float] = Field(description="Translation in metres (x, y, z).")
    quaternion_wxyz: tuple[float, float, float, float] = Field(
        description="Unit quaternion (w, x, y, z); normalised on use."
    )


class Problem(BaseModel):
    """RFC 9457 problem details (``application/problem+json``)."""

    model_config = ConfigDict(extra="allow")

    type: str = Field(
        default="about:blank", description="URI reference identifying the problem type."
    )
    title: str = Field(description="Short, human-readable summary of the problem type.")
    status: int = Field(description="HTTP status code.")
    detail: str | None = Field(default=None, description="Explanation specific to this occurrence.")
    instance: str | None = Field(default=None, description="URI reference of this occurrence.")
    errors: list[dict[str, object]] | None = Field(
        default=None, description="Field-level errors: location, message, allowed values."
    )
