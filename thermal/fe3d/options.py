"""Resolution and solver settings of the 3-D model (shared by the solver and linsolve).

In a module of its own so that ``linsolve`` (which reads the solver choice) and ``solver``
(which runs it) both depend on it, not on each other.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

__all__ = ["Fe3dOptions"]


@dataclass(frozen=True)
class Fe3dOptions:
    """Resolution and solver settings of the 3-D model."""

    max_element_m: float = 125e-6  # through-thickness size; ~0.3 % of peak vs a fine 1-D mesh
    min_elements_per_layer: int = 2  # resolve the paint layer
    ladder: tuple[float, ...] = (1 / 16, 1 / 16, 1 / 8, 1 / 4, 1 / 2)  # fractions after an edge
    max_step_ratio: float = 2.0  # BDF2 zero stability (< 1 + sqrt 2)
    radiation: Literal["nonlinear", "linear"] = "nonlinear"
    picard_iterations: int = 1  # corrections of the explicit radiation remainder per step
    fibre_reference: tuple[float, float, float] = (1.0, 0.0, 0.0)  # 0-degree direction
    mass_rule: Literal["lumped", "consistent"] = "lumped"  # in-plane quadrature (assembly)
    linear_solver: Literal["auto", "direct", "pcg"] = "auto"
    direct_max_dofs: int = 15_000  # splu fill grows ~n^1.5: 56k DOFs took 43 s per factor
    permc_spec: str = "MMD_AT_PLUS_A"  # symmetric matrix: minimum degree on A^T + A
    pcg_rtol: float = 1e-10  # relative residual; far below the discretisation error
    pcg_max_iter: int = 200  # typical: 3-8 iterations with lumped in-plane mass
    max_factorizations: int = 64  # beyond this the step grid is pathological; fail loudly
