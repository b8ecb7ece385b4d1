"""``thermoplan femu SPEC.json --out DIR [--dask ADDRESS]``: excitation design or material fit.

SPEC (JSON or YAML) is :class:`api_schemas.kinds.femu.FemuSpecModel`; a relative ``measured``
path is taken from the SPEC's folder. Material mode fits by least squares unless the SPEC says
``solver: ars``, and reports (and warns on stderr) when the misfit is above 1.5x the noise. Writes ``DIR/result.json`` (FemuResultModel) and
``DIR/convergence.png``. FE batches run in this process, on a local process pool
(``--workers N``) or on a dask.distributed cluster (``--dask tcp://host:8786``).
"""

from __future__ import annotations

import json
import multiprocessing
from collections.abc import Iterator
from concurrent.futures import Executor, ProcessPoolExecutor
from contextlib import contextmanager
from pathlib import Path

import typer
import yaml
from pydantic import ValidationError
from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

from api_schemas.kinds.femu import FemuResultModel, FemuSpecModel
from thermal.errors import ThermalError
from thermal.femu import convergence_png, run_femu
from thermal.io import read_thermogram
from thermal.thermogram import Thermogram

__all__ = ["load_spec", "register", "run_spec"]


def _bad(message: str, hint: str) -> typer.BadParameter:
    return typer.BadParameter(message, param_hint=hint)


def load_spec(path: Path) -> FemuSpecModel:
    """Read and validate SPEC (JSON, or YAML for .yaml/.yml); one clear error naming SPEC."""
    try:
        text = path.read_text()
    except OSError as exc:
        raise _bad(f"cannot read {path}: {exc.strerror}", "SPEC") from exc
    try:
        data = (
            yaml.safe_load(text) if path.suffix.lower() in (".yaml", ".yml") else json.loads(text)
        )
    except (yaml.YAMLError, json.JSONDecodeError) as exc:
        raise _bad(f"{path.name} is not valid JSON/YAML: {exc}", "SPEC") from exc
    try:
        return FemuSpecModel.model_validate(data)
    except ValidationError as exc:
        problems = "; ".join(
            f"{'.'.join(str(p) for p in e['loc']) or 'spec'}: {e['msg']}" for e in exc.errors()
        )
        raise _bad(f"invalid SPEC: {problems}", "SPEC") from exc


def _measured(spec: FemuSpecModel, spec_path: Path) -> Thermogram | None:
    if spec.mode != "material":
        return None
    if spec.measured is None:
        raise _bad("material mode needs 'measured' (path of the thermogram file)", "SPEC")
    path = Path(spec.measured)
    path = path if path.is_absolute() else spec_path.parent / path
    try:
        return read_thermogram(path)
    except ThermalError as exc:
        raise _bad(f"measured: {exc}", "SPEC") from exc


@contextmanager
def _executor(dask: str | None, workers: int) -> Iterator[Executor | None]:
    if dask:
        from service.jobs.executor import dask_executor

        try:
            executor = dask_executor(dask)
        except (OSError, TimeoutError) as exc:
            raise _bad(f"cannot reach the Dask scheduler at {dask}: {exc}", "--dask") from exc
        try:
            yield executor
        finally:
            executor.shutdown()
    elif workers > 0:
        pool = ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn"))
        try:
            yield pool
        finally:
            pool.shutdown()
    else:
        yield None


def run_spec(
    spec_path: Path, out: Path, dask: str | None = None, workers: int = 0, quiet: bool = False
) -> FemuResultModel:
    """Validate SPEC, run it, write result.json and convergence.png into ``out``."""
    spec = load_spec(spec_path)
    measured = _measured(spec, spec_path)
    console = Console(stderr=True, quiet=quiet)
    with (
        _executor(dask, workers) as executor,
        Progress(
            TextColumn("FE runs"),
            BarColumn(),
            MofNCompleteColumn(),
            TextColumn("best {task.fields[best]:.4g}"),
            TimeElapsedColumn(),
            console=console,
        ) as bar,
    ):
        task = bar.add_task("femu", total=spec.budget, best=float("nan"))

        def on_batch(_batch: int, calls: int, best: float) -> None:
            bar.update(task, completed=calls, best=best)

        try:
            result = run_femu(spec, measured, executor, on_batch)
        except ThermalError as exc:
            raise _bad(str(exc), "SPEC") from exc
    out.mkdir(parents=True, exist_ok=True)
    (out / "result.json").write_text(result.model_dump_json(indent=2) + "\n")
    (out / "convergence.png").write_bytes(convergence_png(result))
    return result


def register(app: typer.Typer) -> None:
    @app.command("femu")
    def femu(
        spec: Path = typer.Argument(..., help="FemuSpecModel JSON or YAML file."),
        out: Path = typer.Option(..., "--out", "-o", help="Output folder (created)."),
        dask: str | None = typer.Option(
            None, "--dask", help="Dask scheduler address (tcp://host:8786) for the FE batches."
        ),
        workers: int = typer.Option(
            0, "--workers", min=0, help="Local process pool size (0: run FE in this process)."
        ),
        quiet: bool = typer.Option(False, "--quiet", help="No progress bar on stderr."),
    ) -> None:
        """FEMU: design lamp power/pulse/frame rate, or fit the material; writes result.json."""
        result = run_spec(spec, out, dask, workers, quiet)
        summary = {
            "optimum": result.optimum,
            "objective": result.objective,
            "fe_calls": result.fe_calls,
        }
        if result.design is not None:
            summary["time_per_view_s"] = result.design.time_per_view_s
        if result.material is not None:
            m = result.material
            summary.update(solver=m.solver, rms_misfit_k=m.rms_misfit_k, noise_k=m.noise_k)
            summary["misfit_flag"] = m.misfit_flag
            if m.misfit_flag:
                typer.echo(f"warning: {m.misfit_reason}", err=True)
        typer.echo(json.dumps(summary))
