"""``femu``: excitation design or material updating; FE batches run on ``ctx.executor``.

Material mode fits by least squares unless ``spec.solver='ars'`` (each Jacobian's runs are one
batch on the executor) and its result says whether the misfit is at the record's noise floor
(``material.misfit_flag``, ``rms_misfit_k``, ``noise_k``, ``misfit_reason``).

Progress is reported after every FE batch, and a cancel takes effect between batches (the
progress call raises ``JobCancelled``). The measured thermogram of material mode is loaded
here from the thermogram store by id (``spec.measured``, a client-side path, is refused).
"""

from __future__ import annotations

from api_schemas.kinds.femu import FemuJobRequest, FemuResultModel
from service.errors import JobInputError
from service.jobs.context import JobContext
from service.jobs.inputs import load_thermogram
from service.jobs.registry import JobKind
from thermal.femu import convergence_png, run_femu
from thermal.thermogram import Thermogram

__all__ = ["KIND", "run"]


def _measured(request: FemuJobRequest, ctx: JobContext) -> Thermogram | None:
    if request.spec.measured is not None:
        raise JobInputError(
            "spec.measured: a file path is a CLI input; upload the thermogram "
            "(POST /v1/thermograms) and give measured_thermogram_id"
        )
    if request.spec.mode != "material":
        return None
    tid = request.measured_thermogram_id
    if tid is None:
        raise JobInputError("measured_thermogram_id: required for spec.mode='material'")
    if ctx.store.get_resource("thermogram", tid) is None:
        raise JobInputError(f"measured_thermogram_id: no thermogram {tid} is stored")
    return load_thermogram(tid, ctx)


def run(request: FemuJobRequest, ctx: JobContext) -> FemuResultModel:
    spec = request.spec
    measured = _measured(request, ctx)
    ctx.progress("femu", 0.0, f"{spec.mode}: up to {spec.budget} FE runs")

    def on_batch(batch: int, calls: int, best: float) -> None:
        ctx.progress(
            "femu", calls / spec.budget, f"batch {batch}: {calls} FE runs, best {best:.4g}"
        )

    # A ThermalError (bad parameters for this laminate) is reported by the worker as input.
    result = run_femu(spec, measured, ctx.executor, on_batch)
    ctx.add_artifact("convergence.png", "image/png", convergence_png(result))
    return result  # the worker stores it as the result.json artifact


KIND = JobKind(
    name="femu",
    request_model=FemuJobRequest,
    result_model=FemuResultModel,
    run=run,
    summary="FEMU: excitation design or material updating (FE runs on the executor).",
)
