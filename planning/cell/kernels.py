"""Compiled (numba) broad phase of the cell: FK -> primitive poses -> bound tests, one call.

A Python/NumPy broad phase spends ~50-100 us per configuration on array-call overhead for 11
primitives; compiled, FK plus every test below takes a few microseconds:

1. closed-form FK of the principal-axis chain (same maths as ``planning.robot.kinematics``);
2. world pose and exact world AABB of each (inflated) primitive;
3. the floor: exact from the AABB's lowest point;
4. boxes and the part: AABB overlap, then the primitive's covering spheres — against the box
   (exact sphere-box distance) or the part's conservative distance field;
5. self pairs: AABB overlap, then covering sphere pairs, then the separating-axis test of
   the two primitives' bounding boxes (oriented; boxes also for the link hulls, which only
   lie inside theirs);
   boxes get the same oriented test after their sphere test.

Every test is conservative (spheres contain the inflated primitive, the field under-estimates
distances), so a pair it drops cannot be within the clearance; the survivors go to python-fcl.
``cache=True`` keeps the compiled code on disk; a fresh environment compiles it once.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["broad_phase", "broad_phase_many"]


@njit(cache=True)
def _link_frames(q, origins, axis_index, axis_sign, flange, R_out, p_out):  # type: ignore[no-untyped-def]
    """Frames of base, links 1..n and the flange (= tool) into R_out (n+2,3,3), p_out (n+2,3)."""
    n = origins.shape[0]
    R = np.eye(3)
    p = np.zeros(3)
    R_out[0] = R
    p_out[0] = p
    for j in range(n):
        for r in range(3):
            p[r] += R[r, 0] * origins[j, 0] + R[r, 1] * origins[j, 1] + R[r, 2] * origins[j, 2]
        c = math.cos(q[j])
        s = math.sin(q[j]) * axis_sign[j]
        ax = axis_index[j]
        # Right-multiplying by a principal rotation mixes the two columns other than ax.
        i0, i1 = (1, 2) if ax == 0 else ((2, 0) if ax == 1 else (0, 1))
        for r in range(3):
            a, b = R[r, i0], R[r, i1]
            R[r, i0] = c * a + s * b
            R[r, i1] = c * b - s * a
        R_out[j + 1] = R
        p_out[j + 1] = p
    for r in range(3):
        p_out[n + 1, r] = p[r] + R[r, 0] * flange[0] + R[r, 1] * flange[1] + R[r, 2] * flange[2]
    R_out[n + 1] = R


@njit(cache=True)
def _pose_prims(LR, Lp, prim_link, R_ls, p_ls, half, is_cyl, Wr, Wp, lo, hi):  # type: ignore[no-untyped-def]
    for i in range(prim_link.shape[0]):
        k = prim_link[i]
        for r in range(3):
            for c in range(3):
                Wr[i, r, c] = (
                    LR[k, r, 0] * R_ls[i, 0, c]
                    + LR[k, r, 1] * R_ls[i, 1, c]
                    + LR[k, r, 2] * R_ls[i, 2, c]
                )
            Wp[i, r] = (
                Lp[k, r]
                + LR[k, r, 0] * p_ls[i, 0]
                + LR[k, r, 1] * p_ls[i, 1]
                + LR[k, r, 2] * p_ls[i, 2]
            )
        for r in range(3):
            if is_cyl[i]:  # exact AABB of a cylinder along local z
                a = Wr[i, r, 2]
                w = abs(a) * half[i, 2] + half[i, 0] * math.sqrt(max(0.0, 1.0 - a * a))
            else:
                w = (
                    abs(Wr[i, r, 0]) * half[i, 0]
                    + abs(Wr[i, r, 1]) * half[i, 1]
                    + abs(Wr[i, r, 2]) * half[i, 2]
                )
            lo[i, r] = Wp[i, r] - w
            hi[i, r] = Wp[i, r] + w


@njit(cache=True)
def _place_spheres(Wr, Wp, sph_local, sph_start, sph_w):  # type: ignore[no-untyped-def]
    for i in range(sph_start.shape[0] - 1):
        for s in range(sph_start[i], sph_start[i + 1]):
            for r in range(3):
                sph_w[s, r] = (
                    Wp[i, r]
                    + Wr[i, r, 0] * sph_local[s, 0]
                    + Wr[i, r, 1] * sph_local[s, 1]
                    + Wr[i, r, 2] * sph_local[s, 2]
                )


@njit(cache=True)
def _overlap(lo_a, hi_a, lo_b, hi_b):  # type: ignore[no-untyped-def]
    for r in range(3):
        if lo_a[r] > hi_b[r] or hi_a[r] < lo_b[r]:
            return False
    return True


@njit(cache=True)
def _obb_overlap(Ra, pa, ha, Rb, pb, hb):  # type: ignore[no-untyped-def]
    """Separating-axis test of two oriented boxes (rotations R (3, 3) with the box axes as
    columns, centres p (3,), half sizes h (3,)): False only when an axis separates them."""
    C = np.empty((3, 3))
    A = np.empty((3, 3))
    t = np.empty(3)
    d = pb - pa
    for i in range(3):
        t[i] = Ra[0, i] * d[0] + Ra[1, i] * d[1] + Ra[2, i] * d[2]
        for j in range(3):
            C[i, j] = Ra[0, i] * Rb[0, j] + Ra[1, i] * Rb[1, j] + Ra[2, i] * Rb[2, j]
            A[i, j] = abs(C[i, j]) + 1e-9  # slack: parallel edges give a zero cross axis
    for i in range(3):  # a's face axes
        if abs(t[i]) > ha[i] + hb[0] * A[i, 0] + hb[1] * A[i, 1] + hb[2] * A[i, 2]:
            return False
    for j in range(3):  # b's face axes
        tb = t[0] * C[0, j] + t[1] * C[1, j] + t[2] * C[2, j]
        if abs(tb) > ha[0] * A[0, j] + ha[1] * A[1, j] + ha[2] * A[2, j] + hb[j]:
            return False
    for i in range(3):  # edge x edge axes
        i1, i2 = (i + 1) % 3, (i + 2) % 3
        for j in range(3):
            j1, j2 = (j + 1) % 3, (j + 2) % 3
            ra = ha[i1] * A[i2, j] + ha[i2] * A[i1, j]
            rb = hb[j1] * A[i, j2] + hb[j2] * A[i, j1]
            if abs(t[i2] * C[i1, j] - t[i1] * C[i2, j]) > ra + rb:
                return False
    return True


@njit(cache=True)
def _obb_overlaps_aabb(R, p, h, blo, bhi):  # type: ignore[no-untyped-def]
    I3 = np.eye(3)
    return _obb_overlap(R, p, h, I3, 0.5 * (blo + bhi), 0.5 * (bhi - blo))


@njit(cache=True)
def _spheres_clear_box(i, sph_w, sph_r, sph_start, blo, bhi):  # type: ignore[no-untyped-def]
    for s in range(sph_start[i], sph_start[i + 1]):
        d2 = 0.0
        for r in range(3):
            g = max(blo[r] - sph_w[s, r], 0.0, sph_w[s, r] - bhi[r])
            d2 += g * g
        if d2 <= sph_r[s] * sph_r[s]:
            return False
    return True


@njit(cache=True)
def _spheres_clear_pair(a, b, sph_w, sph_r, sph_start):  # type: ignore[no-untyped-def]
    for s in range(sph_start[a], sph_start[a + 1]):
        for t in range(sph_start[b], sph_start[b + 1]):
            d2 = 0.0
            for r in range(3):
                g = sph_w[s, r] - sph_w[t, r]
                d2 += g * g
            rr = sph_r[s] + sph_r[t]
            if d2 <= rr * rr:
                return False
    return True


@njit(cache=True)
def _spheres_clear_part(
    i, sph_w, sph_r, sph_start, R_part, t_part, bound, grid_lo, pitch, shape, pad
):  # type: ignore[no-untyped-def]
    for s in range(sph_start[i], sph_start[i + 1]):
        lb = pad
        inside = True
        i0 = i1 = i2 = 0
        for c in range(3):  # part-frame coordinate c = (R_part^T (x - t_part))[c]
            v = (
                R_part[0, c] * (sph_w[s, 0] - t_part[0])
                + R_part[1, c] * (sph_w[s, 1] - t_part[1])
                + R_part[2, c] * (sph_w[s, 2] - t_part[2])
            )
            k = math.floor((v - grid_lo[c]) / pitch)
            if k < 0 or k >= shape[c]:
                inside = False
            if c == 0:
                i0 = k
            elif c == 1:
                i1 = k
            else:
                i2 = k
        if inside:
            lb = bound[i0, i1, i2]
        if lb <= sph_r[s]:
            return False
    return True


@njit(cache=True)
def broad_phase(  # type: ignore[no-untyped-def]
    q, lower, upper, origins, axis_index, axis_sign, flange,
    prim_link, R_ls, p_ls, half, is_cyl, moving, floor_z, tlo, thi, self_a, self_b,
    sph_local, sph_r, sph_start, R_part, t_part, bound, grid_lo, pitch, shape, pad,
    LR, Lp, Wr, Wp, lo, hi, sph_w, floor_hit, ext, slf,
):  # fmt: skip
    """One configuration: fills Wr (P,3,3), Wp (P,3) and the masks floor_hit (P,), ext (P,T)
    (targets: boxes, then the part last), slf (S,); returns the number of candidates, or -1
    when ``q`` is outside [lower, upper]."""
    for j in range(q.shape[0]):
        if not (lower[j] <= q[j] <= upper[j]):
            return -1
    _link_frames(q, origins, axis_index, axis_sign, flange, LR, Lp)
    _pose_prims(LR, Lp, prim_link, R_ls, p_ls, half, is_cyl, Wr, Wp, lo, hi)
    _place_spheres(Wr, Wp, sph_local, sph_start, sph_w)
    n_t = tlo.shape[0]
    count = 0
    for i in range(prim_link.shape[0]):
        floor_hit[i] = moving[i] and lo[i, 2] < floor_z
        count += floor_hit[i]
        for t in range(n_t):
            hit = moving[i] and _overlap(lo[i], hi[i], tlo[t], thi[t])
            if hit and t < n_t - 1:
                hit = not _spheres_clear_box(i, sph_w, sph_r, sph_start, tlo[t], thi[t])
                hit = hit and _obb_overlaps_aabb(Wr[i], Wp[i], half[i], tlo[t], thi[t])
            elif hit:
                hit = not _spheres_clear_part(
                    i, sph_w, sph_r, sph_start, R_part, t_part, bound, grid_lo, pitch, shape, pad
                )
            ext[i, t] = hit
            count += hit
    for s in range(self_a.shape[0]):
        a, b = self_a[s], self_b[s]
        hit = (
            _overlap(lo[a], hi[a], lo[b], hi[b])
            and not _spheres_clear_pair(a, b, sph_w, sph_r, sph_start)
            and _obb_overlap(Wr[a], Wp[a], half[a], Wr[b], Wp[b], half[b])
        )
        slf[s] = hit
        count += hit
    return count


@njit(cache=True)
def broad_phase_many(  # type: ignore[no-untyped-def]
    qs, lower, upper, origins, axis_index, axis_sign, flange,
    prim_link, R_ls, p_ls, half, is_cyl, moving, floor_z, tlo, thi, self_a, self_b,
    sph_local, sph_r, sph_start, R_part, t_part, bound, grid_lo, pitch, shape, pad,
    Wr, Wp, floor_hit, ext, slf, counts,
):  # fmt: skip
    """Batch version: per-row outputs (n, ...) and candidate counts (n,)."""
    n_links = origins.shape[0] + 2
    LR = np.empty((n_links, 3, 3))
    Lp = np.empty((n_links, 3))
    P = prim_link.shape[0]
    lo = np.empty((P, 3))
    hi = np.empty((P, 3))
    sph_w = np.empty((sph_r.shape[0], 3))
    for m in range(qs.shape[0]):
        counts[m] = broad_phase(
            qs[m], lower, upper, origins, axis_index, axis_sign, flange,
            prim_link, R_ls, p_ls, half, is_cyl, moving, floor_z, tlo, thi, self_a, self_b,
            sph_local, sph_r, sph_start, R_part, t_part, bound, grid_lo, pitch, shape, pad,
            LR, Lp, Wr[m], Wp[m], lo, hi, sph_w, floor_hit[m], ext[m], slf[m],
        )  # fmt: skip
