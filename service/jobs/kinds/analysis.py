"""``analysis``: PPT phase, blind frequency and wall-thickness map of an uploaded thermogram."""

from __future__ import annotations

import io

import numpy as np

from api_schemas.analysis import AnalysisResultModel
from api_schemas.jobs import AnalysisJobRequest
from service.jobs.context import JobContext
from service.jobs.inputs import load_thermogram
from service.jobs.registry import JobKind


def _png(image: np.ndarray) -> bytes:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    buf = io.BytesIO()
    plt.imsave(
        buf, np.nan_to_num(np.asarray(image, dtype=np.float64)), cmap="viridis", format="png"
    )
    return buf.getvalue()


def run(request: AnalysisJobRequest, ctx: JobContext) -> AnalysisResultModel:
    from thermal.analysis import analyse

    ctx.progress("load", 0.0, "reading the thermogram")
    tg = load_thermogram(request.thermogram_id, ctx)
    result = analyse(tg, request.options, ctx.progress)
    thickness = np.asarray(result.thickness.thickness_m, dtype=np.float64)
    buf = io.StringIO()
    np.savetxt(buf, thickness, delimiter=",", fmt="%.6g")
    ctx.add_artifact("thickness_m.csv", "text/csv", buf.getvalue().encode())
    ctx.add_artifact("phase.png", "image/png", _png(result.display_phase))
    return result.to_schema()


KIND = JobKind(
    name="analysis",
    request_model=AnalysisJobRequest,
    result_model=AnalysisResultModel,
    run=run,
    summary="Pulsed phase thermography and thickness map of a thermogram.",
)
