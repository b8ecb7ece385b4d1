"""FEMU: finite-element model updating: least squares on residuals, ARS on black boxes.

- :mod:`~thermal.femu.gray_ga`: the Gray-coded genetic algorithm (any batch function).
- :mod:`~thermal.femu.evaluator`: FE runs in batches through an executor, cached by input.
- :mod:`~thermal.femu.surrogate`: scattered linear interpolation over the runs.
- :mod:`~thermal.femu.ars`: ``ars_minimize``, the adaptive response surface.
- :mod:`~thermal.femu.lsq`: ``lsq_minimize``, trust-region least squares on a residual (the
  Jacobian's FE runs in one batch).
- :mod:`~thermal.femu.misfit`: is a fit at the noise floor? (the misfit flag, the loss model).
- :mod:`~thermal.femu.wellposed`: majority-vote clusters and the ill-posedness check.
- :mod:`~thermal.femu.objective`: the thickness pipeline on a simulated, noisy thermogram.
- :mod:`~thermal.femu.design`: excitation design (thickness error, time per view, Pareto set).
- :mod:`~thermal.femu.material`: material updating against a measured thermogram.
- :mod:`~thermal.femu.problem`: a FEMU SPEC run end to end (CLI and job kind).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from api_schemas.lazy import lazy_getattr
from thermal.femu.ars import ARSCall, ARSOptions, ARSResult, ars_minimize
from thermal.femu.evaluator import BatchEvaluator, Evaluation, FERun
from thermal.femu.gray_ga import GAOptions, GAResult, gray_ga_minimize
from thermal.femu.lsq import LSQOptions, LSQResult, lsq_minimize

if TYPE_CHECKING:
    from thermal.femu.design_robust import RobustScore, RobustTarget, robust_score
    from thermal.femu.material import structural_diffusivity, with_diffusivity
    from thermal.femu.problem import convergence_png, run_femu

# The end-to-end runs (a SPEC, the robust design, material updating) load on first use: they
# import the thickness pipeline, and the optimisers above are used without it.
_MODULE = {
    **dict.fromkeys(("RobustScore", "RobustTarget", "robust_score"), "design_robust"),
    **dict.fromkeys(("structural_diffusivity", "with_diffusivity"), "material"),
    **dict.fromkeys(("convergence_png", "run_femu"), "problem"),
}


__getattr__ = lazy_getattr(__name__, _MODULE)


__all__ = [
    "ARSCall",
    "ARSOptions",
    "ARSResult",
    "BatchEvaluator",
    "Evaluation",
    "FERun",
    "GAOptions",
    "GAResult",
    "LSQOptions",
    "LSQResult",
    "RobustScore",
    "RobustTarget",
    "ars_minimize",
    "convergence_png",
    "gray_ga_minimize",
    "lsq_minimize",
    "robust_score",
    "run_femu",
    "structural_diffusivity",
    "with_diffusivity",
]
