"""Compile every numba kernel into numba's on-disk cache (``cache=True``: ``__pycache__`` beside
each source) on tiny problems, with the argument types the code passes, so that the test
workers load them instead of each compiling them under load. ``make prepare`` runs it beside
mypy; a warm cache makes it a few seconds of loading."""

from __future__ import annotations

import time

import numpy as np
import trimesh

from planning.camera import Camera, look_at
from planning.cell import build_cell
from planning.parts import bicycle_frame
from planning.robot import load_robot
from planning.sequencing import _kernels
from planning.visibility import compute_visibility


def main() -> None:
    t0 = time.perf_counter()
    _kernels.warm_up()  # TSP, GTSP, Held-Karp, travel-time kernels
    cell = build_cell(load_robot("kr16_2"), bicycle_frame())  # broad phase, one and many
    qs = np.zeros((3, 6))
    cell.is_valid(qs[0])
    cell.is_valid_many(qs)
    sphere = trimesh.creation.icosphere(subdivisions=2, radius=0.1)  # fused visibility kernels
    dirs = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    compute_visibility(sphere, look_at(0.5 * dirs, np.zeros((3, 3))), Camera())
    print(f"numba kernels compiled or loaded in {time.perf_counter() - t0:.1f} s")


if __name__ == "__main__":
    main()
