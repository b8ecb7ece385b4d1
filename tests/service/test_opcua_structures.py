"""The typed ISA-95 structures (service.opcua.structures) against the companion specification's
own NodeSet, read as XML here (not through asyncua), and the start-up check that refuses a
NodeSet whose structures lack a field the server reads or writes."""

from __future__ import annotations

import dataclasses
import re
import xml.etree.ElementTree as ET

import pytest
from asyncua import ua

from service.errors import ServiceError
from service.opcua import structures
from service.opcua.model import DEFAULT_NODESET

UA = "{http://opcfoundation.org/UA/2011/03/UANodeSet.xsd}"
# the OPC UA built-in (namespace 0) data types the Protocols use, as the Protocols spell them
BUILT_IN = {
    "String": "str",
    "BaseDataType": "ua.Variant",  # a Field without DataType (OPC 10000-6 F.12)
    "LocalizedText": "ua.LocalizedText",
    "UInt32": "int",
    "UtcTime": "dt.datetime",
    "DateTime": "dt.datetime",
    "RelativePath": "ua.RelativePath",
}


def _definitions() -> dict[str, dict[str, str]]:
    """structure name -> field name -> the Protocol annotation the NodeSet calls for (without
    ``| None``): the field's data type, in ``list[...]`` for an array (ValueRank 1)."""
    if not DEFAULT_NODESET.is_file():
        pytest.skip(f"the ISA-95 Job Control NodeSet {DEFAULT_NODESET} is absent: make nodeset")
    root = ET.parse(DEFAULT_NODESET).getroot()
    names = {a.text: a.get("Alias") for a in root.iter(f"{UA}Alias")}  # NodeId -> alias
    names |= {t.get("NodeId"): t.get("BrowseName", "").split(":")[-1]
              for t in root.iter(f"{UA}UADataType")}  # fmt: skip
    out: dict[str, dict[str, str]] = {}
    for t in root.iter(f"{UA}UADataType"):
        definition = t.find(f"{UA}Definition")
        if definition is None:
            continue
        fields = {}
        for f in definition.iter(f"{UA}Field"):
            given = f.get("DataType", "BaseDataType")
            name = str(names.get(given, given))
            base = BUILT_IN.get(name, name)
            fields[str(f.get("Name"))] = f"list[{base}]" if f.get("ValueRank") == "1" else base
        out[t.get("BrowseName", "").split(":")[-1]] = fields
    return out


@pytest.mark.parametrize("proto", structures._PROTOCOLS, ids=lambda p: p.__name__)
def test_each_protocol_field_is_the_nodesets_field_of_that_type(proto: type) -> None:
    fields = _definitions()[proto.__name__]
    for name, annotation in proto.__annotations__.items():
        assert name in fields, f"{proto.__name__}.{name} is not in the NodeSet"
        assert re.sub(r" \| None$", "", annotation) == fields[name], (name, annotation)


def test_the_protocols_are_the_structures_the_server_names() -> None:
    assert {p.__name__ for p in structures._PROTOCOLS} == set(structures._Name.__args__)


def _made(*names: str) -> type:
    return dataclasses.make_dataclass("Made", [(n, object, None) for n in names])


def test_a_structure_without_a_field_the_server_uses_is_refused(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    for proto in structures._PROTOCOLS:
        monkeypatch.setattr(ua, proto.__name__, _made(*proto.__annotations__), raising=False)
    structures.check_structures()  # every field there: accepted
    fields = [n for n in structures.ISA95JobOrderDataType.__annotations__ if n != "WorkMasterID"]
    monkeypatch.setattr(ua, "ISA95JobOrderDataType", _made(*fields))
    with pytest.raises(ServiceError, match=r"ISA95JobOrderDataType lacks \['WorkMasterID'\]"):
        structures.check_structures()
    monkeypatch.setattr(ua, "ISA95JobOrderDataType", None)
    with pytest.raises(ServiceError, match="defines no structure ISA95JobOrderDataType"):
        structures.check_structures()
