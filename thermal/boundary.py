"""Surface heat losses: convection h (T_inf - T) and radiation eps sigma (T_inf^4 - T^4)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from api_schemas.thermal import BoundaryModel
from thermal.errors import SimulationError

__all__ = ["AMBIENT_K", "STEFAN_BOLTZMANN", "Boundary"]

# CODATA value of the Stefan-Boltzmann constant in W/(m^2 K^4).
STEFAN_BOLTZMANN = 5.670374419e-8
# The paper's ambient temperature (19.73 degC).
AMBIENT_K = 292.88


@dataclass(frozen=True)
class Boundary:
    """Convection and radiation at the front (heated) and back faces.

    Parameters
    ----------
    h_front_w_m2k, h_back_w_m2k : float
        Convection coefficients in W/(m^2 K) (>= 0). 10 W/(m^2 K) is still air over a
        vertical wall a few cm tall (natural convection, Churchill-Chu order of magnitude).
    emissivity : float
        Total hemispherical emissivity of the front face in [0, 1]. 0.85 is the normal emissivity
        of the paper's black paint.
    ambient_k : float
        Ambient (and initial) temperature in K.
    emissivity_back : float or None
        Back-face emissivity; ``None`` means the same as the front.

    All-zero ``h`` and emissivities give the adiabatic slab.
    """

    h_front_w_m2k: float = 10.0
    h_back_w_m2k: float = 10.0
    emissivity: float = 0.85
    ambient_k: float = AMBIENT_K
    emissivity_back: float | None = None

    def __post_init__(self) -> None:
        for name in ("h_front_w_m2k", "h_back_w_m2k"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise SimulationError(
                    f"boundary.{name} must be a finite number >= 0; got {value!r}"
                )
        for name in ("emissivity", "emissivity_back"):
            value = getattr(self, name)
            if value is not None and not (math.isfinite(value) and 0 <= value <= 1):
                raise SimulationError(f"boundary.{name} must be in [0, 1]; got {value!r}")
        if not (math.isfinite(self.ambient_k) and self.ambient_k > 0):
            raise SimulationError(f"boundary.ambient_k must be > 0 K; got {self.ambient_k!r}")

    @classmethod
    def from_schema(cls, model: BoundaryModel) -> Boundary:
        """The losses of the API model (``h_back_w_m2k`` defaults to the front's)."""
        return cls(
            h_front_w_m2k=model.h_w_m2k,
            h_back_w_m2k=model.h_w_m2k if model.h_back_w_m2k is None else model.h_back_w_m2k,
            emissivity=model.emissivity,
            ambient_k=model.ambient_k,
            emissivity_back=model.emissivity_back,
        )

    @classmethod
    def adiabatic(cls, ambient_k: float = AMBIENT_K) -> Boundary:
        """No losses on either face."""
        return cls(h_front_w_m2k=0.0, h_back_w_m2k=0.0, emissivity=0.0, ambient_k=ambient_k)

    @property
    def eps_back(self) -> float:
        """Back-face emissivity actually used."""
        return self.emissivity if self.emissivity_back is None else self.emissivity_back

    @property
    def h_rad_front_w_m2k(self) -> float:
        """Radiation linearised about ambient, 4 eps sigma T_inf^3, in W/(m^2 K)."""
        return 4.0 * self.emissivity * STEFAN_BOLTZMANN * self.ambient_k**3

    @property
    def h_rad_back_w_m2k(self) -> float:
        return 4.0 * self.eps_back * STEFAN_BOLTZMANN * self.ambient_k**3

    @property
    def h_lin_front_w_m2k(self) -> float:
        """Convection plus linearised radiation at the front in W/(m^2 K)."""
        return self.h_front_w_m2k + self.h_rad_front_w_m2k

    @property
    def h_lin_back_w_m2k(self) -> float:
        return self.h_back_w_m2k + self.h_rad_back_w_m2k

    @property
    def is_adiabatic(self) -> bool:
        return self.h_lin_front_w_m2k == 0.0 and self.h_lin_back_w_m2k == 0.0
