"""The independent ray caster the visibility tests re-cast claimed views with (not embree)."""

from __future__ import annotations

import numpy as np

__all__ = ["segment_blocked"]


def segment_blocked(origin: np.ndarray, end: np.ndarray, tris: np.ndarray, tol: float) -> bool:
    """Möller–Trumbore against every triangle (k, 3, 3) m: does the open segment
    origin -> end (3,) m hit one more than ``tol`` m before its end?"""
    d = end - origin
    length = float(np.linalg.norm(d))
    d = d / length
    v0, e1, e2 = tris[:, 0], tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0]
    p = np.cross(d, e2)
    det = np.einsum("ij,ij->i", e1, p)
    ok = np.abs(det) > 1e-14
    inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
    s = origin - v0
    u = np.einsum("ij,ij->i", s, p) * inv
    q = np.cross(s, e1)
    v = (q @ d) * inv
    t = np.einsum("ij,ij->i", e2, q) * inv
    hit = ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (t > 1e-9) & (t < length - tol)
    return bool(hit.any())
