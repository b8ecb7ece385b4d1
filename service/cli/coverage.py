"""``thermoplan coverage``: plan the camera views of a part and write JSON + an emission-map PNG."""

from __future__ import annotations

from pathlib import Path

import matplotlib
import numpy as np
import trimesh
import typer
from matplotlib.collections import PolyCollection
from matplotlib.figure import Figure

from api_schemas.coverage import CoverageOptionsModel
from api_schemas.robot import CellSpecModel
from planning.camera import Camera
from planning.cell import build_cell
from planning.coverage import plan_coverage
from planning.errors import PlanningError
from planning.placement import place_part
from planning.robot import load_robot
from service.cli.inputs import PART_HELP, load_part_arg, read_model

__all__ = ["register", "render_emission_map"]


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


def register(app: typer.Typer) -> None:
    """Add ``thermoplan coverage``."""

    @app.command("coverage")
    def coverage_cmd(
        part: str = typer.Option("demo:bicycle-frame", help=PART_HELP),
        units: str = typer.Option("m", help="Units of a mesh file: m or mm."),
        options: Path | None = typer.Option(
            None, help="CoverageOptionsModel as JSON or YAML (camera, emissivity, targets...)."
        ),
        out: Path = typer.Option(..., help="Result JSON (api_schemas CoverageResultModel)."),
        png: Path | None = typer.Option(None, help="Emission-map PNG (default: next to --out)."),
        cell: Path | None = typer.Option(
            None, help="CellSpecModel as JSON or YAML (table, fixture, keep-outs); default cell."
        ),
        placement: bool = typer.Option(False, help="Search part placements first (slower)."),
    ) -> None:
        """Plan the views covering the part at the best directional emissivity."""
        model = read_model(CoverageOptionsModel, options, "--options")
        layout = read_model(CellSpecModel, cell, "--cell")
        the_part = load_part_arg(part, units)
        cam = Camera.from_schema(model.camera)
        try:
            the_cell = build_cell(load_robot("kr16_2"), the_part, spec=layout)
            if placement:
                best = place_part(the_part, the_cell, cam).best
                the_cell = the_cell.with_part_pose(best.part_pose)
                typer.echo(
                    f"placement: offset {best.offset_m} m, yaw {best.yaw_rad:.3f} rad, "
                    f"flipped {best.flipped}"
                )
            res = plan_coverage(
                the_part,
                the_cell,
                cam,
                model,
                progress=lambda s, f, m: typer.echo(f"[{s}] {m}") if f >= 1.0 else None,
            )
        except PlanningError as exc:
            typer.echo(f"error: {exc}", err=True)
            raise typer.Exit(code=2) from exc
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(res.to_schema().model_dump_json(indent=1))
        png_path = png or out.with_suffix(".png")
        cams = np.array([v.pose[:3, 3] for v in res.viewpoints]).reshape(-1, 3)
        render_emission_map(
            the_cell.world_mesh_of_part(),
            res.face_best_emissivity,
            cams,
            png_path,
            f"{the_part.name}: {len(res.viewpoints)} views, "
            f"{100 * res.area_coverage:.1f} % seen, mean emissivity {res.mean_emissivity:.3f}",
        )
        typer.echo(
            f"{len(res.viewpoints)} views (greedy {res.stats.greedy_viewpoints}, LP bound "
            f"{res.lower_bound:.1f}), coverage {res.area_coverage:.3f}, mean emissivity "
            f"{res.mean_emissivity:.3f} -> {out}, {png_path}"
        )
