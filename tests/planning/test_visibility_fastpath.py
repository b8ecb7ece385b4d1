"""The compiled visibility path against the NumPy reference and a brute-force oracle."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
import trimesh

from api_schemas.coverage import VisibilityOptionsModel
from planning.camera import Camera, look_at
from planning.emissivity import CosineFit, TableModel
from planning.visibility import OcclusionScene, compute_visibility
from planning.visibility.visibility import _angles_and_emissivity


def _scene(rng: np.random.Generator) -> tuple[trimesh.Trimesh, list[trimesh.Trimesh], np.ndarray]:
    """A sphere + box part (self-occlusion), two occluder boxes, 30 random views at 0.5 m."""
    parts = [trimesh.creation.icosphere(subdivisions=4, radius=0.1)]
    parts.append(trimesh.creation.box([0.06, 0.06, 0.3]))
    mesh = trimesh.util.concatenate(parts)
    assert isinstance(mesh, trimesh.Trimesh)
    occ = [trimesh.creation.box([0.03, 0.03, 0.03]), trimesh.creation.box([0.02, 0.2, 0.02])]
    occ[0].apply_translation([0.0, 0.0, 0.3])
    occ[1].apply_translation([0.25, 0.0, 0.0])
    dirs = rng.normal(size=(30, 3))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    poses = look_at(0.5 * dirs, rng.normal(scale=0.03, size=(30, 3)))
    return mesh, occ, poses


def _same_csc(a: sp.csc_matrix, b: sp.csc_matrix) -> None:
    assert a.shape == b.shape
    np.testing.assert_array_equal(a.indptr, b.indptr)
    np.testing.assert_array_equal(a.indices, b.indices)
    # the NumPy path sums dot products with einsum, the kernel term by term: last-bit
    # differences in cos(incidence), ~2e-15 in the angle and the emissivity
    np.testing.assert_allclose(a.data, b.data, rtol=0.0, atol=1e-12)


@pytest.mark.parametrize(
    "model",
    [CosineFit(), TableModel((0.0, 0.5, 1.0), (0.9, 0.8, 0.0))],  # fast formula / generic call
    ids=["cosine_fit", "table"],
)
def test_fast_path_gives_the_reference_matrices_exactly(
    rng: np.random.Generator, model: object
) -> None:
    mesh, occ, poses = _scene(rng)
    scene = OcclusionScene(mesh, occ)
    lim = np.deg2rad(80.0)  # wide: the table model reaches 0 before it, so some pairs drop
    ref = compute_visibility(
        mesh, poses, Camera(), model, scene=scene,  # type: ignore[arg-type]
        options=VisibilityOptionsModel(use_compiled=False, max_incidence_rad=lim),
    )  # fmt: skip
    # a ray buffer of one pose's worth of points: every buffer holds few poses, many refills
    fast = compute_visibility(
        mesh, poses, Camera(), model, scene=scene,  # type: ignore[arg-type]
        options=VisibilityOptionsModel(ray_buffer=1, max_incidence_rad=lim),
    )  # fmt: skip
    assert ref.emissivity.nnz > 3000 and ref.counts["facing"] > ref.counts["unoccluded"]
    if isinstance(model, TableModel):  # zero at 1 rad: pairs beyond are dropped
        assert ref.counts["unoccluded"] > ref.emissivity.nnz
    # same tests in float64, same float32 rays: the same entries, values to 1e-12
    _same_csc(fast.emissivity, ref.emissivity)
    _same_csc(fast.incidence_rad, ref.incidence_rad)
    for key in ("facing", "unoccluded", "positive_emissivity"):
        assert fast.counts[key] == ref.counts[key]
    assert fast.n_rays == ref.n_rays


def test_cluster_culling_is_conservative_against_brute_force(rng: np.random.Generator) -> None:
    mesh, _, poses = _scene(rng)
    cam = Camera()
    opts = VisibilityOptionsModel(max_incidence_rad=np.deg2rad(70.0))
    far = trimesh.creation.box(extents=[1e-3] * 3)
    far.apply_translation([50, 50, 50])  # blocks nothing: all pairs passing the view tests
    fast = compute_visibility(mesh, poses, cam, scene=OcclusionScene(far), options=opts)
    got = set(zip(*fast.emissivity.nonzero(), strict=True))
    # brute force: every point against every pose, no clusters
    c, n = mesh.triangles_center, mesh.face_normals
    want = set()
    for j, T in enumerate(poses):
        rel = c - T[:3, 3]
        rng_m = np.linalg.norm(rel, axis=1)
        cos_i = -np.einsum("ij,ij->i", n, rel) / rng_m
        ok = cam.in_view(rel @ T[:3, :3]) & (cos_i >= np.cos(opts.max_incidence_rad))
        ok &= cam.pixel_footprint_m(rng_m, cos_i) <= cam.max_pixel_footprint_m
        want |= {(int(i), j) for i in np.flatnonzero(ok)}
    assert len(want) > 5000
    # different summation order (matmul vs explicit sums): a band-edge pair may flip
    assert len(got ^ want) <= 2


def test_in_place_cosine_fit_is_bit_identical_to_the_model() -> None:
    # angles across the fit's cut-off (81.3 deg) and more than one evaluation block
    model = CosineFit()
    cos_inc = np.cos(np.linspace(0.0, np.pi / 2, 70_001))
    a, eps = _angles_and_emissivity(cos_inc, model)
    np.testing.assert_array_equal(a, np.arccos(cos_inc))
    np.testing.assert_array_equal(eps, model(np.arccos(cos_inc)))
    assert np.sum(eps == 0.0) > 1000 and eps[0] == pytest.approx(0.85, abs=1e-15)

    class Halved(CosineFit):  # a subclass overriding __call__ takes the generic call
        def __call__(self, theta_rad: np.ndarray) -> np.ndarray:
            return 0.5 * super().__call__(theta_rad)

    _, half = _angles_and_emissivity(cos_inc, Halved())
    np.testing.assert_array_equal(half, 0.5 * eps)
