"""``analysis``: PPT phase, blind frequency and wall-thickness map of an uploaded thermogram."""

from __future__ import annotations

import io

import numpy as np
from matplotlib.image import imsave

from api_schemas.kinds.analysis import AnalysisJobRequest, AnalysisResultModel
from service.jobs.context import JobContext
from service.jobs.inputs import load_thermogram
from service.jobs.registry import JobKind
from thermal.analysis import analyse


def _png(image: np.ndarray) -> bytes:
    buf = io.BytesIO()
    imsave(buf, np.nan_to_num(np.asarray(image, dtype=np.float64)), cmap="viridis", format="png")
    return buf.getvalue()


def run(request: AnalysisJobRequest, ctx: JobContext) -> AnalysisResultModel:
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
