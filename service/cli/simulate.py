"""``thermoplan simulate SPEC.json --out FILE.h5|.npz``: run a forward thermal simulation.

The SPEC is :class:`api_schemas.thermal.SimulationSpecModel` (the ``simulation`` job's options).
The output file holds ``times_s`` (n,) and the front-face ``temperature_k`` (n,) at the
measurement point (fe3d also writes ``temperature_points_k`` (n, n_points)); a PNG of the curve
is written next to it. The summary (``ThermogramSummaryModel``) is printed as JSON.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import typer

__all__ = ["register", "run_spec_file", "write_curve"]


def write_curve(
    path: Path,
    times_s: np.ndarray,
    temperature_k: np.ndarray,
    points_k: np.ndarray | None,
    attrs: dict[str, object],
) -> None:
    """Write the curve as HDF5 (``.h5``/``.hdf5``) or NPZ (``.npz``)."""
    suffix = path.suffix.lower()
    path.parent.mkdir(parents=True, exist_ok=True)
    if suffix in (".h5", ".hdf5"):
        import h5py

        with h5py.File(path, "w") as f:
            f.create_dataset("times_s", data=times_s)
            f.create_dataset("temperature_k", data=temperature_k)
            if points_k is not None:
                f.create_dataset("temperature_points_k", data=points_k)
            for key, value in attrs.items():
                if value is not None:
                    f.attrs[key] = value
    elif suffix == ".npz":
        extra: dict[str, Any] = {} if points_k is None else {"temperature_points_k": points_k}
        np.savez(
            path,
            times_s=times_s,
            temperature_k=temperature_k,
            summary=np.array(json.dumps(attrs)),
            **extra,
        )
    else:
        raise typer.BadParameter(
            f"--out must end in .h5, .hdf5 or .npz; got {path.name!r}", param_hint="--out"
        )


def _plot(path: Path, times_s: np.ndarray, temperature_k: np.ndarray, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 3.5), dpi=100)
    ax.plot(times_s, temperature_k, lw=1.5)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("front-face temperature (K)")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def run_spec_file(spec_path: Path, out: Path, png: Path | None) -> dict[str, object]:
    """Validate SPEC, simulate, write the curve (+ PNG); returns the summary as a dict."""
    from pydantic import ValidationError

    from api_schemas.thermal import SimulationSpecModel
    from thermal.errors import ThermalError
    from thermal.simulate import front_curve_k, simulate_spec, thermogram_summary

    if out.suffix.lower() not in (".h5", ".hdf5", ".npz"):
        raise typer.BadParameter(
            f"--out must end in .h5, .hdf5 or .npz; got {out.name!r}", param_hint="--out"
        )
    try:
        model = SimulationSpecModel.model_validate_json(spec_path.read_text())
    except OSError as exc:
        raise typer.BadParameter(f"cannot read {spec_path}: {exc}", param_hint="SPEC") from exc
    except ValidationError as exc:
        problems = "; ".join(
            f"{'.'.join(str(p) for p in e['loc'])}: {e['msg']}" for e in exc.errors()
        )
        raise typer.BadParameter(f"invalid SPEC: {problems}", param_hint="SPEC") from exc
    try:
        thermogram = simulate_spec(model)
    except ThermalError as exc:
        raise typer.BadParameter(str(exc), param_hint="SPEC") from exc
    summary = thermogram_summary(thermogram).model_dump()
    curve = front_curve_k(thermogram)
    points = thermogram.frames[:, :, 0] if thermogram.frames.shape[1] > 1 else None
    write_curve(out, thermogram.times_s, curve, points, summary)
    _plot(png or out.with_suffix(".png"), thermogram.times_s, curve, f"{summary['model']} model")
    return summary


def register(app: typer.Typer) -> None:
    @app.command("simulate")
    def simulate(
        spec: Path = typer.Argument(..., help="SimulationSpecModel JSON file."),
        out: Path = typer.Option(..., "--out", "-o", help="Output .h5/.hdf5 or .npz file."),
        png: Path | None = typer.Option(
            None, "--png", help="PNG of the curve (default: --out with .png)."
        ),
    ) -> None:
        """Simulate a lamp pulse on a laminate; write times_s and temperature_k (+ PNG)."""
        summary = run_spec_file(spec, out, png)
        typer.echo(json.dumps(summary))
