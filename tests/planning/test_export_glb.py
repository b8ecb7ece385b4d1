"""GLB export: read back with trimesh, colours checked against matplotlib's colour map."""

from __future__ import annotations

import io

import matplotlib
import numpy as np
import pytest
import trimesh

from planning.camera import Camera
from planning.errors import PlanningError
from planning.export.glb import ColourScale, face_colours_srgb, part_glb
from planning.parts import plate


def _linear_u8(srgb01: np.ndarray) -> np.ndarray:
    """IEC 61966-2-1 decoding, written out here independently of the exporter."""
    lin = np.where(srgb01 <= 0.04045, srgb01 / 12.92, ((srgb01 + 0.055) / 1.055) ** 2.4)
    return np.round(lin * 255)


def _load(data: bytes) -> trimesh.Scene:
    scene = trimesh.load(io.BytesIO(data), file_type="glb", process=False)
    assert isinstance(scene, trimesh.Scene)
    return scene


@pytest.fixture(scope="module")
def world_plate() -> tuple[trimesh.Trimesh, np.ndarray]:
    mesh = plate(width_m=0.2, height_m=0.1, element_size_m=0.01).mesh.copy()
    T = np.eye(4)
    T[:3, 3] = (0.8, -0.1, 0.55)  # somewhere in a cell's world frame
    mesh.apply_transform(T)
    x = mesh.triangles_center[:, 0]
    values = (x - x.min()) / (x.max() - x.min()) * 0.9  # emissivity-like 0 .. 0.9
    values[::7] = np.nan  # every seventh face unseen
    return mesh, values


def test_face_colours_follow_the_colour_map(
    world_plate: tuple[trimesh.Trimesh, np.ndarray],
) -> None:
    mesh, values = world_plate
    scale = ColourScale("emissivity", cmap="inferno", vmin=0.0, vmax=0.9)
    scene = _load(part_glb(mesh, values, scale))
    part = scene.geometry["part"]
    assert len(part.faces) == len(mesh.faces)
    vc = np.asarray(part.visual.vertex_colors)[np.asarray(part.faces)]  # (F, 3, 4)
    assert np.all(vc == vc[:, :1]), "a face's three vertices must share one colour"
    # positions: face f of the GLB is face f of the input, in the same (world) frame
    assert np.allclose(np.asarray(part.vertices)[np.asarray(part.faces)], mesh.triangles, atol=1e-6)
    cmap = matplotlib.colormaps["inferno"]
    seen = np.flatnonzero(np.isfinite(values))
    for f in seen[:: max(1, len(seen) // 40)]:
        want = _linear_u8(np.round(np.asarray(cmap(values[f] / 0.9)[:3]) * 255) / 255)
        assert np.abs(vc[f, 0, :3].astype(int) - want).max() <= 1, f
    grey = _linear_u8(np.full(3, 128 / 255))
    for f in np.flatnonzero(~np.isfinite(values)):
        assert np.array_equal(vc[f, 0, :3], grey)
    assert np.all(vc[..., 3] == 255)


def test_values_outside_the_range_take_the_end_colours() -> None:
    scale = ColourScale("thickness", cmap="viridis", vmin=2e-3, vmax=4e-3, unit="mm")
    got = face_colours_srgb(np.array([1e-3, 2e-3, 4e-3, 9e-3]), scale)
    lo = np.round(np.asarray(matplotlib.colormaps["viridis"](0.0)) * 255)
    hi = np.round(np.asarray(matplotlib.colormaps["viridis"](1.0)) * 255)
    assert np.array_equal(got[0], lo) and np.array_equal(got[1], lo)
    assert np.array_equal(got[2], hi) and np.array_equal(got[3], hi)


def test_legend_viewpoints_and_path(world_plate: tuple[trimesh.Trimesh, np.ndarray]) -> None:
    mesh, values = world_plate
    cam = Camera()
    poses = []
    for dx in (-0.05, 0.05):
        T = np.eye(4)
        T[:3, :3] = np.diag([1.0, -1.0, -1.0])  # looking straight down
        T[:3, 3] = (0.8 + dx, -0.1, 1.05)
        poses.append(T)
    path = np.array([[0.5, -0.1, 1.2], poses[0][:3, 3], poses[1][:3, 3], [0.5, -0.1, 1.2]])
    scale = ColourScale("thickness", vmin=0.0, vmax=1e-3, unit="mm", display_scale=1e3)
    scene = _load(
        part_glb(
            mesh, values, scale, viewpoints=poses, path_points=path, camera=cam, frustum_depth_m=0.1
        )
    )
    assert set(scene.geometry) == {"part", "viewpoints", "path"}
    legend = scene.metadata["thermoplan"]
    assert legend["quantity"] == "thickness" and legend["unit"] == "mm"
    assert legend["vmin"] == 0.0 and legend["vmax"] == pytest.approx(1.0)
    assert legend["faces"] == len(mesh.faces)
    assert legend["faces_with_value"] == int(np.isfinite(values).sum())
    assert np.allclose(legend["view_direction"], [0, 0, -1])
    stops = np.asarray(legend["stops_srgb"])
    ref = np.round(
        np.asarray(matplotlib.colormaps["viridis"](np.linspace(0, 1, len(stops))))[:, :3] * 255
    )
    assert np.array_equal(stops, ref)
    # frusta: 8 segments each; the corner rays leave the camera centre at the half fields of view
    lines = scene.geometry["viewpoints"]
    segs = np.concatenate([lines.vertices[e.points] for e in lines.entities]).reshape(-1, 2, 3)
    assert len(segs) == 16
    half_x = np.arctan(cam.width_px / 2 * cam.pixel_pitch_m / cam.focal_length_m)
    half_y = np.arctan(cam.height_px / 2 * cam.pixel_pitch_m / cam.focal_length_m)
    for T in poses:
        apex = T[:3, 3]
        rays = [s for s in segs if np.allclose(s[0], apex) or np.allclose(s[1], apex)]
        assert len(rays) == 4
        for s in rays:
            tip = s[1] if np.allclose(s[0], apex) else s[0]
            d = tip - apex
            assert d[2] == pytest.approx(-0.1)
            assert np.arctan(abs(d[0]) / 0.1) == pytest.approx(half_x)
            assert np.arctan(abs(d[1]) / 0.1) == pytest.approx(half_y)
    pts = np.unique(np.asarray(scene.geometry["path"].vertices).round(9), axis=0)
    assert len(pts) == 3 and all(np.isclose(pts, p).all(axis=1).any() for p in path)


def test_bad_input_names_the_argument(world_plate: tuple[trimesh.Trimesh, np.ndarray]) -> None:
    mesh, values = world_plate
    with pytest.raises(PlanningError, match="face_values"):
        part_glb(mesh, values[:-1], ColourScale("e"))
    with pytest.raises(PlanningError, match="cmap"):
        ColourScale("e", cmap="no-such-map")
    with pytest.raises(PlanningError, match="vmin"):
        ColourScale("e", vmin=1.0, vmax=1.0)
    with pytest.raises(PlanningError, match="path_points"):
        part_glb(mesh, values, ColourScale("e"), path_points=np.zeros((1, 3)))


def test_fit_spans_the_finite_values() -> None:
    s = ColourScale.fit(np.array([np.nan, 0.2, 0.7, np.nan]), "e")
    assert (s.vmin, s.vmax) == (0.2, 0.7)
    c = ColourScale.fit(np.array([0.5, 0.5]), "e")
    assert c.vmin < 0.5 < c.vmax


def test_view_direction_follows_the_cameras_or_the_thin_axis() -> None:
    from planning.export.glb import view_direction

    slab = trimesh.creation.box(extents=(0.6, 0.02, 0.4))  # a frame-like part in the x-z plane
    down = np.eye(4)
    down[:3, :3] = np.diag([1.0, -1.0, -1.0])
    tilted = down.copy()
    c, s = np.cos(0.3), np.sin(0.3)
    tilted[:3, :3] = np.array([[1, 0, 0], [0, c, -s], [0, s, c]]) @ down[:3, :3]
    # cameras that agree: their mean axis
    d = view_direction(slab, [down, tilted])
    mean = (down[:3, 2] + tilted[:3, 2]) / np.linalg.norm(down[:3, 2] + tilted[:3, 2])
    assert np.allclose(d, mean)

    def looking(axis: np.ndarray) -> np.ndarray:
        T = np.eye(4)
        z = axis / np.linalg.norm(axis)
        x = np.cross([0.0, 0.0, 1.0], z)
        x /= np.linalg.norm(x)
        T[:3, :3] = np.column_stack([x, np.cross(z, x), z])
        return T

    # from both flanks, two of three from -y looking +y: along +y, 30 deg downward
    views = [
        looking(np.array([0.0, 1.0, 0.0])),
        looking(np.array([0.1, 1.0, 0.0])),
        looking(np.array([0.0, -1.0, 0.0])),
    ]
    d = view_direction(slab, views)
    assert d[1] > 0 and abs(d[0]) < 1e-6
    assert np.degrees(np.arctan2(-d[2], d[1])) == pytest.approx(30.0)
    assert np.isclose(np.linalg.norm(d), 1.0)
