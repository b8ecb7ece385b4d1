"""Per-pixel flags, reason codes and the thickness map every method returns.

Flags (``ThicknessMap.flags``, uint8):

- ``OK``: a thickness the model describes, inside the limits;
- ``THIN``: resolved, but thinner than the part's lower limit (``min_thickness_m``, only when
  the user gives one: a wall is not "too thin" unless someone says what it should be);
- ``DEFECT``: the defect detector (:mod:`thermal.defects`) found phase contrast against the
  sound area; the thickness there is the depth of the defect layer, not the wall;
- ``UNRESOLVED``: thickness NaN, never an OK number; ``reasons`` says why.

Reason codes (``ThicknessMap.reasons``, uint8) are named in :data:`REASONS` and counted in
``summary.json``.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

__all__ = [
    "DEFECT",
    "FLAG_NAMES",
    "OK",
    "REASONS",
    "THIN",
    "UNRESOLVED",
    "Reason",
    "ThicknessLimits",
    "ThicknessMap",
    "limit_flags",
]

OK, THIN, DEFECT, UNRESOLVED = 0, 1, 2, 3
FLAG_NAMES = {OK: "ok", THIN: "thin", DEFECT: "defect", UNRESOLVED: "unresolved"}


class Reason:
    """Reason codes of :attr:`ThicknessMap.reasons`."""

    NONE = 0
    BELOW_MIN = 1  # THIN: resolved and below min_thickness_m
    DEFECT_CONTRAST = 2  # DEFECT: phase contrast against the sound area above the threshold
    NO_CONTRAST = 3  # no lobe above the noise: as thick as the reference or beyond the band
    THINNER_THAN_BAND = 4  # the contrast outlasts the band: thinner than the record resolves
    TABLE_LOW = 5  # the fit sits at the thin end of the model table
    TABLE_HIGH = 6  # the fit sits at the thick end of the model table
    MODEL_MISFIT = 7  # the 1-D model does not describe the pixel's curve (thermal.adequacy)
    NO_SIGNAL = 8  # the rise is not above the pixel's own noise (background, unheated; adequacy)
    LATERAL_FLOW = 9  # >= 5 % of the late rise came sideways (thermal.lateral)
    IMPRECISE = 10  # the thickness 1-sigma exceeds 10 % of it (the record does not resolve it)
    THICKNESS_DRIFT = 11  # the rear wall's onset and approach read different walls (adequacy)


REASONS = {
    Reason.NONE: "none",
    Reason.BELOW_MIN: "below_min_thickness",
    Reason.DEFECT_CONTRAST: "defect_contrast",
    Reason.NO_CONTRAST: "no_contrast",
    Reason.THINNER_THAN_BAND: "thinner_than_band",
    Reason.TABLE_LOW: "table_low_edge",
    Reason.TABLE_HIGH: "table_high_edge",
    Reason.MODEL_MISFIT: "model_misfit",
    Reason.NO_SIGNAL: "no_signal",
    Reason.LATERAL_FLOW: "lateral_flow",
    Reason.IMPRECISE: "imprecise",
    Reason.THICKNESS_DRIFT: "thickness_drift",
}


@dataclass(frozen=True)
class ThicknessLimits:
    """Plausible wall thickness range of the part."""

    # None: no lower limit (nothing is THIN). A default would flag real walls of a part it
    # knows nothing about (0.8 mm flagged the 0.8 mm walls of the synthetic test).
    min_m: float | None = None


@dataclass(frozen=True)
class ThicknessMap:
    """Per-pixel thickness estimate.

    Attributes
    ----------
    thickness_m : ndarray, shape (h, w), float64 — m; NaN when unresolved
    confidence : ndarray, shape (h, w), float64 in [0, 1]; 0 when unresolved
    flags : ndarray, shape (h, w), uint8 — OK, THIN, DEFECT, UNRESOLVED
    reasons : ndarray, shape (h, w), uint8 — :class:`Reason` codes
    method : {"blind", "model"}
    blind_freq_hz : ndarray (h, w) or None — blind method only
    std_m : ndarray (h, w) or None — 1-sigma, m: the fit's linearisation (model method),
        after :func:`thermal.analysis.analyse` the larger of it and the adequacy check's
    params : dict — C1, diffusivity, reference, grid, ...
    """

    thickness_m: np.ndarray
    confidence: np.ndarray
    flags: np.ndarray
    reasons: np.ndarray
    method: str
    blind_freq_hz: np.ndarray | None = None
    std_m: np.ndarray | None = None
    params: dict[str, Any] = field(default_factory=dict)

    def with_flags(self, flags: np.ndarray, reasons: np.ndarray) -> ThicknessMap:
        """A copy with new flags; UNRESOLVED pixels lose their thickness and confidence."""
        bad = flags == UNRESOLVED
        return replace(
            self,
            flags=flags,
            reasons=reasons,
            thickness_m=np.where(bad, np.nan, self.thickness_m),
            confidence=np.where(bad, 0.0, self.confidence),
            std_m=None if self.std_m is None else np.where(bad, np.nan, self.std_m),
        )

    def summary(self) -> dict[str, Any]:
        """Counts per flag and per reason, statistics of the OK thickness in mm."""
        ok = np.isfinite(self.thickness_m) & (self.flags == OK)
        vals = self.thickness_m[ok] * 1e3
        counts = np.bincount(self.reasons.ravel(), minlength=len(REASONS))
        return {
            "method": self.method,
            "pixels": int(self.flags.size),
            **{name: int((self.flags == f).sum()) for f, name in FLAG_NAMES.items()},
            "reasons": {REASONS[c]: int(counts[c]) for c in REASONS if counts[c]},
            "median_mm": float(np.median(vals)) if vals.size else None,
            "p05_mm": float(np.percentile(vals, 5)) if vals.size else None,
            "p95_mm": float(np.percentile(vals, 95)) if vals.size else None,
            "mean_confidence": float(self.confidence[ok].mean()) if ok.any() else 0.0,
            "median_sigma_mm": _median_mm(self.std_m, ok),
            "flag_codes": {str(c): name for c, name in FLAG_NAMES.items()},
            "reason_codes": {str(c): name for c, name in REASONS.items()},
        }


def _median_mm(std_m: np.ndarray | None, ok: np.ndarray) -> float | None:
    if std_m is None:
        return None
    vals = std_m[ok & np.isfinite(std_m)]
    return float(np.median(vals)) * 1e3 if vals.size else None


def limit_flags(
    thickness_m: np.ndarray, limits: ThicknessLimits, reasons: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Flags from the thickness and the unresolved reasons already set (non-zero)."""
    flags = np.where(reasons != Reason.NONE, UNRESOLVED, OK).astype(np.uint8)
    if limits.min_m is not None:
        thin = (flags == OK) & (thickness_m < limits.min_m)
        flags[thin] = THIN
        reasons = np.where(thin, Reason.BELOW_MIN, reasons).astype(np.uint8)
    return flags, reasons
