"""``thermoplan calibrate camera|hand-eye``: intrinsics from target images, hand-eye mount.

``calibrate camera IMAGES... --pattern checkerboard --columns 9 --rows 6 --spacing-mm 25``
detects the target in each image (PNG/JPEG/TIFF/NPY; raw IR counts are rescaled), calibrates
and prints (or writes with ``--out``) :class:`api_schemas.kinds.calibration.CameraIntrinsicsModel`.
``calibrate hand-eye PAIRS.json --out X.json`` reads ``world_from_flange`` and
``camera_from_target`` (lists of 4 x 4, m) and writes ``flange_from_camera``,
``world_from_target``, the chosen solver and every solver's residuals.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import typer
from pydantic import ValidationError
from rich.progress import BarColumn, Progress, TextColumn

from api_schemas.kinds.calibration import (
    CalibrationPatternModel,
    CameraCalibrationOptionsModel,
    HandEyeOptionsModel,
    HandEyePairsModel,
)

__all__ = ["read_image", "register"]

_IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".npy")


def read_image(path: Path) -> np.ndarray:
    """One image as an array (8/16-bit or float IR frame); BadParameter naming IMAGES."""
    suffix = path.suffix.lower()
    if suffix not in _IMAGE_SUFFIXES:
        raise typer.BadParameter(
            f"{path.name}: unknown image type {suffix!r}; allowed {', '.join(_IMAGE_SUFFIXES)}",
            param_hint="IMAGES",
        )
    if not path.is_file():
        raise typer.BadParameter(f"no such image: {path}", param_hint="IMAGES")
    if suffix == ".npy":
        img = np.load(path)
    elif suffix in (".tif", ".tiff"):
        import tifffile

        img = tifffile.imread(path)
    else:
        import cv2

        img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if img is None or np.asarray(img).ndim not in (2, 3):
        raise typer.BadParameter(f"{path.name}: not a readable 2-D image", param_hint="IMAGES")
    return np.asarray(img)


def _write(doc: str, out: Path | None) -> None:
    if out is None:
        typer.echo(doc)
        return
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(doc)
    typer.echo(f"wrote {out}")


def _camera_options(
    pattern: str, columns: int, rows: int, spacing_mm: float, pixel_pitch_um: float
) -> CameraCalibrationOptionsModel:
    """The calibration options of the CLI flags; BadParameter naming the flag."""
    try:
        pat = CalibrationPatternModel(
            kind=pattern,  # type: ignore[arg-type]
            columns=columns,
            rows=rows,
            spacing_m=spacing_mm * 1e-3,
        )
        return CameraCalibrationOptionsModel(pattern=pat, pixel_pitch_m=pixel_pitch_um * 1e-6)
    except ValidationError as exc:
        e = exc.errors()[0]
        flag = {
            "kind": "--pattern",
            "spacing_m": "--spacing-mm",
            "pixel_pitch_m": "--pixel-pitch-um",
        }
        loc = str(e["loc"][-1]) if e["loc"] else ""
        raise typer.BadParameter(e["msg"], param_hint=flag.get(loc, f"--{loc}")) from exc


def _detect_all(
    images: list[Path], pattern: CalibrationPatternModel
) -> tuple[list[np.ndarray], list[int], tuple[int, int]]:
    """The target's points in every image where it is found, their indices, and the image
    (height, width); one progress bar; BadParameter when the images differ in size."""
    from planning.calibration import detect_pattern

    found, used, size = [], [], None
    with Progress(
        TextColumn("{task.description}"), BarColumn(), TextColumn("{task.completed}/{task.total}")
    ) as bar:
        task = bar.add_task("detecting the target", total=len(images))
        for k, path in enumerate(images):
            img = read_image(path)
            if size is None:
                size = img.shape[:2]
            elif img.shape[:2] != size:
                raise typer.BadParameter(
                    f"{path.name} is {img.shape[:2]}, {images[0].name} is {size}: one camera",
                    param_hint="IMAGES",
                )
            pts = detect_pattern(img, pattern)
            if pts is not None:
                found.append(pts)
                used.append(k)
            bar.advance(task)
    assert size is not None
    return found, used, (int(size[0]), int(size[1]))


def _camera(
    images: list[Path],
    pattern: str,
    columns: int,
    rows: int,
    spacing_mm: float,
    pixel_pitch_um: float,
    out: Path | None,
) -> None:
    from planning.calibration import CalibrationError, calibrate_from_points

    opts = _camera_options(pattern, columns, rows, spacing_mm, pixel_pitch_um)
    found, used, (h, w) = _detect_all(images, opts.pattern)
    try:
        res = calibrate_from_points(found, (w, h), opts, used)
    except CalibrationError as exc:
        raise typer.BadParameter(
            f"{exc} (target found in {len(found)} of {len(images)} images; check --pattern, "
            "--columns, --rows)",
            param_hint="IMAGES",
        ) from exc
    _write(res.model_dump_json(indent=2), out)


def _hand_eye(pairs: Path, out: Path, methods: str | None, refine: bool) -> None:
    from planning.calibration import CalibrationError, calibrate_hand_eye, pairs_from_model

    try:
        model = HandEyePairsModel.model_validate_json(pairs.read_text())
    except OSError as exc:
        raise typer.BadParameter(f"cannot read {pairs}: {exc}", param_hint="PAIRS") from exc
    except ValidationError as exc:
        problems = "; ".join(
            f"{'.'.join(str(p) for p in e['loc'])}: {e['msg']}" for e in exc.errors()[:3]
        )
        raise typer.BadParameter(f"invalid PAIRS.json: {problems}", param_hint="PAIRS") from exc
    try:
        kw: dict[str, Any] = {"refine": refine}
        if methods:
            kw["methods"] = [m.strip() for m in methods.split(",") if m.strip()]
        opts = HandEyeOptionsModel(**kw)
    except ValidationError as exc:
        raise typer.BadParameter(
            "allowed solvers: tsai, park, horaud, andreff, daniilidis (comma-separated)",
            param_hint="--methods",
        ) from exc
    try:
        wf, ct = pairs_from_model(model)
        res = calibrate_hand_eye(wf, ct, opts)
    except CalibrationError as exc:
        raise typer.BadParameter(str(exc), param_hint="PAIRS") from exc
    _write(res.model_dump_json(indent=2), out)
    typer.echo(
        json.dumps(
            {
                "method": res.method,
                "translation_rms_mm": round(res.translation_rms_m * 1e3, 4),
                "rotation_rms_deg": round(float(np.rad2deg(res.rotation_rms_rad)), 5),
            }
        )
    )


def register(app: typer.Typer) -> None:
    group = typer.Typer(help="Calibrate the camera (intrinsics) and its mount (hand-eye).")

    @group.command("camera")
    def camera(
        images: list[Path] = typer.Argument(..., help="Images of the planar target."),
        pattern: str = typer.Option(
            "checkerboard", "--pattern", help="checkerboard, circles or asymmetric_circles."
        ),
        columns: int = typer.Option(9, "--columns", help="Points per row (inner corners)."),
        rows: int = typer.Option(6, "--rows", help="Points per column."),
        spacing_mm: float = typer.Option(25.0, "--spacing-mm", help="Square/circle spacing, mm."),
        pixel_pitch_um: float = typer.Option(17.0, "--pixel-pitch-um", help="Pixel pitch, um."),
        out: Path | None = typer.Option(None, "--out", "-o", help="Write the JSON here."),
    ) -> None:
        """Intrinsics (focal, principal point, distortion) and reprojection error."""
        _camera(images, pattern, columns, rows, spacing_mm, pixel_pitch_um, out)

    @group.command("hand-eye")
    def hand_eye(
        pairs: Path = typer.Argument(
            ..., help="PAIRS.json: world_from_flange, camera_from_target."
        ),
        out: Path = typer.Option(..., "--out", "-o", help="X.json to write."),
        methods: str | None = typer.Option(
            None, "--methods", help="Solvers to compare (default all five), comma-separated."
        ),
        refine: bool = typer.Option(True, "--refine/--no-refine", help="Joint refinement."),
    ) -> None:
        """Camera mount in the flange frame and the target in the world, with residuals."""
        _hand_eye(pairs, out, methods, refine)

    app.add_typer(group, name="calibrate")
