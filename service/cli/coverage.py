"""``thermoplan coverage``: plan the camera views of a part and write JSON + an emission-map PNG."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Literal

import matplotlib
import numpy as np
import trimesh
import typer
from matplotlib.collections import PolyCollection
from matplotlib.figure import Figure

from api_schemas.coverage import CoverageOptionsModel, PartSourceModel
from api_schemas.robot import CellSpecModel
from planning.camera import Camera
from planning.cell import Cell, build_cell
from planning.coverage import CoverageResult, plan_setups
from planning.errors import PartError, PlanningError
from planning.parts import UNIT_SCALE, CadOptions, Part, load_part
from planning.placement import place_part
from planning.robot import load_robot
from service.cli.inputs import PART_HELP, load_part_arg, read_model

__all__ = [
    "load_part_source",
    "parse_setups",
    "part_source",
    "register",
    "render_emission_map",
]


def _project(
    mesh: trimesh.Trimesh, axis: np.ndarray, up: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    right = np.cross(up, axis)
    right /= np.linalg.norm(right)
    up2 = np.cross(axis, right)
    tri = np.asarray(mesh.triangles)
    xy = np.stack([tri @ right, tri @ up2], axis=-1)  # (F, 3, 2)
    depth = tri.mean(axis=1) @ axis
    return xy, depth


def render_emission_map(
    mesh: trimesh.Trimesh,
    face_eps: np.ndarray,
    camera_positions: np.ndarray,
    path: Path,
    title: str,
) -> None:
    """Two opposite views of the mesh, faces coloured by best emissivity (grey = unseen).

    Parameters
    ----------
    mesh : trimesh.Trimesh in the world frame; face_eps (F,) float; camera_positions (n, 3) m.
    """
    centred = np.asarray(mesh.vertices) - mesh.centroid
    axis = np.linalg.svd(centred, full_matrices=False)[2][2]  # thinnest direction of the part
    up = np.array([0.0, 0.0, 1.0])
    if abs(axis @ up) > 0.9:
        up = np.array([1.0, 0.0, 0.0])
    cmap = matplotlib.colormaps["inferno"].copy()
    fig = Figure(figsize=(15, 5.2), dpi=130)
    axes = fig.subplots(1, 2)
    for ax, sign, name in zip(axes, (1.0, -1.0), ("front", "back"), strict=True):
        view = sign * axis  # viewer looks along +view
        xy, depth = _project(mesh, view, up)
        facing = np.asarray(mesh.face_normals) @ view < 0
        order = np.flatnonzero(facing)[np.argsort(-depth[facing])]  # far faces first
        colours = cmap(np.clip((face_eps[order] - 0.5) / 0.35, 0, 1))
        colours[face_eps[order] <= 0] = (0.75, 0.75, 0.75, 1.0)
        ax.add_collection(PolyCollection(list(xy[order]), facecolors=colours, edgecolors="none"))
        rel = camera_positions - mesh.centroid
        on_side = rel @ view < 0
        right = np.cross(up, view)
        right /= np.linalg.norm(right)
        up2 = np.cross(view, right)
        ax.scatter(
            camera_positions[on_side] @ right,
            camera_positions[on_side] @ up2,
            marker="^",
            s=28,
            c="tab:cyan",
            edgecolors="k",
            linewidths=0.5,
            label=f"camera positions on this side ({int(on_side.sum())})",
        )
        # frame the part (cameras further out are clipped; the legend still counts them)
        lo, hi = xy.reshape(-1, 2).min(axis=0), xy.reshape(-1, 2).max(axis=0)
        pad = 0.06 * float(np.max(hi - lo)) + 0.02
        ax.set_xlim(lo[0] - pad, hi[0] + pad)
        ax.set_ylim(lo[1] - pad, hi[1] + pad)
        ax.set_aspect("equal")
        ax.set_title(f"{name} view")
        ax.set_xlabel("m")
        ax.legend(loc="lower right", fontsize=8)
    sm = matplotlib.cm.ScalarMappable(cmap=cmap, norm=matplotlib.colors.Normalize(0.5, 0.85))
    fig.colorbar(sm, ax=axes, label="best emissivity (grey: unseen)", shrink=0.85)
    fig.suptitle(title)
    fig.savefig(path)


def part_source(
    spec: str,
    units: str,
    shell_thickness_m: float | None = None,
    max_edge_m: float | None = None,
    chordal_tolerance_m: float | None = None,
) -> PartSourceModel:
    """The part arguments of the command line as the model a coverage result records."""
    if units not in UNIT_SCALE:
        raise typer.BadParameter(
            f"{units!r}: allowed are {', '.join(UNIT_SCALE)}", param_hint="--units"
        )
    return PartSourceModel(
        path=spec,
        units=units,  # type: ignore[arg-type]
        shell_thickness_m=shell_thickness_m,
        max_edge_m=max_edge_m,
        chordal_tolerance_m=chordal_tolerance_m,
    )


def load_part_source(src: PartSourceModel, flag: str = "--part") -> Part:
    """``demo:NAME`` or a part file, loaded as ``src`` says (errors name ``flag``)."""
    if src.path.startswith("demo:"):
        return load_part_arg(src.path, "m", flag)
    path = Path(src.path)
    if not path.is_file():
        raise typer.BadParameter(f"no such part file: {path}", param_hint=flag)
    try:
        cad = (
            CadOptions(chordal_tolerance_m=src.chordal_tolerance_m)
            if src.chordal_tolerance_m is not None
            else None
        )
        return load_part(
            path,
            src.units,
            shell_thickness_m=src.shell_thickness_m,
            max_edge_m=src.max_edge_m,
            cad=cad,
        )
    except PartError as exc:
        raise typer.BadParameter(str(exc), param_hint=flag) from exc


def parse_setups(text: str) -> int | Literal["auto"]:
    """``auto`` or a number of setups 1..6 (``--setups``)."""
    if text == "auto":
        return "auto"
    if text.isdigit() and 1 <= int(text) <= 6:
        return int(text)
    raise typer.BadParameter(f"{text!r}: allowed 'auto' or 1..6", param_hint="--setups")


_UNITS_HELP = "Units of a mesh file: m, cm, mm or in (a STEP/IGES file declares its own)."

# one alias per option (typer reads the help from the Annotated metadata)
_Part = Annotated[str, typer.Option(help=PART_HELP)]
_Units = Annotated[str, typer.Option(help=_UNITS_HELP)]
_Options = Annotated[
    Path | None,
    typer.Option(help="CoverageOptionsModel as JSON or YAML (camera, emissivity, targets...)."),
]
_Out = Annotated[Path, typer.Option(help="Result JSON (api_schemas CoverageResultModel).")]
_Png = Annotated[Path | None, typer.Option(help="Emission-map PNG (default: next to --out).")]
_Cell = Annotated[
    Path | None,
    typer.Option(help="CellSpecModel as JSON or YAML (table, fixture, keep-outs); default cell."),
]
_Placement = Annotated[bool, typer.Option(help="Search part placements first (slower).")]
_Setups = Annotated[
    str,
    typer.Option(
        help="Clampings: 'auto' (turn the part and plan again while the union is below "
        "the coverage target) or a number 1..6."
    ),
]
_Shell = Annotated[
    float | None,
    typer.Option(help="Nominal wall of every face, m (an open panel or skin states it here)."),
]
_MaxEdge = Annotated[
    float | None, typer.Option(help="Split triangles longer than this, m (CAD default 0.01).")
]
_Chordal = Annotated[
    float | None,
    typer.Option(help="STEP/IGES meshing: largest distance to the exact surface, m (1e-4)."),
]


def _plan(
    the_part: Part,
    layout: CellSpecModel,
    cam: Camera,
    model: CoverageOptionsModel,
    n_setups: int | Literal["auto"],
    placement: bool,
) -> tuple[Cell, CoverageResult]:
    """The cell (placed when asked) and the coverage plan; a planning error exits with 2."""
    try:
        the_cell = build_cell(load_robot("kr16_2"), the_part, spec=layout)
        if placement:
            best = place_part(the_part, the_cell, cam).best
            the_cell = the_cell.with_part_pose(best.part_pose)
            typer.echo(
                f"placement: offset {best.offset_m} m, yaw {best.yaw_rad:.3f} rad, "
                f"flipped {best.flipped}"
            )
        res = plan_setups(
            the_part,
            the_cell,
            cam,
            model,
            n_setups,
            progress=lambda s, f, m: typer.echo(f"[{s}] {m}") if f >= 1.0 else None,
        )
    except PlanningError as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(code=2) from exc
    return the_cell, res


def _emission_map(the_part: Part, the_cell: Cell, res: CoverageResult, png_path: Path) -> None:
    cams = np.array([v.pose[:3, 3] for v in res.viewpoints[: _first_setup(res)]])
    render_emission_map(
        the_cell.world_mesh_of_part(),
        res.face_best_emissivity,
        cams.reshape(-1, 3),
        png_path,
        f"{the_part.name}: {len(res.viewpoints)} views in {max(1, len(res.setups))} "
        f"setup(s), {100 * res.area_coverage:.1f} % seen, mean emissivity "
        f"{res.mean_emissivity:.3f}",
    )


def register(app: typer.Typer) -> None:
    """Add ``thermoplan coverage``."""

    @app.command("coverage")
    def coverage_cmd(
        part: _Part = "demo:bicycle-frame",
        units: _Units = "m",
        options: _Options = None,
        out: _Out = ...,  # type: ignore[assignment]  # required (typer reads ... so)
        png: _Png = None,
        cell: _Cell = None,
        placement: _Placement = False,
        setups: _Setups = "1",
        shell_thickness_m: _Shell = None,
        max_edge_m: _MaxEdge = None,
        chordal_tolerance_m: _Chordal = None,
    ) -> None:
        """Plan the views covering the part at the best directional emissivity."""
        model = read_model(CoverageOptionsModel, options, "--options")
        layout = read_model(CellSpecModel, cell, "--cell")
        n_setups = parse_setups(setups)
        src = part_source(part, units, shell_thickness_m, max_edge_m, chordal_tolerance_m)
        the_part = load_part_source(src)
        for w in the_part.warnings:
            typer.echo(f"part: {w}", err=True)
        cam = Camera.from_schema(model.camera)
        the_cell, res = _plan(the_part, layout, cam, model, n_setups, placement)
        out.parent.mkdir(parents=True, exist_ok=True)
        src = src.model_copy(update={"sha256": the_part.sha256})
        doc = res.to_schema().model_copy(update={"part_source": src, "cell": layout})
        out.write_text(doc.model_dump_json(indent=1))
        png_path = png or out.with_suffix(".png")
        _emission_map(the_part, the_cell, res, png_path)
        for st in res.setups if len(res.setups) > 1 else ():
            typer.echo(st.instruction)
        typer.echo(
            f"{len(res.viewpoints)} views (greedy {res.stats.greedy_viewpoints}, LP bound "
            f"{res.lower_bound:.1f}), coverage {res.area_coverage:.3f}, mean emissivity "
            f"{res.mean_emissivity:.3f} -> {out}, {png_path}"
        )


def _first_setup(res: CoverageResult) -> int:
    """Number of views of the first setup (the map is drawn in its part pose)."""
    return len(res.setups[0].viewpoint_indices) if res.setups else len(res.viewpoints)
