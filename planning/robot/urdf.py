"""Minimal URDF reader for serial arms: the joint chain and per-link collision primitives.

Only what thermoplan's kinematics needs: revolute joints with a principal (+-x/y/z) axis and
origins without rotation, one fixed joint to the flange, and box / cylinder / sphere collision
elements. Anything else is rejected with a RobotError rather than silently mis-modelled.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from planning.errors import RobotError

__all__ = ["CollisionShape", "RevoluteJoint", "UrdfChain", "read_urdf"]


@dataclass(frozen=True, eq=False)
class RevoluteJoint:
    """One revolute joint: ``origin`` (3,) m in the parent link, principal axis and sign."""

    name: str
    parent: str
    child: str
    origin: np.ndarray
    axis_index: int  # 0, 1, 2 for x, y, z
    axis_sign: float  # +1 or -1
    lower: float
    upper: float
    velocity: float


@dataclass(frozen=True, eq=False)
class CollisionShape:
    """A collision primitive of a link.

    ``kind`` is "box" (params = sx, sy, sz), "cylinder" (radius, length; along local z),
    "sphere" (radius,) or "mesh" (params = the scale sx, sy, sz; ``mesh_path`` the file,
    resolved against the URDF's folder); ``link_from_shape`` (4, 4) its pose in the link frame.
    """

    link: str
    name: str
    kind: str
    params: tuple[float, ...]
    link_from_shape: np.ndarray
    mesh_path: Path | None = None


@dataclass(frozen=True, eq=False)
class UrdfChain:
    name: str
    base_link: str
    links: tuple[str, ...]  # base_link, link_1..link_n
    joints: tuple[RevoluteJoint, ...]
    flange_link: str
    flange_origin: np.ndarray  # (3,) m in the last moving link
    shapes: tuple[CollisionShape, ...]


def _vec(text: str | None, default: str = "0 0 0") -> np.ndarray:
    return np.array([float(v) for v in (text or default).split()], dtype=np.float64)


def _rpy_matrix(rpy: np.ndarray) -> np.ndarray:
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return rz @ ry @ rx


def _origin(el: ET.Element | None) -> tuple[np.ndarray, np.ndarray]:
    if el is None:
        return np.zeros(3), np.zeros(3)
    return _vec(el.get("xyz")), _vec(el.get("rpy"))


def _shapes(link: ET.Element, folder: Path) -> list[CollisionShape]:
    out = []
    lname = link.get("name", "")
    for i, col in enumerate(link.findall("collision")):
        xyz, rpy = _origin(col.find("origin"))
        T = np.eye(4)
        T[:3, :3] = _rpy_matrix(rpy)
        T[:3, 3] = xyz
        geom = col.find("geometry")
        g = None if geom is None else next(iter(geom), None)
        if g is None:
            raise RobotError(f"URDF link {lname!r}: collision element without geometry")
        if g.tag == "box":
            params = tuple(_vec(g.get("size")).tolist())
        elif g.tag == "cylinder":
            params = (float(g.get("radius", "nan")), float(g.get("length", "nan")))
        elif g.tag == "sphere":
            params = (float(g.get("radius", "nan")),)
        elif g.tag == "mesh":
            params = tuple(_vec(g.get("scale"), "1 1 1").tolist())
            mesh = folder / g.get("filename", "")
            if not mesh.is_file():
                raise RobotError(f"URDF link {lname!r}: mesh file {mesh} not found")
        else:
            raise RobotError(
                f"URDF link {lname!r}: geometry {g.tag!r} unsupported (box, cylinder, sphere, mesh)"
            )
        name = col.get("name") or f"{lname}_{i}"
        out.append(CollisionShape(lname, name, g.tag, params, T, mesh if g.tag == "mesh" else None))
    return out


def _revolute(j: ET.Element) -> RevoluteJoint:
    name = j.get("name", "")
    xyz, rpy = _origin(j.find("origin"))
    if np.any(np.abs(rpy) > 1e-12):
        raise RobotError(f"URDF joint {name!r}: origin rotation unsupported, rpy must be 0")
    axis_el = j.find("axis")
    axis = _vec(axis_el.get("xyz") if axis_el is not None else None, "1 0 0")
    idx = int(np.argmax(np.abs(axis)))
    if abs(abs(axis[idx]) - 1.0) > 1e-12 or np.sum(np.abs(axis)) - abs(axis[idx]) > 1e-12:
        raise RobotError(f"URDF joint {name!r}: axis {axis.tolist()} must be +-x, +-y or +-z")
    lim = j.find("limit")
    if lim is None:
        raise RobotError(f"URDF joint {name!r}: revolute joint without <limit>")
    parent, child = j.find("parent"), j.find("child")
    return RevoluteJoint(
        name=name,
        parent=parent.get("link", "") if parent is not None else "",
        child=child.get("link", "") if child is not None else "",
        origin=xyz,
        axis_index=idx,
        axis_sign=float(np.sign(axis[idx])),
        lower=float(lim.get("lower", "nan")),
        upper=float(lim.get("upper", "nan")),
        velocity=float(lim.get("velocity", "nan")),
    )


def read_urdf(path: str | Path) -> UrdfChain:
    """Parse a serial-arm URDF; the chain runs from the root link to a fixed ``flange`` link."""
    root = ET.parse(path).getroot()
    joints = root.findall("joint")
    by_parent = {}
    children = set()
    for j in joints:
        p, c = j.find("parent"), j.find("child")
        if p is None or c is None:
            raise RobotError(f"URDF joint {j.get('name')!r}: needs <parent> and <child>")
        by_parent[p.get("link")] = j
        children.add(c.get("link"))
    roots = [ln.get("name") for ln in root.findall("link") if ln.get("name") not in children]
    if len(roots) != 1:
        raise RobotError(f"URDF {path}: expected one root link, found {roots}")
    base = str(roots[0])
    links, revs, link = [base], [], base
    flange_origin = None
    while link in by_parent:
        j = by_parent[link]
        child = str(j.find("child").get("link"))  # type: ignore[union-attr]
        if j.get("type") in ("revolute", "continuous"):
            revs.append(_revolute(j))
            links.append(child)
        elif j.get("type") == "fixed":
            xyz, rpy = _origin(j.find("origin"))
            if np.any(np.abs(rpy) > 1e-12):
                raise RobotError(f"URDF fixed joint {j.get('name')!r}: rpy must be 0")
            flange_origin = xyz
            flange = child
        else:
            raise RobotError(f"URDF joint {j.get('name')!r}: type {j.get('type')!r} unsupported")
        link = child
    if flange_origin is None:
        raise RobotError(f"URDF {path}: no fixed joint to a flange link at the end of the chain")
    folder = Path(path).parent
    shapes = [s for ln in root.findall("link") for s in _shapes(ln, folder)]
    return UrdfChain(
        name=root.get("name", ""),
        base_link=base,
        links=tuple(links),
        joints=tuple(revs),
        flange_link=flange,
        flange_origin=flange_origin,
        shapes=tuple(shapes),
    )
