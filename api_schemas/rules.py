"""Cross-field rules of the contract, stated in the JSON schema.

A model validator enforces each rule; the same rule goes into the model's JSON schema (via
``json_schema_extra``) so that a client, a generated SDK or a fuzzer knows what the server
takes. Rules that relate two *values* (an order, equal lengths, distinct names) cannot be
stated in JSON Schema, which compares a value only with constants: their validators raise
:func:`relation_error`, whose error type says so, and the field descriptions state them.
"""

from __future__ import annotations

from typing import Any, Literal

from pydantic_core import PydanticCustomError

__all__ = [
    "RELATION_ERRORS",
    "all_of",
    "at_least_one_of",
    "exactly_one_of",
    "given",
    "not_both",
    "relation_error",
]

Relation = Literal["unordered", "length_mismatch", "duplicate_name"]
# The error types of rules JSON Schema cannot state: a <= b between two fields, two arrays
# of the same length, names unique across several fields.
RELATION_ERRORS: tuple[Relation, ...] = ("unordered", "length_mismatch", "duplicate_name")


def relation_error(kind: Relation, message: str) -> PydanticCustomError:
    """A 422 for a rule between two values (the message goes through the context so that
    braces in it are not taken for placeholders)."""
    return PydanticCustomError(kind, "{detail}", {"detail": message})


def given(name: str) -> dict[str, Any]:
    """The object has ``name`` and it is not null (pydantic's ``is not None``)."""
    return {"required": [name], "properties": {name: {"not": {"type": "null"}}}}


def exactly_one_of(*names: str) -> dict[str, Any]:
    return {"oneOf": [given(n) for n in names]}


def at_least_one_of(*names: str) -> dict[str, Any]:
    return {"anyOf": [given(n) for n in names]}


def all_of(*rules: dict[str, Any]) -> dict[str, Any]:
    """``json_schema_extra`` for a model: its rules side by side (never a clash of keys)."""
    return {"allOf": list(rules)}


def _given_at(path: tuple[str, ...]) -> dict[str, Any]:
    """The nested field at ``path`` (object keys from this object) is given."""
    rule = given(path[-1])
    for name in reversed(path[:-1]):
        rule = {"required": [name], "properties": {name: rule}}
    return rule


def not_both(first: tuple[str, ...], second: tuple[str, ...]) -> dict[str, Any]:
    """The (possibly nested) fields at paths ``first`` and ``second`` are not both given."""
    return {"not": {"allOf": [_given_at(first), _given_at(second)]}}
