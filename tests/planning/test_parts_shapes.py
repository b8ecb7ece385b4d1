"""Demo parts: the bicycle frame's geometry and labels, plate and tube against analytic areas."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planning.errors import PartError
from planning.parts import BICYCLE_LABELS, bicycle_frame, frame_tubes, plate, tube, validate_mesh

# Table 2 of the paper (mm); the BB shell value is the module's documented choice.
TABLE2_MM = {
    "head_tube": 4.05,
    "top_tube": 2.21,
    "down_tube": 2.05,
    "seat_tube": 2.64,
    "chain_stay_left": 3.61,
    "chain_stay_right": 3.61,
    "seat_stay_left": 3.61,
    "seat_stay_right": 3.61,
    "bottom_bracket_shell": 4.05,
}


def _cylinder_sdf(points: np.ndarray, a: np.ndarray, b: np.ndarray, r: float) -> np.ndarray:
    """Signed distance (n,) of points (n, 3) to the solid capped cylinder a-b of radius r."""
    d = b - a
    length = float(np.linalg.norm(d))
    s = (points - a) @ (d / length)
    rho = np.linalg.norm(points - a - s[:, None] * (d / length), axis=1)
    dx, dy = rho - r, np.abs(s - length / 2) - length / 2
    return np.minimum(np.maximum(dx, dy), 0.0) + np.hypot(np.maximum(dx, 0), np.maximum(dy, 0))


def _sagitta(r: float, h: float = 0.005) -> float:
    """How far a facet of the inscribed polygon lies inside the circle of radius r."""
    return r * (1 - math.cos(math.pi / max(12, math.ceil(2 * math.pi * r / h))))


def _segment_distance(points: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance of points (n, 3) to the segment a-b, and the axial parameter in [0, 1]."""
    d = b - a
    t = np.clip((points - a) @ d / (d @ d), 0.0, 1.0)
    return np.linalg.norm(points - (a + t[:, None] * d), axis=1)


@pytest.fixture(scope="module")
def frame():
    return bicycle_frame()


def test_frame_is_a_closed_outward_solid(frame) -> None:
    mesh = frame.mesh
    assert mesh.is_watertight
    assert mesh.is_winding_consistent
    assert mesh.body_count == 1
    assert mesh.volume > 0
    # A diamond frame has three holes (front triangle, left and right rear triangles).
    assert mesh.euler_number == 2 - 2 * 3
    assert validate_mesh(mesh, "m") == []


def test_frame_element_count_near_the_paper(frame) -> None:
    # The paper's frame mesh had 28,623 elements at ~5 mm; stay within +-15 %.
    assert 0.85 * 28_623 <= frame.n_faces <= 1.15 * 28_623
    edges = frame.mesh.edges_unique_length
    assert 0.004 < float(np.median(edges)) < 0.006


def test_frame_part_frame_and_dimensions(frame) -> None:
    lo, hi = frame.bounds
    # Origin at the BB centre: the shell (dia 50 mm) reaches z = -25 mm, nothing lower.
    assert lo[2] == pytest.approx(-0.025, abs=1e-6)
    # x forward: the head tube is at +x (~0.45 m), the rear axle at -0.40 m.
    assert 0.40 < hi[0] < 0.50 and -0.43 < lo[0] < -0.40
    # Symmetric about the frame plane x-z.
    assert hi[1] == pytest.approx(-lo[1], abs=1e-9)
    np.testing.assert_allclose(
        np.sort(frame.mesh.vertices[:, 1]), np.sort(-frame.mesh.vertices[:, 1]), atol=1e-9
    )
    tubes = {t.name: t for t in frame_tubes()}
    st = tubes["seat_tube"]
    assert st.length_m == pytest.approx(0.54)
    angle = math.degrees(math.atan2(st.end[2], -st.end[0]))
    assert angle == pytest.approx(73.5)
    ht = tubes["head_tube"]
    assert ht.length_m == pytest.approx(0.15)
    assert ht.end == pytest.approx((0.385, 0.0, 0.555))
    cs = tubes["chain_stay_left"]
    axle = np.array(cs.end)
    assert np.hypot(axle[0], axle[2]) == pytest.approx(0.41)  # BB centre to axle
    assert axle[2] == pytest.approx(0.07)  # BB drop
    for t in tubes.values():
        assert 0.016 - 1e-12 <= 2 * t.radius_m <= 0.050 + 1e-12


def test_every_label_present_with_its_wall(frame) -> None:
    assert frame.label_names == BICYCLE_LABELS
    counts = np.bincount(frame.face_labels, minlength=len(BICYCLE_LABELS))
    assert (counts > 500).all()
    for name, mm in TABLE2_MM.items():
        thick = frame.face_thickness_m[frame.faces_of(name)]
        np.testing.assert_allclose(thick, mm * 1e-3, rtol=1e-12)


def test_labels_match_geometry(frame, rng: np.random.Generator) -> None:
    """A sampled face lies on its labelled tube: distance to that axis = radius."""
    centres = frame.mesh.triangles_center
    tubes = frame_tubes()
    hits = 0
    for label, t in enumerate(tubes):
        idx = frame.faces_of(t.name)
        sample = rng.choice(idx, size=min(200, len(idx)), replace=False)
        a, b = np.array(t.start), np.array(t.end)
        d = b - a
        s = (centres[sample] - a) @ d / (d @ d)
        side = sample[(s > 1e-6) & (s < 1.0 - 1e-6)]  # lateral faces, not end caps
        dist = _segment_distance(centres[side], a, b)
        # Face centroids of an inscribed polygon sit slightly inside the circle.
        assert np.all(np.abs(dist - t.radius_m) <= _sagitta(t.radius_m) + 1e-6), t.name
        hits += len(side)
        # And no other tube claims that surface more closely (labels are not swapped).
        for other in tubes:
            if other.name == t.name:
                continue
            sdf = _cylinder_sdf(
                centres[side], np.array(other.start), np.array(other.end), other.radius_m
            )
            assert np.all(sdf >= -_sagitta(other.radius_m) - 1e-6), (t.name, other.name)
        assert label == frame.label_names.index(t.name)
    assert hits > 1000


def test_frame_is_deterministic_fast_and_copied() -> None:
    t0 = time.perf_counter()
    a = bicycle_frame(element_size_m=0.006)
    first = time.perf_counter() - t0
    b = bicycle_frame(element_size_m=0.006)
    assert first < 3.0
    np.testing.assert_array_equal(a.mesh.vertices, b.mesh.vertices)
    np.testing.assert_array_equal(a.mesh.faces, b.mesh.faces)
    np.testing.assert_array_equal(a.face_labels, b.face_labels)
    a.mesh.apply_translation((1.0, 0.0, 0.0))  # a caller mutating its copy ...
    c = bicycle_frame(element_size_m=0.006)
    np.testing.assert_array_equal(c.mesh.vertices, b.mesh.vertices)  # ... does not leak
    jittered = bicycle_frame(element_size_m=0.006, seed=3)
    assert jittered.mesh.is_watertight
    assert jittered.area != pytest.approx(b.area, rel=1e-4)
    np.testing.assert_array_equal(
        jittered.mesh.vertices, bicycle_frame(element_size_m=0.006, seed=3).mesh.vertices
    )


def test_frame_element_size_scales_face_count() -> None:
    coarse = bicycle_frame(element_size_m=0.01)
    fine = bicycle_frame(element_size_m=0.005)
    # Faces ~ 2 area / h^2 (right-triangle quads); the coarse mesh keeps >= 12 segments
    # around the thin stays, so halving h gives a bit less than 4x the faces.
    assert 1.0 < fine.n_faces * 0.005**2 / (2 * fine.area) < 1.2
    assert 2.5 < fine.n_faces / coarse.n_faces < 4.4
    assert fine.area == pytest.approx(coarse.area, rel=0.02)
    with pytest.raises(PartError, match=r"element_size_m must be between 0.001 and 0.05 m"):
        bicycle_frame(element_size_m=0.0)


def test_plate_area_normals_and_labels() -> None:
    p = plate(width_m=0.3, height_m=0.2, thickness_m=0.003, element_size_m=0.01)
    assert p.mesh.is_watertight and p.mesh.volume == pytest.approx(0.3 * 0.2 * 0.003)
    assert p.area == pytest.approx(2 * (0.06 + 0.3 * 0.003 + 0.2 * 0.003), rel=1e-12)
    top = p.faces_of("top")
    assert p.face_areas[top].sum() == pytest.approx(0.06, rel=1e-12)
    np.testing.assert_allclose(p.mesh.face_normals[top], [[0, 0, 1]] * len(top), atol=1e-12)
    np.testing.assert_allclose(p.mesh.triangles_center[top][:, 2], 0.0015, atol=1e-15)
    bottom = p.faces_of("bottom")
    np.testing.assert_allclose(p.mesh.face_normals[bottom][:, 2], -1.0, atol=1e-12)
    assert len(top) == 2 * 30 * 20
    np.testing.assert_array_equal(p.face_thickness_m, 0.003)


def test_tube_area_is_the_polygonal_prism() -> None:
    L, r, h = 0.5, 0.02, 0.005
    t = tube(length_m=L, outer_radius_m=r, wall_m=0.002, element_size_m=h)
    n = max(12, math.ceil(2 * math.pi * r / h))
    lateral = n * 2 * r * math.sin(math.pi / n) * L
    caps = 2 * 0.5 * n * r * r * math.sin(2 * math.pi / n)
    assert t.face_areas[t.faces_of("wall")].sum() == pytest.approx(lateral, rel=1e-12)
    assert t.face_areas[t.faces_of("end_cap")].sum() == pytest.approx(caps, rel=1e-12)
    assert t.mesh.volume == pytest.approx(caps / 2 * L, rel=1e-12)
    assert t.mesh.is_watertight and t.mesh.is_winding_consistent
    # Axis x: all lateral vertices at radius r from the x axis.
    v = t.mesh.vertices
    assert np.ptp(v[:, 0]) == pytest.approx(L)
    # And converges to the circle: 1 - lateral / (2 pi r L) = O(1/n^2).
    assert 1 - lateral / (2 * math.pi * r * L) == pytest.approx((math.pi / n) ** 2 / 6, rel=0.01)
    with pytest.raises(PartError, match="wall_m must be smaller than outer_radius_m"):
        tube(outer_radius_m=0.01, wall_m=0.02)


@settings(max_examples=25, deadline=None)
@given(
    w=st.floats(0.02, 0.5),
    hgt=st.floats(0.02, 0.5),
    t=st.floats(0.001, 0.02),
    h=st.floats(0.004, 0.03),
)
def test_plate_property_closed_and_exact(w: float, hgt: float, t: float, h: float) -> None:
    p = plate(width_m=w, height_m=hgt, thickness_m=t, element_size_m=h)
    assert p.mesh.is_watertight and p.mesh.is_winding_consistent
    assert p.area == pytest.approx(2 * (w * hgt + w * t + hgt * t), rel=1e-9)
    assert p.mesh.volume == pytest.approx(w * hgt * t, rel=1e-9)
    assert p.mesh.edges_unique_length.max() <= math.hypot(h, h) + 1e-12


@settings(max_examples=25, deadline=None)
@given(
    L=st.floats(0.05, 1.0),
    r=st.floats(0.005, 0.06),
    h=st.floats(0.003, 0.02),
)
def test_tube_property_closed_and_exact(L: float, r: float, h: float) -> None:
    t = tube(length_m=L, outer_radius_m=r, wall_m=0.5 * r, element_size_m=h)
    n = max(12, math.ceil(2 * math.pi * r / h))
    assert t.mesh.is_watertight and t.mesh.is_winding_consistent and t.mesh.volume > 0
    assert t.mesh.volume == pytest.approx(0.5 * n * r * r * math.sin(2 * math.pi / n) * L, rel=1e-9)
    assert validate_mesh(t.mesh, "m") == []


def test_a_delamination_thins_the_thermal_wall_over_its_disc_only() -> None:
    from planning.errors import PartError
    from planning.parts import Delamination, defect_faces, plate, thermal_thickness_m

    part = plate()  # 0.3 x 0.2 m, 3 mm wall, top face at z = +wall / 2
    top = part.label_names.index("top")
    d = Delamination("top", (0.05, 0.02, float(part.mesh.bounds[1, 2])), 0.015, 1.0e-3)
    mask = defect_faces(part, [d])
    wall = thermal_thickness_m(part, [d])
    centres = part.mesh.triangles_center
    inside = (np.linalg.norm(centres - d.centre_m, axis=1) <= 0.015) & (part.face_labels == top)
    assert np.array_equal(mask, inside) and mask.any()
    assert np.all(wall[mask] == 1.0e-3) and np.array_equal(
        wall[~mask], part.face_thickness_m[~mask]
    )
    # the disc's area is pi r^2 to the mesh's resolution
    assert part.mesh.area_faces[mask].sum() == pytest.approx(np.pi * 0.015**2, rel=0.15)
    with pytest.raises(PartError, match="less than the wall"):
        thermal_thickness_m(part, [Delamination("top", d.centre_m, 0.015, 5e-3)])
    with pytest.raises(PartError, match="label"):
        defect_faces(part, [Delamination("nope", d.centre_m, 0.015, 1e-3)])
