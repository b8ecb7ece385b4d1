"""The wall limits' uncertainty (``service.virtual.verdict.wall_scatter``) on seeded noise of
known sigma: the scatter is estimated as the noise's, a noisy sound wall needs review instead
of being rejected, a wall thinned past its noise is rejected, and a wall lying exactly at its
limit is rejected no more often than the 3-sigma rate allows."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import norm

from api_schemas.verdict import AcceptanceCriteriaModel, LimitsModel
from service.virtual.verdict import WALL_MARGIN_SIGMAS, InspectionMap, evaluate, wall_scatter

NOMINAL = 2e-3
N, PITCH = 70, 0.003  # a 70 x 70 grid of faces 3 mm apart: ~35 within the 10 mm radius


def grid(fraction: np.ndarray, seed: int, sigma: float) -> InspectionMap:
    """The N x N faces with walls ``fraction`` (N, N) x nominal plus Gaussian noise of
    ``sigma`` x nominal (seeded); one region; every face seen and resolved."""
    rng = np.random.default_rng(seed)
    ij = np.indices((N, N)).reshape(2, -1).T * PITCH
    wall = NOMINAL * (fraction.ravel() + sigma * rng.standard_normal(N * N))
    return InspectionMap(
        face_areas_m2=np.full(N * N, PITCH**2),
        face_centres_m=np.column_stack([ij, np.zeros(N * N)]),
        face_labels=np.zeros(N * N, dtype=np.int64),
        label_names=("wall",),
        nominal_m=np.full(N * N, NOMINAL),
        wall_m=wall,
        seen=np.ones(N * N, dtype=bool),
        defect=np.zeros(N * N, dtype=bool),
    )


def criterion(v, name: str):  # type: ignore[no-untyped-def]
    return next(c for c in v.criteria if c.criterion == name and c.scope == "part")


def test_the_scatter_is_the_noise_and_a_lone_outlier_does_not_widen_it() -> None:
    m = grid(np.ones((N, N)), seed=1, sigma=0.08)
    s = wall_scatter(m, m.wall_m / NOMINAL, np.ones(N * N, dtype=bool), 0.01)
    # the MAD of ~35 Gaussian samples: unbiased to a few per cent, each face's within ~30 %
    assert np.median(s) == pytest.approx(0.08, rel=0.05)
    assert np.quantile(s, [0.05, 0.95]) == pytest.approx([0.08 * 0.7, 0.08 * 1.3], rel=0.1)
    quiet = grid(np.ones((N, N)), seed=1, sigma=0.0)
    wall = quiet.wall_m.copy()
    wall[N * 35 + 35] = 0.3 * NOMINAL
    s0 = wall_scatter(quiet, wall, np.ones(N * N, dtype=bool), 0.01)
    assert np.all(s0 == 0.0)
    # an unmeasured face has none; nor has a face with fewer than 5 measured neighbours
    few = np.zeros(N * N, dtype=bool)
    few[[0, 1, 2]] = True
    assert np.isnan(wall_scatter(quiet, wall, few, 0.01)).all()


def test_a_noisy_sound_wall_needs_review_instead_of_being_rejected() -> None:
    # 12 % noise: the 2 % tail reads 1 - 2.05 x 0.12 = 0.75 of nominal, under the 0.85 limit
    v = evaluate(grid(np.ones((N, N)), seed=2, sigma=0.12), AcceptanceCriteriaModel())
    c = criterion(v, "min_wall_fraction")
    assert c.measured == pytest.approx(1 - norm.isf(0.02) * 0.12, abs=0.02)
    assert c.outcome == "uncertain" and c.uncertainty == pytest.approx(0.12, rel=0.1)
    assert v.verdict == "needs_review"
    # the same noise a tenth as large: passes outright
    assert evaluate(grid(np.ones((N, N)), 2, 0.012), AcceptanceCriteriaModel()).verdict == (
        "accepted"
    )


def test_a_wall_thinned_past_its_noise_is_rejected_where_it_is_thin() -> None:
    fraction = np.ones((N, N))
    fraction[10:40, 20:50] = 0.6  # 18 % of the area at 60 %, noise 3 %: 13 sigmas under 0.85
    v = evaluate(grid(fraction, seed=3, sigma=0.03), AcceptanceCriteriaModel())
    c = criterion(v, "min_wall_fraction")
    assert c.outcome == "fail" and v.verdict == "rejected"
    (r,) = [r for r in v.failed_regions if r.criterion == "min_wall_fraction"]
    thin = set(np.flatnonzero(fraction.ravel() < 1).tolist())
    assert set(r.face_ids) == thin  # 3 % noise never takes a sound face under 0.85 (5 sigma)
    assert r.centroid_m[:2] == pytest.approx((0.0735, 0.1035), abs=1e-9)


@pytest.mark.parametrize("seed", [4, 5, 6])
def test_a_wall_at_its_limit_is_not_rejected_for_its_noise(seed: int) -> None:
    """True wall exactly at the limit: noise takes half the faces under it, so the tail
    breaks it, but a face reads 3 sigmas under only at norm.sf(3) = 0.13 % < the 2 % share."""
    at = grid(np.full((N, N), 0.85), seed=seed, sigma=0.05)
    c = criterion(evaluate(at, AcceptanceCriteriaModel()), "min_wall_fraction")
    assert c.outcome == "uncertain"
    assert norm.sf(WALL_MARGIN_SIGMAS) < 0.1 * 0.02
    # 5 sigmas under the limit (0.80 read with 1 % noise): certain
    under = grid(np.full((N, N), 0.80), seed=seed, sigma=0.01)
    assert criterion(evaluate(under, AcceptanceCriteriaModel()), "min_wall_fraction").outcome == (
        "fail"
    )


def test_the_margin_applies_to_the_upper_limits_too() -> None:
    crit = AcceptanceCriteriaModel(part=LimitsModel(max_wall_m=2.2e-3))
    noisy = evaluate(grid(np.ones((N, N)), seed=7, sigma=0.08), crit)
    assert criterion(noisy, "max_wall_m").outcome == "uncertain"
    thick = evaluate(grid(np.full((N, N), 1.3), seed=7, sigma=0.01), crit)
    assert criterion(thick, "max_wall_m").outcome == "fail" and thick.verdict == "rejected"
