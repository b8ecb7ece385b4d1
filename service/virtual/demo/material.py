"""Material updating on a reference area of the demo: FEMU (``thermal.femu``, material mode)
fits the laminate's through-thickness diffusivity, absorbed fraction and convection on a sound
wall of known thickness in one twin thermogram; every view is then processed with the fitted
laminate.

The reference is the seat tube's Table 2 location (a sound 2.64 mm wall whose diffusion time
falls inside the record; the down tube carries the hidden defect, the 4 mm walls resolve it
late) seen from the pose that records it. The lamp and the camera are known instruments, the
material is not: the pixels' mean rise is the wall's response to the mean of the irradiance
the lamp model puts on their faces times their directional emissivity (a known incident flux),
so the fitted absorbed fraction is the surface's.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from api_schemas.analysis import AnalysisOptionsModel
from api_schemas.kinds.femu import FemuResultModel, FemuSpecModel
from api_schemas.twin import TwinOptionsModel
from planning.parts import Part
from service.errors import TwinError
from service.virtual.twin.camera import DigitalTwin
from service.virtual.twin.evaluate import TABLE2, location_faces
from service.virtual.twin.flux import WallFlux, absorbed_flux_w_m2
from thermal.femu import run_femu, structural_diffusivity, with_diffusivity
from thermal.laminate import paper_cfrp
from thermal.thermogram import Thermogram

__all__ = ["REFERENCE_TUBE", "ReferenceFit", "fit_reference_material", "reference_thermogram"]

REFERENCE_TUBE = "seat_tube"
# Search box around the paper laminate: diffusivity x0.5-x2, absorbed fraction of a matt
# paint 0.5-1, free convection to light draught 2-30 W/(m^2 K).
_DIFFUSIVITY_SPAN = (0.5, 2.0)
_ABSORBED = (0.5, 1.0)
_H_W_M2K = (2.0, 30.0)


@dataclass(frozen=True)
class ReferenceFit:
    """The fitted material against the twin's truth, and the analysis options it gives.

    fitted / true: ``diffusivity_m2s`` (structural plies), ``absorbed_fraction``, ``h_w_m2k``;
    laminate_diffusivity_m2s the effective diffusivity (paint included) of the reference wall,
    fitted and true; analysis the options every view is processed with (the paper laminate
    with the fitted diffusivity); pixels the reference pixels; pose_index the recording pose.
    """

    tube: str
    pose_index: int
    pixels: int
    fitted: dict[str, float]
    true: dict[str, float]
    laminate_diffusivity_fitted_m2s: float
    laminate_diffusivity_true_m2s: float
    femu: FemuResultModel
    analysis: AnalysisOptionsModel

    @property
    def relative_errors(self) -> dict[str, float]:
        return {k: self.fitted[k] / self.true[k] - 1.0 for k in self.fitted}


def reference_thermogram(
    part: Part, twin: DigitalTwin, pose: np.ndarray, index: int, tube: str = REFERENCE_TUBE
) -> tuple[Thermogram, float]:
    """The reference area's pixels of one twin record and the incident flux of their mean.

    Each pixel's rise is g u(t), with g = lamp irradiance x emissivity of its face and u the
    wall's response to a unit absorbed flux, so the pixels' mean rise is mean(g) u(t): the
    plain mean (the least noisy estimate of u) is the curve of the incident flux mean(g).

    Returns
    -------
    thermogram : frames (n, 1, m) float64 K, the m pixels on the location's faces.
    incident_w_m2 : mean(g), W/m^2.
    """
    loc = next(t for t in TABLE2 if t.tube == tube)
    cap = twin.capture(pose, index, patches=())  # the 1-D twin: the reference's own physics
    faces = cap.face_ids.ravel()
    on = np.flatnonzero(np.isin(faces, location_faces(part, loc)))
    if on.size == 0:
        raise TwinError(f"the pose {index} does not see the {tube} reference area")
    mesh = twin.mesh
    f = faces[on]
    irr = absorbed_flux_w_m2(twin.lamp, 1.0, pose, mesh.triangles_center[f], mesh.face_normals[f])
    g = irr * cap.emissivity.ravel()[on]
    th = cap.thermogram
    frames = np.asarray(th.frames, dtype=np.float64).reshape(th.n_frames, -1)[:, on]
    out = dataclasses.replace(
        th, frames=frames[:, None, :], metadata={**th.metadata, "reference": tube}
    )
    return out, float(g.mean())


def _material_spec(
    opts: TwinOptionsModel, nominal_m: float, incident: float, budget: int, seed: int
) -> FemuSpecModel:
    """The FEMU material-mode spec of the reference wall, priors around the paper laminate."""
    alpha0 = structural_diffusivity(paper_cfrp(nominal_m))  # the prior: the paper laminate
    exc = opts.excitation
    return FemuSpecModel.model_validate(
        {
            "laminate": {"preset": "paper_cfrp", "thickness_m": nominal_m},
            "model": "quadrupole",
            "excitation": {
                "power_w": exc.power_w,
                "pulse_s": exc.pulse_s,
                "lag_s": exc.lag_s,
                "absorbed_fraction": 1.0,  # the flux below is the incident one
                "absorbed_flux_w_m2": incident,
            },
            "boundary": opts.boundary.model_dump(),
            "sampling": opts.sampling.model_dump(),
            "mode": "material",
            "parameters": {
                "diffusivity_m2s": [alpha0 * _DIFFUSIVITY_SPAN[0], alpha0 * _DIFFUSIVITY_SPAN[1]],
                "absorbed_fraction": list(_ABSORBED),
                "h_w_m2k": list(_H_W_M2K),
            },
            "budget": budget,
            "seed": seed,
        }
    )


def fit_reference_material(
    part: Part,
    twin: DigitalTwin,
    poses: list[np.ndarray],
    flux: WallFlux,
    nominal_m: float,
    budget: int = 40,
    seed: int = 0,
) -> ReferenceFit:
    """FEMU material updating on the reference wall of ``flux`` (its recording pose)."""
    opts: TwinOptionsModel = twin.options
    measured, incident = reference_thermogram(
        part, twin, poses[flux.pose_index], flux.pose_index, flux.tube
    )
    exc = opts.excitation
    spec = _material_spec(opts, nominal_m, incident, budget, seed)
    result = run_femu(spec, measured=measured)
    fitted = dict(result.optimum)
    assert result.material is not None  # material mode always reports its material
    # the processing's paper laminate (its own thickness) with the fitted plies
    processing = with_diffusivity(paper_cfrp(), fitted["diffusivity_m2s"])
    analysis = AnalysisOptionsModel(
        method="model",
        model="quadrupole_paper_cfrp",
        diffusivity_m2s=processing.diffusivity_through_m2s,
        cold_frames=opts.sampling.cold_frames,
    )
    return ReferenceFit(
        tube=flux.tube,
        pose_index=flux.pose_index,
        pixels=int(measured.frames.shape[2]),
        fitted=fitted,
        true={
            "diffusivity_m2s": structural_diffusivity(twin.laminate(nominal_m)),
            "absorbed_fraction": exc.absorbed_fraction,
            "h_w_m2k": opts.boundary.h_w_m2k,
        },
        laminate_diffusivity_fitted_m2s=result.material.laminate_diffusivity_m2s,
        laminate_diffusivity_true_m2s=twin.laminate(nominal_m).diffusivity_through_m2s,
        femu=result,
        analysis=analysis,
    )
