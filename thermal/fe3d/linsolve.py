"""Linear solvers of the fe3d step matrix: sparse LU, or PCG with exact column blocks.

The choice is made per problem size (``Fe3dOptions.linear_solver``): ``splu`` is exact and cheap
for small patches but its fill grows like n^1.5 on a layered shell (56k DOFs: 63 M factor
entries, 43 s per factorisation on the bench machine), while the column-preconditioned CG costs
a few sparse mat-vecs per step.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import splu

from thermal.errors import SimulationError
from thermal.fe3d.options import Fe3dOptions
from thermal.fe3d.patch import LayeredMesh

__all__ = ["dot", "make_solver"]


class _Direct:
    """Sparse LU of the step matrix (``splu``), computed once per (step, coefficient)."""

    def __init__(self, a: sp.csr_matrix, options: Fe3dOptions) -> None:
        self.lu = splu(a.tocsc(), permc_spec=options.permc_spec)

    def solve(self, b: np.ndarray, x0: np.ndarray) -> np.ndarray:
        return np.asarray(self.lu.solve(b))


class _ColumnPCG:
    """Conjugate gradients preconditioned by the exact solve of every vertex column.

    With in-plane lumping, nodes of one vertex column (same surface vertex, all levels) couple
    through mass and through-thickness conduction, which dominate the step matrix of a thin
    wall; different columns couple only through in-plane conduction (~1 % of the diagonal at
    frame-period steps). The column blocks are tridiagonal in the level index; their LU
    (Thomas) factors are computed once per (step, coefficient) and reused by every iteration
    and every step: a factorisation reused across steps, without the fill of a 3-D sparse LU.
    """

    def __init__(self, a: sp.csr_matrix, mesh: LayeredMesh, options: Fe3dOptions) -> None:
        self.a = a
        n_s, n_l = mesh.n_surface, mesh.n_levels
        self.n_s, self.n_l = n_s, n_l
        self.rtol, self.max_iter = options.pcg_rtol, options.pcg_max_iter
        diag = a.diagonal().reshape(n_l, n_s)
        rows = np.arange((n_l - 1) * n_s)
        off = np.asarray(a[rows, rows + n_s]).ravel().reshape(n_l - 1, n_s)
        # Thomas factors: pivots d'_l = d_l - e_(l-1)^2 / d'_(l-1).
        piv = np.empty_like(diag)
        piv[0] = diag[0]
        for level in range(1, n_l):
            piv[level] = diag[level] - off[level - 1] ** 2 / piv[level - 1]
        self.piv, self.off = piv, off
        self.iterations = 0

    def _precondition(self, r: np.ndarray) -> np.ndarray:
        y = r.reshape(self.n_l, self.n_s).copy()
        for level in range(1, self.n_l):
            y[level] -= self.off[level - 1] / self.piv[level - 1] * y[level - 1]
        y[-1] /= self.piv[-1]
        for level in range(self.n_l - 2, -1, -1):
            y[level] = (y[level] - self.off[level] * y[level + 1]) / self.piv[level]
        return y.ravel()

    def solve(self, b: np.ndarray, x0: np.ndarray) -> np.ndarray:
        x = x0.copy()
        r = b - self.a @ x
        stop = (self.rtol**2) * dot(b, b)
        if dot(r, r) <= stop:
            return x
        z = self._precondition(r)
        p = z.copy()
        rz = dot(r, z)
        for _ in range(self.max_iter):
            ap = self.a @ p
            alpha = rz / dot(p, ap)
            x += alpha * p
            r -= alpha * ap
            self.iterations += 1
            if dot(r, r) <= stop:
                return x
            z = self._precondition(r)
            rz_new = dot(r, z)
            p = z + (rz_new / rz) * p
            rz = rz_new
        raise SimulationError(
            f"fe3d PCG did not reach rtol={self.rtol} in {self.max_iter} iterations"
        )


def dot(a: np.ndarray, b: np.ndarray) -> float:
    # einsum, not BLAS ddot: threaded BLAS level-1 calls stall on a loaded machine (measured
    # 12 ms for a 56k-element dot product under load).
    return float(np.einsum("i,i->", a, b))


def make_solver(a: sp.csr_matrix, mesh: LayeredMesh, options: Fe3dOptions) -> _Direct | _ColumnPCG:
    kind = options.linear_solver
    if kind == "auto":
        kind = "direct" if mesh.n_dofs <= options.direct_max_dofs else "pcg"
    if kind == "direct":
        return _Direct(a, options)
    if kind == "pcg":
        return _ColumnPCG(a, mesh, options)
    raise SimulationError(f"fe3d linear_solver must be 'auto', 'direct' or 'pcg'; got {kind!r}")
