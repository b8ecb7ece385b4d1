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
already found region grown by ``halo_px`` (its flank, where the heat it holds spreads
sideways) become defect regions. The "ok" walls left (flanks, specks) are made unresolved by
the caller (thermal.analysis, reason lateral_flow): in such a plate no "ok" wall remains.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from scipy import ndimage

from thermal.defects import DefectMap, DefectRegion

__all__ = ["with_wall_losses"]


def with_wall_losses(found: DefectMap, ok: np.ndarray, min_pixels: int, halo_px: int) -> DefectMap:
    """``found`` with the wall-loss regions of ``ok`` (h, w) bool added (module docstring)."""
    labels, n = ndimage.label(ok & ~found.defects)
    if not n:
        return found
    near = (
        ndimage.binary_dilation(found.defects, iterations=halo_px)
        if found.defects.any()
        else np.zeros(ok.shape, dtype=bool)
    )
    out = found.labels.copy()
    regions = list(found.regions)
    for i in range(1, n + 1):
        region = labels == i
        if int(region.sum()) < min_pixels or (region & near).any():
            continue
        regions.append(_region(region))
        out[region] = len(regions)
    if len(regions) == len(found.regions):
        return found
    return replace(found, defects=out > 0, labels=out, regions=tuple(regions))


def _region(region: np.ndarray) -> DefectRegion:
    ys, xs = np.nonzero(region)
    return DefectRegion(int(xs.size), (float(xs.mean()), float(ys.mean())), None)
