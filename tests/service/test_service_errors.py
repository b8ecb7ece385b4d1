"""Error messages: union members resolved from `kind` and the keys present, no library text."""

from __future__ import annotations

from typing import Any

import pytest


@pytest.mark.parametrize(
    ("part", "detail", "locs"),
    [
        (
            {"part_id": "bad"},
            "kind='inspection': body.part.part_id: String should match pattern",
            [["body", "inspection", "part", "StoredPartRef", "part_id"]],
        ),
        (
            {"demo": "bike"},
            "kind='inspection': body.part.demo: Input should be 'bicycle-frame'",
            [["body", "inspection", "part", "DemoPartRef", "demo"]],
        ),
        (
            {},
            "kind='inspection': body.part: give the keys of exactly one of DemoPartRef (demo) "
            "| StoredPartRef (part_id)",
            [
                ["body", "inspection", "part", "DemoPartRef", "demo"],
                ["body", "inspection", "part", "StoredPartRef", "part_id"],
            ],
        ),
    ],
)
def test_part_union_errors_name_the_member_meant(
    client: Any, part: dict[str, Any], detail: str, locs: list[list[str]]
) -> None:
    r = client.post("/v1/jobs", json={"kind": "inspection", "part": part})
    assert r.status_code == 422
    problem = r.json()
    assert problem["detail"].startswith(detail), problem["detail"]
    assert [e["loc"] for e in problem["errors"]] == locs
    assert "and 2 more" not in problem["detail"]


def test_obj_with_a_face_past_the_vertices_gets_a_plain_message(client: Any) -> None:
    obj = b"v 0 0 0\nv 0.1 0 0\nv 0 0.1 0\nf 1 2 3\nf 1 2 99\n"
    r = client.post("/v1/parts", files={"file": ("bad.obj", obj)}, data={"units": "m"})
    assert r.status_code == 422, r.text
    detail = r.json()["detail"]
    assert "99" in detail and "3 vertices" in detail
    for leak in ("IndexError", "index 98 is out of bounds", "numpy", "Traceback"):
        assert leak not in detail
