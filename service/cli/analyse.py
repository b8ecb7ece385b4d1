"""``thermoplan analyse THERMOGRAM --out DIR``: thickness, defect and phase maps of a recording.

Every option maps to a field of :class:`api_schemas.analysis.AnalysisOptionsModel` (the flag is
the field name with dashes); its validation is the model's, and every error names the flag.
"""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Annotated, Any

import typer
from pydantic import ValidationError

from api_schemas.analysis import AnalysisOptionsModel
from thermal.errors import ThermalError

__all__ = ["flag_of", "register"]

HELP = """Cold-frame subtraction, PPT, wall thickness, model-adequacy and defect maps.

Writes phase.npy, thickness_m.npy, thickness_sigma_m.npy (1-sigma), confidence.npy,
flags.npy (0 ok, 1 thin, 2 defect, 3 unresolved), reasons.npy, defects.npy, defect_score.npy, phase.png, thickness.png,
defects.png and summary.json (flag and reason counts, excitation, material, defects).

Which options matter:

- every method: --excitation / --pulse-s (when the file does not say), --diffusivity-m2s
  (the slab model; without it the paper's CFRP laminate), --reference, --cold-frames,
  --pixel-pitch-m (lateral-flow check, when the file does not say).

- --method model (default): --grid-min-m / --grid-max-m / --grid-size (the model table),
  --fit-material (losses, lag and diffusion time fitted on the sound area),
  --nominal-thickness-m (the sound area's curve, --reference or found, becomes the model
  input; with --fit-material: the diffusivity is fitted), --max-misfit (adequacy check).
  A step heated to the end without a nominal: when the stated step misses the sound curve
  (a real lamp warms up and drifts), that curve is the input with the sound wall beyond the
  record's reach (semi-infinite; summary material.semi_infinite_reference_m), and the walls
  resolved there are wall-loss defects.

- --method blind: --c1 (default pi/2 from the pulse start, 1.82 for the cooling),
  --calibrate-c1, --window, --extension, --zero-pad-factor.

- defects: --defect-image, --defect-threshold.
"""


def flag_of(field: str) -> str:
    """The CLI flag of an options field (``min_thickness_m`` -> ``--min-thickness-m``)."""
    return "--" + field.replace("_", "-")


# Only the names a library message can carry as Python identifiers (with an underscore):
# plain words such as "reference" or "excitation" are prose, and a name already written as a
# flag ("--excitation") is left alone (it was once rewritten to "----excitation").
_FIELD_NAMES = sorted(
    (f for f in (*AnalysisOptionsModel.model_fields, "frame_rate_hz") if "_" in f),
    key=len,
    reverse=True,
)
_FIELD_RE = re.compile(r"(?<![-\w])(" + "|".join(re.escape(f) for f in _FIELD_NAMES) + r")\b")


def _with_flags(message: str) -> str:
    """A library message with its Python argument names written as the CLI flags."""
    return _FIELD_RE.sub(lambda m: flag_of(m.group(1)), message)


def _fail(message: str) -> typer.Exit:
    typer.echo(f"error: {message}", err=True)
    return typer.Exit(code=2)


def _parse_box(text: str | None) -> tuple[int, int, int, int] | None:
    if text is None:
        return None
    parts = text.split(",")
    message = f"--reference: expected x0,y0,x1,y1 in integer pixels; got {text!r}"
    if len(parts) != 4:
        raise _fail(message)
    try:
        x0, y0, x1, y1 = (int(p) for p in parts)
    except ValueError as exc:  # int() of a non-integer
        raise _fail(message) from exc
    return x0, y0, x1, y1


def _options(values: dict[str, Any]) -> AnalysisOptionsModel:
    try:
        return AnalysisOptionsModel(**values)
    except ValidationError as exc:
        err = exc.errors()[0]
        field = str(err["loc"][0]) if err["loc"] else "?"
        raise _fail(f"{flag_of(field)}: {err['msg']} (got {err.get('input')!r})") from exc


# one alias per parameter (typer reads the help from the Annotated metadata)
_Thermogram = Annotated[Path, typer.Argument(help="Thermogram: .h5/.hdf5, .npy, .npz, .tif, .mat")]
_Out = Annotated[Path, typer.Option("--out", help="Output folder (created).")]
_Method = Annotated[str, typer.Option("--method", help="model | blind")]
_Model = Annotated[str, typer.Option("--model", help="auto | slab | quadrupole_paper_cfrp")]
_DiffusivityM2s = Annotated[
    float | None,
    typer.Option("--diffusivity-m2s", help="Through-thickness diffusivity, m^2/s (all methods)."),
]
_Excitation = Annotated[
    str | None, typer.Option("--excitation", help="flash | pulse | step (default: from the file).")
]
_PulseS = Annotated[
    float | None,
    typer.Option("--pulse-s", help="Pulse length / step on-time, s (default: the file's)."),
]
_LagS = Annotated[float | None, typer.Option("--lag-s", help="Flux lag, s.")]
_FitMaterial = Annotated[
    bool,
    typer.Option(
        "--fit-material", help="Model: fit losses, lag, diffusion time on the sound area."
    ),
]
_NominalThicknessM = Annotated[
    float | None,
    typer.Option("--nominal-thickness-m", help="Sound reference's thickness, m (see above)."),
]
_PixelPitchM = Annotated[
    float | None,
    typer.Option(
        "--pixel-pitch-m",
        help="Pixel pitch on the part, m (lateral-flow check; default: the file's).",
    ),
]
_Reference = Annotated[
    str | None,
    typer.Option("--reference", help="Sound area x0,y0,x1,y1 in pixels (default: estimated)."),
]
_FrameRateHz = Annotated[
    float | None,
    typer.Option("--frame-rate-hz", help="Frame rate when the file has none (.npy, .tif)."),
]
_ColdFrames = Annotated[int, typer.Option("--cold-frames", help="Cold frames averaged.")]
_C1 = Annotated[float | None, typer.Option("--c1", help="Blind: constant C1.")]
_CalibrateC1 = Annotated[
    bool, typer.Option("--calibrate-c1", help="Blind: fit C1 on the model over resolvable walls.")
]
_Window = Annotated[
    str, typer.Option("--window", help="auto | cooling | from_pulse_start (PPT window start).")
]
_Extension = Annotated[str, typer.Option("--extension", help="auto | periodic | hold")]
_MinThicknessM = Annotated[
    float | None,
    typer.Option("--min-thickness-m", help="Design minimum, m: thinner walls are 'thin'."),
]
_MaxMisfit = Annotated[
    float, typer.Option("--max-misfit", help="Adequacy: larger relative residual is 'unresolved'.")
]
_DefectImage = Annotated[
    str, typer.Option("--defect-image", help="Defects: log_slope (default) | phase (bin 1).")
]
_DefectThreshold = Annotated[
    float, typer.Option("--defect-threshold", help="Defects: robust z against the sound area.")
]


def register(app: typer.Typer) -> None:
    @app.command("analyse", help=HELP)
    def analyse_cmd(
        thermogram: _Thermogram,
        out: _Out,
        method: _Method = "model",
        model: _Model = "auto",
        diffusivity_m2s: _DiffusivityM2s = None,
        excitation: _Excitation = None,
        pulse_s: _PulseS = None,
        lag_s: _LagS = None,
        fit_material: _FitMaterial = False,
        nominal_thickness_m: _NominalThicknessM = None,
        pixel_pitch_m: _PixelPitchM = None,
        reference: _Reference = None,
        frame_rate_hz: _FrameRateHz = None,
        cold_frames: _ColdFrames = 40,
        c1: _C1 = None,
        calibrate_c1: _CalibrateC1 = False,
        window: _Window = "auto",
        extension: _Extension = "auto",
        min_thickness_m: _MinThicknessM = None,
        max_misfit: _MaxMisfit = 0.02,
        defect_image: _DefectImage = "log_slope",
        defect_threshold: _DefectThreshold = 3.0,
    ) -> None:
        # Every parameter named after an options field is that field (the flag's name).
        values = {k: v for k, v in locals().items() if k in AnalysisOptionsModel.model_fields}
        values["reference"] = _parse_box(reference)
        opts = _options(values)
        # Imported here, not at the top: every ``thermoplan`` command (serve, worker) imports
        # this module to register, and the processing stack (scipy, matplotlib) would add
        # ~2 s to each start-up (0.5 s -> 2.5 s measured).
        from service.cli.analyse_outputs import run_analysis

        try:
            summary = run_analysis(thermogram, out, opts, frame_rate_hz)
        except ThermalError as exc:
            raise _fail(_with_flags(str(exc))) from exc
        typer.echo(json.dumps(summary))
