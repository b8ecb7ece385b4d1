"""Scattered multidimensional linear interpolation over FE runs (the ARS response surface).

Inside the convex hull of the runs the surrogate is the piecewise-linear interpolant on their
Delaunay triangulation (barycentric weights on ``scipy.spatial.Delaunay``; ``numpy.interp`` in 1-D).
Fallback outside the hull (documented choice): the value of the nearest run. The ARS design
always contains the corners of the box, so the hull is the whole box and the fallback only
acts on degenerate data (coplanar runs in a sub-space search, or fewer than d + 1 runs); a
nearest-neighbour value there never invents a minimum the data do not show.

A piecewise-linear interpolant of a scalar objective has its minimum at a data point, so the
ARS interpolates the signed *residual* whenever the FE function gives one (thickness error,
thermogram misfit): the norm of an interpolated residual has its minimum inside a simplex (the
zero crossing of the thickness error, the least-squares point of a misfit), which is where the
next FE run goes.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import Delaunay, QhullError, cKDTree

__all__ = ["LinearSurrogate"]


class LinearSurrogate:
    """Piecewise-linear interpolation of values (n, m) at points (n, d) in the unit cube.

    Parameters
    ----------
    points : ndarray, shape (n, d)
        Run inputs (normalised to [0, 1]).
    values : ndarray, shape (n, m)
        Residuals (or the objective as m = 1) of each run; non-finite rows are dropped.
    """

    def __init__(self, points: np.ndarray, values: np.ndarray) -> None:
        p = np.asarray(points, dtype=np.float64)
        v = np.asarray(values, dtype=np.float64)
        v = v.reshape(v.shape[0], -1)
        keep = np.all(np.isfinite(v), axis=1)
        self.points, self.values = p[keep], v[keep]
        self.dim = p.shape[1]
        self._tree = cKDTree(self.points) if self.dim > 1 else None
        self._tri: Delaunay | None = None
        if self.dim > 1 and self.points.shape[0] > self.dim:
            try:
                self._tri = Delaunay(self.points)
            except QhullError:
                self._tri = None  # degenerate (coplanar) data: nearest run everywhere
        if self.dim == 1:
            order = np.argsort(self.points[:, 0], kind="stable")
            self._x1 = self.points[order, 0]
            self._v1 = self.values[order]

    def __call__(self, x: np.ndarray) -> np.ndarray:
        """Interpolated values, shape (k, m), at points x (k, d)."""
        q = np.atleast_2d(np.asarray(x, dtype=np.float64))
        if self.dim == 1:
            cols = [np.interp(q[:, 0], self._x1, self._v1[:, j]) for j in range(self._v1.shape[1])]
            return np.stack(cols, axis=1)
        assert self._tree is not None
        out = np.empty((q.shape[0], self.values.shape[1]))
        simplex = self._tri.find_simplex(q) if self._tri is not None else np.full(q.shape[0], -1)
        inside = simplex >= 0
        if np.any(inside):
            assert self._tri is not None
            t = self._tri.transform[simplex[inside]]  # (k, d+1, d)
            bary = np.einsum("kij,kj->ki", t[:, : self.dim], q[inside] - t[:, self.dim])
            weights = np.concatenate([bary, 1.0 - bary.sum(axis=1, keepdims=True)], axis=1)
            vertex_values = self.values[self._tri.simplices[simplex[inside]]]  # (k, d+1, m)
            out[inside] = np.einsum("kv,kvm->km", weights, vertex_values)
        if not np.all(inside):
            _, nearest = self._tree.query(q[~inside])
            out[~inside] = self.values[np.asarray(nearest)]
        return out

    def objective(self, x: np.ndarray) -> np.ndarray:
        """Norm of the interpolated residual at x (k, d): shape (k,)."""
        v = self(x)
        return np.asarray(np.sqrt(np.sum(v * v, axis=1)))
