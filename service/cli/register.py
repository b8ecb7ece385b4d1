"""``thermoplan register SCAN --part PART --out REG.json``: the part's pose from a depth scan.

SCAN is a PLY, PCD or XYZ point cloud in the world (robot base) frame; PART is ``demo:NAME``
(or a bare demo name) or a mesh file. The nominal pose is the cell layout's placement
(``--cell`` a CellSpecModel JSON/YAML, default the standard cell). REG.json is
:class:`api_schemas.kinds.registration.RegistrationResultModel` (``world_from_part``,
``fitness``, ``rmse_m``, ...). A scan that does not match the part exits with code 2.
"""

from __future__ import annotations

import json
from pathlib import Path

import typer

__all__ = ["register"]


def _run(
    scan: Path,
    part_spec: str,
    out: Path,
    units: str,
    scan_units: str,
    cell: Path | None,
    yaw_hypotheses: int,
) -> None:
    from rich.console import Console

    from api_schemas.kinds.registration import RegistrationOptionsModel
    from api_schemas.robot import CellSpecModel
    from planning.cell import default_part_pose
    from planning.errors import PartError
    from planning.parts import demo_part_names
    from planning.registration import RegistrationError, ScanMismatchError, read_scan, register_scan
    from service.cli.coverage import load_part_arg
    from service.cli.inputs import read_model

    for flag, value in (("--units", units), ("--scan-units", scan_units)):
        if value not in ("m", "mm"):
            raise typer.BadParameter(f"{value!r}: allowed m or mm", param_hint=flag)
    if not 1 <= yaw_hypotheses <= 72:
        raise typer.BadParameter("allowed 1..72", param_hint="--yaw-hypotheses")
    spec = f"demo:{part_spec}" if part_spec in demo_part_names() else part_spec
    try:
        part = load_part_arg(spec, units)
    except PartError as exc:
        raise typer.BadParameter(str(exc), param_hint="--part") from exc
    try:
        points = read_scan(scan, 1e-3 if scan_units == "mm" else 1.0)
    except RegistrationError as exc:
        raise typer.BadParameter(str(exc), param_hint="SCAN") from exc
    nominal = default_part_pose(part, read_model(CellSpecModel, cell, "--cell"))
    console = Console(stderr=True)
    with console.status(f"registering {len(points)} points against {part.name}"):
        try:
            res = register_scan(
                points, part.mesh, nominal, RegistrationOptionsModel(yaw_hypotheses=yaw_hypotheses)
            )
        except ScanMismatchError as exc:
            raise typer.BadParameter(str(exc), param_hint="SCAN") from exc
        except RegistrationError as exc:
            raise typer.BadParameter(str(exc), param_hint="SCAN") from exc
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(res.model_dump_json(indent=2))
    typer.echo(
        json.dumps(
            {
                "out": str(out),
                "fitness": round(res.fitness, 4),
                "rmse_mm": round(res.rmse_m * 1e3, 4),
                "correction_mm": round(res.correction_m * 1e3, 3),
                "wall_time_s": round(res.wall_time_s, 2),
            }
        )
    )


def register(app: typer.Typer) -> None:
    @app.command("register")
    def register_cmd(
        scan: Path = typer.Argument(..., help="Point cloud (.ply, .pcd, .xyz) in the world frame."),
        part: str = typer.Option(..., "--part", help="demo:NAME, a demo name, or a mesh file."),
        out: Path = typer.Option(..., "--out", "-o", help="REG.json to write."),
        units: str = typer.Option("m", "--units", help="Unit of a mesh file: m or mm."),
        scan_units: str = typer.Option("m", "--scan-units", help="Unit of the scan: m or mm."),
        cell: Path | None = typer.Option(None, "--cell", help="Cell layout (CellSpecModel)."),
        yaw_hypotheses: int = typer.Option(
            12, "--yaw-hypotheses", help="Yaw steps of the global initialisation (1..72)."
        ),
    ) -> None:
        """Register a depth scan against the part mesh: world_from_part, fitness, RMSE."""
        _run(scan, part, out, units, scan_units, cell, yaw_hypotheses)
