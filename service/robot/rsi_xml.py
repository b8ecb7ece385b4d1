"""KUKA RSI XML packets: parse the controller's ``<Rob>``, format our ``<Sen>`` (and back).

The controller (RSI Ethernet object) sends, every cycle::

    <Rob TYPE="KUKA">
      <RIst X="445.0" Y="0.0" Z="890.0" A="180.0" B="0.0" C="180.0"/>
      <RSol X="445.0" Y="0.0" Z="890.0" A="180.0" B="0.0" C="180.0"/>
      <AIPos A1="0.0" A2="-90.0" A3="90.0" A4="0.0" A5="90.0" A6="0.0"/>
      <ASPos A1="0.0" A2="-90.0" A3="90.0" A4="0.0" A5="90.0" A6="0.0"/>
      <Delay D="0"/>
      <IPOC>4208163</IPOC>
    </Rob>

and expects before the next cycle::

    <Sen Type="ImFree"><AK A1="0.0" ... A6="0.0"/><IPOC>4208163</IPOC></Sen>

Angles in degrees, Cartesian values in mm and degrees (KUKA's units, converted here at the
edge). ``RIst``/``RSol`` are optional (not every RSI configuration sends them). Packets are
untrusted input: a size cap and a refusal of DTDs/entities come before the XML parser.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass

import numpy as np

from service.errors import RobotAdapterError

__all__ = [
    "MAX_PACKET_BYTES",
    "MalformedPacket",
    "RobPacket",
    "SenPacket",
    "format_rob",
    "format_sen",
    "outputs_text",
    "parse_rob",
    "parse_sen",
]

# Real packets are 300-600 bytes; anything far larger is not RSI.
MAX_PACKET_BYTES = 4096
_AXES = ("A1", "A2", "A3", "A4", "A5", "A6")
_CART = ("X", "Y", "Z", "A", "B", "C")


class MalformedPacket(RobotAdapterError):
    """A packet that is not a well-formed RSI message (the reason says what was wrong)."""


@dataclass(frozen=True, eq=False)
class RobPacket:
    """One controller packet.

    Attributes
    ----------
    ipoc : int
        Controller timestamp, ms; steps by the cycle.
    aipos_rad : (6,) float64
        Actual axis angles, rad.
    aspos_rad : (6,) float64
        Set-point axis angles, rad.
    delay : int
        Late answers counted by the controller so far.
    rist, rsol : (6,) float64 or None
        Actual / set-point Cartesian pose (X, Y, Z mm; A, B, C deg), when sent.
    """

    ipoc: int
    aipos_rad: np.ndarray
    aspos_rad: np.ndarray
    delay: int
    rist: np.ndarray | None = None
    rsol: np.ndarray | None = None


@dataclass(frozen=True, eq=False)
class SenPacket:
    """Our answer as the controller reads it: corrections AK (rad) and the echoed IPOC."""

    ipoc: int
    ak_rad: np.ndarray
    outputs: dict[str, str]


def _root(data: bytes, tag: str) -> ET.Element:
    if len(data) > MAX_PACKET_BYTES:
        raise MalformedPacket(f"packet of {len(data)} bytes exceeds {MAX_PACKET_BYTES}")
    if b"<!" in data:
        raise MalformedPacket("packet carries a DTD, entity or CDATA section; RSI never does")
    try:
        root = ET.fromstring(data)
    except ET.ParseError as err:
        raise MalformedPacket(f"not well-formed XML: {err}") from None
    if root.tag != tag:
        raise MalformedPacket(f"root element <{root.tag}>, expected <{tag}>")
    return root


def _values(root: ET.Element, tag: str, names: tuple[str, ...], required: bool) -> list[float]:
    el = root.find(tag)
    if el is None:
        if required:
            raise MalformedPacket(f"<{tag}> missing")
        return []
    out = []
    for name in names:
        text = el.get(name)
        if text is None:
            raise MalformedPacket(f"<{tag}> has no attribute {name}")
        try:
            v = float(text)
        except ValueError:
            raise MalformedPacket(f"<{tag} {name}={text!r}> is not a number") from None
        if not math.isfinite(v):
            raise MalformedPacket(f"<{tag} {name}={text!r}> is not finite")
        out.append(v)
    return out


def _int_text(root: ET.Element, tag: str) -> int:
    el = root.find(tag)
    if el is None or el.text is None:
        raise MalformedPacket(f"<{tag}> missing or empty")
    try:
        return int(el.text.strip())
    except ValueError:
        raise MalformedPacket(f"<{tag}>{el.text!r}</{tag}> is not an integer") from None


def parse_rob(data: bytes) -> RobPacket:
    """Parse a controller packet; raise ``MalformedPacket`` saying what is wrong."""
    root = _root(data, "Rob")
    aipos = _values(root, "AIPos", _AXES, True)
    aspos = _values(root, "ASPos", _AXES, False) or aipos
    delay_el = root.find("Delay")
    delay = 0
    if delay_el is not None:
        d = delay_el.get("D")
        if d is None or not d.strip().lstrip("-").isdigit():
            raise MalformedPacket(f"<Delay D={d!r}> is not an integer")
        delay = int(d)
    rist = _values(root, "RIst", _CART, False)
    rsol = _values(root, "RSol", _CART, False)
    return RobPacket(
        ipoc=_int_text(root, "IPOC"),
        aipos_rad=np.radians(aipos),
        aspos_rad=np.radians(aspos),
        delay=delay,
        rist=np.array(rist) if rist else None,
        rsol=np.array(rsol) if rsol else None,
    )


_AXES_FMT = " ".join(f'{a}="%.6f"' for a in _AXES)  # one formatting call per packet


def _axes_attrs(q_rad: np.ndarray) -> str:
    return _AXES_FMT % tuple(np.degrees(q_rad).tolist())


def outputs_text(outputs: dict[str, dict[str, str]] | None) -> str:
    """The extra tags of an answer (see ``format_sen``), as text."""
    extra = ""
    for tag, attrs in (outputs or {}).items():
        if tag:
            extra += f"<{tag} " + " ".join(f'{k}="{v}"' for k, v in attrs.items()) + "/>"
        else:
            extra += "".join(f"<{k}>{v}</{k}>" for k, v in attrs.items())
    return extra


def format_sen(
    ipoc: int,
    ak_rad: np.ndarray,
    sen_type: str = "ImFree",
    outputs: dict[str, dict[str, str]] | str | None = None,
) -> bytes:
    """Our answer: ``<Sen Type=..>`` with ``<AK>`` (degrees), extra tags, the echoed IPOC.

    ``outputs`` maps a tag to its attributes (``{"Out": {"O1": "1"}}``) or, under the key
    ``""``, plain text tags (``{"": {"Finished": "1"}}`` gives ``<Finished>1</Finished>``);
    or it is that text already (``outputs_text``: the streamer formats each layout once).
    """
    extra = outputs if isinstance(outputs, str) else outputs_text(outputs)
    return (
        f'<Sen Type="{sen_type}"><AK {_axes_attrs(ak_rad)}/>{extra}<IPOC>{int(ipoc)}</IPOC></Sen>'
    ).encode()


def format_rob(ipoc: int, aipos_rad: np.ndarray, aspos_rad: np.ndarray, delay: int) -> bytes:
    """A controller packet (for the simulator), in the layout real controllers send."""
    return (
        '<Rob TYPE="KUKA">'
        '<RIst X="0.0" Y="0.0" Z="0.0" A="0.0" B="0.0" C="0.0"/>'
        '<RSol X="0.0" Y="0.0" Z="0.0" A="0.0" B="0.0" C="0.0"/>'
        f"<AIPos {_axes_attrs(aipos_rad)}/><ASPos {_axes_attrs(aspos_rad)}/>"
        f'<Delay D="{int(delay)}"/><IPOC>{int(ipoc)}</IPOC></Rob>'
    ).encode()


def parse_sen(data: bytes) -> SenPacket:
    """Parse our answer as the controller does (for the simulator and the tests)."""
    root = _root(data, "Sen")
    ak = _values(root, "AK", _AXES, True)
    outputs = {}
    for el in root:
        if el.tag in ("AK", "IPOC"):
            continue
        if el.attrib:
            outputs.update({f"{el.tag}.{k}": v for k, v in el.attrib.items()})
        else:
            outputs[el.tag] = (el.text or "").strip()
    return SenPacket(_int_text(root, "IPOC"), np.radians(ak), outputs)
