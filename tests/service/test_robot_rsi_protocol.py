"""RSI XML packets: the controller's <Rob> as real controllers send it, our <Sen> answer."""

from __future__ import annotations

import numpy as np
import pytest

from service.robot.rsi_xml import (
    MalformedPacket,
    format_rob,
    format_sen,
    parse_rob,
    parse_sen,
)

# A KR C4 packet as printed in KUKA's RSI 3.x examples (attribute names and case as sent).
REAL = b"""<Rob TYPE="KUKA">
<RIst X="445.0" Y="-12.5" Z="890.0" A="180.0" B="0.0" C="180.0"/>
<RSol X="445.0" Y="-12.5" Z="890.0" A="180.0" B="0.0" C="180.0"/>
<AIPos A1="10.0" A2="-90.0" A3="90.0" A4="0.0" A5="45.5" A6="-180.0"/>
<ASPos A1="10.5" A2="-90.0" A3="90.0" A4="0.0" A5="45.5" A6="-180.0"/>
<Delay D="3"/>
<IPOC>123645634563</IPOC>
</Rob>"""


def test_parse_real_controller_packet() -> None:
    p = parse_rob(REAL)
    assert p.ipoc == 123645634563
    assert p.delay == 3
    np.testing.assert_allclose(np.degrees(p.aipos_rad), [10, -90, 90, 0, 45.5, -180])
    np.testing.assert_allclose(np.degrees(p.aspos_rad), [10.5, -90, 90, 0, 45.5, -180])
    assert p.rist is not None and p.rist[1] == -12.5
    assert p.rsol is not None and p.rsol[0] == 445.0


def test_optional_elements_may_be_absent() -> None:
    p = parse_rob(b'<Rob TYPE="KUKA"><AIPos A1="1" A2="2" A3="3" A4="4" A5="5" A6="6"/>'
                  b"<IPOC>12</IPOC></Rob>")  # fmt: skip
    assert p.rist is None and p.delay == 0
    np.testing.assert_allclose(p.aspos_rad, p.aipos_rad)


def test_sen_answer_layout() -> None:
    ak = np.radians([0.5, -1.25, 0, 0, 0, 90.0])
    data = format_sen(42, ak, "ImFree", {"Out": {"O1": "1", "O2": "0"}, "": {"Finished": "1"}})
    text = data.decode()
    assert text.startswith('<Sen Type="ImFree"><AK A1="0.500000" A2="-1.250000"')
    assert 'A6="90.000000"' in text
    assert '<Out O1="1" O2="0"/>' in text and "<Finished>1</Finished>" in text
    assert text.endswith("<IPOC>42</IPOC></Sen>")
    back = parse_sen(data)
    assert back.ipoc == 42
    np.testing.assert_allclose(back.ak_rad, ak, atol=1e-8)
    assert back.outputs == {"Out.O1": "1", "Out.O2": "0", "Finished": "1"}


def test_rob_round_trip() -> None:
    q = np.array([0.1, -1.9, 1.4, 0.0, 1.05, -3.0])
    p = parse_rob(format_rob(4208175, q, q + 0.001, 7))
    assert (p.ipoc, p.delay) == (4208175, 7)
    np.testing.assert_allclose(p.aipos_rad, q, atol=1e-7)  # 1e-6 deg resolution
    np.testing.assert_allclose(p.aspos_rad, q + 0.001, atol=1e-7)


@pytest.mark.parametrize(
    ("data", "why"),
    [
        (b"<Rob TYPE='KUKA'><AIPos A1=", "not well-formed"),
        (b"<Sen><IPOC>1</IPOC></Sen>", "expected <Rob>"),
        (b"<Rob><IPOC>1</IPOC></Rob>", "<AIPos> missing"),
        (b'<Rob><AIPos A1="1" A2="2" A3="3" A4="4" A5="5"/><IPOC>1</IPOC></Rob>', "A6"),
        (
            b'<Rob><AIPos A1="nan" A2="2" A3="3" A4="4" A5="5" A6="6"/><IPOC>1</IPOC></Rob>',
            "not finite",
        ),
        (
            b'<Rob><AIPos A1="x" A2="2" A3="3" A4="4" A5="5" A6="6"/><IPOC>1</IPOC></Rob>',
            "not a number",
        ),
        (
            b'<Rob><AIPos A1="1" A2="2" A3="3" A4="4" A5="5" A6="6"/><IPOC>a</IPOC></Rob>',
            "not an integer",
        ),
        (b'<Rob><AIPos A1="1" A2="2" A3="3" A4="4" A5="5" A6="6"/></Rob>', "<IPOC> missing"),
        (b'<!DOCTYPE r [<!ENTITY a "aaaa">]><Rob>&a;</Rob>', "DTD"),
        (b"<Rob>" + b" " * 5000 + b"</Rob>", "exceeds"),
    ],
)
def test_malformed_packets_are_rejected_with_the_reason(data: bytes, why: str) -> None:
    with pytest.raises(MalformedPacket, match=why):
        parse_rob(data)
