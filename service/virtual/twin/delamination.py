"""The delamination map of one twin view: ``thermal.delamination`` with the part's own groups.

The detection compares each pixel with the sound pixels of its own laminate around it: here a
group is the CAD's nominal wall of the face under the pixel (one wall, one stack). Pixels the
view must not judge (off the part, or a delamination's patch recorded by this pose in 1-D,
which would be the inverse crime) are left out. The depth model is the analysis' laminate at
the group's wall (the paper stack with the analysis' through-thickness diffusivity, its lamp
lag, the default losses: what the processing knows, not the twin's truth) with a gap of
``ASSUMED_GAP`` at each depth, under the record's pulse.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from api_schemas.analysis import AnalysisOptionsModel
from service.errors import TwinError
from service.virtual.twin.scenario import DEMO_DEFECT_GAP
from thermal.analysis_options import resolved_material
from thermal.boundary import Boundary
from thermal.delamination import DelaminationMap, DepthModel, detect_delaminations
from thermal.errors import ThermalError
from thermal.fe3d import delaminated_laminate
from thermal.laminate import Laminate, Layer, paper_cfrp
from thermal.quadrupole import step_response
from thermal.thermogram import Thermogram

__all__ = ["ASSUMED_GAP", "depth_model", "view_delaminations", "wall_groups"]

# The opening the depth model assumes: the demo scenario's stated 50 um (an opened impact
# delamination). The depth read scales with it (thermal.delamination: 20 um reads ~25 %
# deeper, 100 um ~25 % shallower), so it is an assumption of the inspection, stated.
ASSUMED_GAP: Layer = DEMO_DEFECT_GAP
_WALL_STEP_M = 1e-6  # walls equal to a micrometre are one group


def wall_groups(nominal_px: np.ndarray, exclude: np.ndarray | None = None) -> np.ndarray:
    """(h, w) int: one group per nominal wall (``nominal_px`` (h, w) m, NaN off the part),
    -1 off the part and where ``exclude`` (h, w) bool."""
    keys = np.round(np.nan_to_num(nominal_px, nan=-1.0) / _WALL_STEP_M).astype(np.int64)
    _, groups = np.unique(keys, return_inverse=True)
    groups = groups.reshape(nominal_px.shape).astype(np.int64)
    off = ~np.isfinite(nominal_px) if exclude is None else ~np.isfinite(nominal_px) | exclude
    return np.where(off, -1, groups)


def _laminate(options: AnalysisOptionsModel, wall_m: float) -> Laminate:
    """The analysis' stack at ``wall_m``: the paper laminate whose structural plies carry the
    factor that gives the analysis' diffusivity at the paper's own thickness."""
    base = paper_cfrp()
    alpha = resolved_material(options).diffusivity_m2s
    scaled = base.with_through_diffusivity(alpha)
    ratio = [
        s.k_through_w_mk / b.k_through_w_mk for s, b in zip(scaled.layers, base.layers, strict=True)
    ]
    lam = paper_cfrp(wall_m)
    layers = tuple(
        layer if layer.coating else replace(layer, k_through_w_mk=layer.k_through_w_mk * r)
        for layer, r in zip(lam.layers, ratio, strict=True)
    )
    return Laminate(layers, lam.name)


def depth_model(
    options: AnalysisOptionsModel,
    walls_m: dict[int, float],
    pulse_s: float,
    gap: Layer = ASSUMED_GAP,
) -> DepthModel:
    """The 1-D front-face rise of group ``g``'s wall (``walls_m``), with ``gap`` at a depth
    or sound, under a lagged square pulse of ``pulse_s`` (times since the heating start)."""
    lag = resolved_material(options).lag_s

    def rise(g: int, depth_m: float | None, t: np.ndarray) -> np.ndarray | None:
        lam = _laminate(options, walls_m[g])
        if depth_m is not None:
            try:
                lam = delaminated_laminate(lam, depth_m, gap)
            except ThermalError:  # no gap fits there (in the paint, or below the wall)
                return None
        both = np.concatenate([t, t - pulse_s])
        g_t = step_response(lam, Boundary(), np.maximum(both, 1e-9), lag)
        g_t = np.where(both > 0, g_t, 0.0)
        return np.asarray(g_t[: t.size] - g_t[t.size :])

    return rise


def view_delaminations(
    thermogram: Thermogram,
    nominal_px: np.ndarray,
    options: AnalysisOptionsModel,
    exclude: np.ndarray | None = None,
) -> DelaminationMap:
    """The delamination map (``thermal.delamination``) of one view's record, its pixels
    grouped by ``nominal_px`` (h, w) m, with depths by ``depth_model``."""
    if thermogram.pulse_start_s is None or thermogram.pulse_s is None:
        raise TwinError("a twin record states its pulse (start and length)")
    groups = wall_groups(nominal_px, exclude)
    walls = {}
    for g in np.unique(groups[groups >= 0]):
        walls[int(g)] = float(np.median(nominal_px[groups == g]))
    t = np.asarray(thermogram.times_s, dtype=np.float64) - thermogram.pulse_start_s
    return detect_delaminations(
        thermogram.frames,
        t,
        thermogram.cold_frames,
        groups,
        depth_model=depth_model(options, walls, thermogram.pulse_s),
    )
