"""Visibility: analytic cases and an independent numpy Möller–Trumbore re-check of the rays."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from api_schemas.coverage import VisibilityOptionsModel
from planning.camera import Camera, look_at
from planning.emissivity import CosineFit, FresnelDielectric
from planning.visibility import (
    OcclusionScene,
    compute_visibility,
    visibility_matrix,
)
from tests.planning.ray_oracle import segment_blocked


def _plate(n_sub: int = 4) -> trimesh.Trimesh:
    m = trimesh.creation.box(extents=[0.3, 0.2, 0.003])
    for _ in range(n_sub):
        m = m.subdivide()
    return m


def test_plate_head_on_sees_top_at_normal_emissivity() -> None:
    m = _plate()
    cam = Camera()
    T = look_at(np.array([0, 0, 0.5]), np.zeros(3))
    vis = compute_visibility(m, T[None], cam, CosineFit())
    E = vis.emissivity.toarray()[:, 0]
    top = m.face_normals[:, 2] > 0.99
    assert np.all(E[top] > 0) and np.all(E[~top] == 0)
    # each face at its own incidence angle, by hand from the geometry
    c = m.triangles_center[top]
    rel = np.array([0, 0, 0.5]) - c
    theta = np.arccos(rel[:, 2] / np.linalg.norm(rel, axis=1))
    np.testing.assert_allclose(E[top], CosineFit()(theta), rtol=1e-9)
    # the face nearest the optical axis is at the normal emissivity
    centre = np.argmin(np.linalg.norm(m.triangles_center[:, :2], axis=1) + 10 * (~top))
    assert E[centre] == pytest.approx(0.85, abs=2e-4)
    A = vis.incidence_rad.toarray()[:, 0]
    np.testing.assert_allclose(A[top], theta, atol=1e-9)


def test_occluder_casts_the_analytic_shadow() -> None:
    m = _plate(5)
    occ = trimesh.creation.box(extents=[0.05, 0.05, 0.01])
    occ.apply_translation([0.04, 0.0, 0.25])  # halfway between camera and plate
    T = look_at(np.array([0, 0, 0.5]), np.zeros(3))
    vis = compute_visibility(m, T[None], Camera(), occluders=[occ])
    seen = vis.emissivity.toarray()[:, 0] > 0
    top = m.face_normals[:, 2] > 0.99
    # central projection of the occluder's upper face (z = 0.255) from the eye onto z = 0.0015
    c = m.triangles_center
    scale = (0.5 - 0.255) / (0.5 - 0.0015)
    sx, sy = c[:, 0] * scale, c[:, 1] * scale
    shadow = (np.abs(sx - 0.04) < 0.025) & (np.abs(sy) < 0.025)
    margin = (np.abs(np.abs(sx - 0.04) - 0.025) < 3e-3) | (np.abs(np.abs(sy) - 0.025) < 3e-3)
    assert shadow[top].sum() > 20
    assert not np.any(seen & top & shadow & ~margin)
    assert np.all(seen[top & ~shadow & ~margin])


def test_limits_incidence_depth_and_pixel_footprint() -> None:
    sphere = trimesh.creation.icosphere(subdivisions=4, radius=0.1)
    T = look_at(np.array([0, 0, 0.6]), np.zeros(3))
    lim = np.deg2rad(40.0)
    vis = compute_visibility(
        sphere, T[None], Camera(), options=VisibilityOptionsModel(max_incidence_rad=lim)
    )
    A = vis.incidence_rad.data
    assert A.max() <= lim + 1e-12 and A.max() > lim - np.deg2rad(3)
    # a pixel footprint limit finer than the camera resolves at 0.5 m drops everything
    vis2 = compute_visibility(sphere, T[None], Camera(max_pixel_footprint_m=1e-4))
    assert vis2.emissivity.nnz == 0
    # out of the depth band (camera 0.25 m from the surface) nothing is seen
    T3 = look_at(np.array([0, 0, 0.35]), np.zeros(3))
    assert compute_visibility(sphere, T3[None], Camera()).emissivity.nnz == 0


def test_independent_recheck_of_claimed_pairs(rng: np.random.Generator) -> None:
    # a scene with self-occlusion: a torus-like ring of boxes around a sphere, random views
    parts = [trimesh.creation.icosphere(subdivisions=3, radius=0.08)]
    for k in range(6):
        b = trimesh.creation.box(extents=[0.04, 0.04, 0.25])
        a = 2 * np.pi * k / 6
        b.apply_translation([0.15 * np.cos(a), 0.15 * np.sin(a), 0.0])
        parts.append(b)
    mesh = trimesh.util.concatenate(parts)
    dirs = rng.normal(size=(12, 3))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    eyes = 0.55 * dirs
    poses = look_at(eyes, np.zeros((12, 3)))
    opts = VisibilityOptionsModel(max_incidence_rad=np.deg2rad(80))
    vis = compute_visibility(mesh, poses, Camera(), FresnelDielectric(), options=opts)
    # the same filters with a scene that blocks nothing: all candidate pairs before occlusion
    far = trimesh.creation.box(extents=[1e-3] * 3)
    far.apply_translation([50, 50, 50])
    free = compute_visibility(
        mesh, poses, Camera(), FresnelDielectric(), options=opts, scene=OcclusionScene(far)
    )
    seen = vis.emissivity.tocoo()
    cand = free.emissivity.tocoo()
    seen_set = set(zip(seen.row.tolist(), seen.col.tolist(), strict=True))
    assert seen_set <= set(zip(cand.row.tolist(), cand.col.tolist(), strict=True))
    hidden = [(r, c) for r, c in zip(cand.row, cand.col, strict=True) if (r, c) not in seen_set]
    assert len(seen_set) > 200 and len(hidden) > 100
    tris = mesh.triangles
    centres = mesh.triangles_center
    pick_seen = rng.choice(len(seen.row), size=150, replace=False)
    for k in pick_seen:
        r, c = seen.row[k], seen.col[k]
        assert not segment_blocked(eyes[c], centres[r], tris, tol=1e-4 * 0.55 + 2e-4)
    for k in rng.choice(len(hidden), size=100, replace=False):
        r, c = hidden[k]
        assert segment_blocked(eyes[c], centres[r], tris, tol=5e-4)
    # the contract wrapper returns the same matrix
    E = visibility_matrix(mesh, poses, Camera(), emissivity_model=FresnelDielectric(), options=opts)
    assert (E != vis.emissivity).nnz == 0


def test_compiled_kernel_matches_the_numpy_reference(rng: np.random.Generator) -> None:
    mesh = trimesh.util.concatenate(
        [trimesh.creation.icosphere(subdivisions=3, radius=0.1), trimesh.creation.box([0.05] * 3)]
    )
    dirs = rng.normal(size=(20, 3))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    poses = look_at(0.5 * dirs, rng.normal(scale=0.03, size=(20, 3)))
    fast = compute_visibility(
        mesh, poses, Camera(), options=VisibilityOptionsModel(use_compiled=True)
    )
    ref = compute_visibility(
        mesh, poses, Camera(), options=VisibilityOptionsModel(use_compiled=False)
    )
    assert fast.emissivity.nnz > 500
    diff = abs(fast.emissivity - ref.emissivity)
    assert np.sum(diff.data > 1e-9) <= 2  # only a pair at a band edge may flip by rounding
    both = (fast.emissivity.multiply(ref.emissivity) != 0).nnz
    assert both >= ref.emissivity.nnz - 2
    np.testing.assert_allclose(
        fast.emissivity.multiply(ref.emissivity != 0).toarray(),
        ref.emissivity.multiply(fast.emissivity != 0).toarray(),
        atol=1e-12,
    )


def test_lamp_footprint_limits_what_counts_as_seen() -> None:
    from planning.camera import Lamp

    m = _plate(5)
    lamp = Lamp(sigma_along_rad=np.deg2rad(6.0), sigma_across_rad=np.deg2rad(4.0))
    T = look_at(np.array([0, 0, 0.5]), np.zeros(3))
    opts = VisibilityOptionsModel(min_relative_irradiance=0.5)
    vis = compute_visibility(m, T[None], Camera(), lamp=lamp, options=opts)
    seen = vis.emissivity.toarray()[:, 0] > 0
    top = m.face_normals[:, 2] > 0.99
    pc = (m.triangles_center - T[:3, 3]) @ T[:3, :3]
    irr = lamp.relative_irradiance(pc, m.face_normals @ T[:3, :3])
    assert 10 < seen.sum() < top.sum()
    np.testing.assert_array_equal(seen, top & (irr >= 0.5))
