"""Wall losses: resolved walls in a plate whose sound wall the record does not reach.

When the sound reference is a wall beyond the record's reach ``sqrt(4 alpha t_end)`` (taken
as semi-infinite, or a typed nominal that thick: thermal.analysis_reference), every wall the
analysis resolves and accepts ("ok": fitted within the reach at 3 sigma, thermal.analysis_reach;
described by the 1-D model, thermal.adequacy; 1-sigma within 10 %) is thinner than the sound
area: a wall loss. Such a region is a defect found by its thickness, not by its contrast
image: a deep one's slope contrast can stay within the spread of a crowded view (the
Plexiglas 3 mm hole at 50 s: ~1.5-1.9 sigma of the sound pixels, all within a few diffusion
lengths of a hole), while its wall, fitted against the sound curve over the whole record,
stands out.

Rule: connected "ok" regions (4-connectivity) of at least ``min_pixels`` that do not touch an
already found region grown by ``halo_px`` become defect regions. One that touches a single
found region whose depth is given joins it when its median wall lies within 2 sigma of that
depth (the rest of that defect, which its contrast image sized smaller: the Plexiglas 3 mm
hole's tile alone, 50 of ~400 px); otherwise it is that region's flank, where the heat it
holds spreads sideways (the 1 mm hole's flanks read 3-4 mm). The "ok" walls left (flanks,
specks) are made unresolved by the caller (thermal.analysis, reason lateral_flow): in such a
plate no "ok" wall remains.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from scipy import ndimage

from thermal.defects import DefectMap, region_of

__all__ = ["with_wall_losses"]


def _joins(found: DefectMap, touched: list[int], walls: np.ndarray) -> int:
    """The label of the one found region ``touched`` whose given depth the component's
    ``walls`` (m) match within 2 sigma, else 0."""
    if len(touched) != 1:
        return 0
    region = found.regions[touched[0] - 1]
    if region.depth_m is None or region.depth_sigma_m is None or not np.isfinite(walls).any():
        return 0
    close = abs(float(np.nanmedian(walls)) - region.depth_m) <= 2.0 * region.depth_sigma_m
    return touched[0] if close else 0


def with_wall_losses(
    found: DefectMap,
    ok: np.ndarray,
    min_pixels: int,
    halo_px: int,
    thickness_m: np.ndarray | None = None,
) -> DefectMap:
    """``found`` with the wall-loss regions of ``ok`` (h, w) bool added or joined (module
    docstring); ``thickness_m`` (h, w) the walls (None: no component joins a region)."""
    labels, n = ndimage.label(ok & ~found.defects)
    if not n:
        return found
    halos = [
        ndimage.binary_dilation(found.labels == k + 1, iterations=halo_px)
        for k in range(len(found.regions))
    ]
    out = found.labels.copy()
    regions = list(found.regions)
    for i in range(1, n + 1):
        comp = labels == i
        touched = [k + 1 for k, halo in enumerate(halos) if (comp & halo).any()]
        if touched:
            walls = thickness_m[comp] if thickness_m is not None else np.full(1, np.nan)
            join = _joins(found, touched, walls)
            out[comp] = join if join else out[comp]
        elif int(comp.sum()) >= min_pixels:
            regions.append(region_of(comp))
            out[comp] = len(regions)
    if np.array_equal(out, found.labels):
        return found
    for k, region in enumerate(regions):  # a joined region's size and centroid anew
        if int((out == k + 1).sum()) != region.pixels:
            regions[k] = region_of(out == k + 1)
    return replace(found, defects=out > 0, labels=out, regions=tuple(regions))
