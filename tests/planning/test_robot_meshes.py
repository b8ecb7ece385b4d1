"""The KR 16-2 link hulls are package data, with their licence, identical to the source."""

from __future__ import annotations

import hashlib
from importlib import resources
from pathlib import Path

import pytest
import trimesh

from planning.robot import load_robot

LINKS = ("base_link", "link_1", "link_2", "link_3", "link_4", "link_5", "link_6")


def _packaged() -> Path:
    return Path(str(resources.files("planning.robot").joinpath("meshes", "kr16_2")))


def test_every_link_uses_its_packaged_convex_hull() -> None:
    robot = load_robot("kr16_2")
    shapes = {s.link: s for s in robot.collision_shapes}
    assert set(shapes) == set(LINKS)
    for link, s in shapes.items():
        assert s.kind == "mesh" and s.mesh_path == _packaged() / f"{link}.stl"
        mesh = trimesh.load(s.mesh_path, force="mesh")
        assert mesh.is_watertight and mesh.is_convex
    assert "Apache License" in (_packaged() / "LICENSE.txt").read_text()


@pytest.mark.shared_data
def test_packaged_meshes_equal_the_reference_data(shared_data: Path) -> None:
    src = shared_data / "robots" / "kuka_kr16_2"
    for name in [f"collision/{n}.stl" for n in LINKS] + ["LICENSE.txt"]:
        ours = _packaged() / Path(name).name
        assert (
            hashlib.sha256(ours.read_bytes()).digest()
            == hashlib.sha256((src / name).read_bytes()).digest()
        ), name
