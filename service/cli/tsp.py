"""``thermoplan tsp FILE.tsp``: solve a symmetric TSPLIB instance and print the tour as JSON."""

from __future__ import annotations

import json
import time
from pathlib import Path

import typer

__all__ = ["register", "solve_file"]


def _number(x: float) -> int | float:
    return int(x) if float(x).is_integer() else float(x)


def solve_file(
    path: Path, *, time_limit_s: float, seed: int, solutions: Path | None = None
) -> dict[str, object]:
    """Solve one TSPLIB file; returns the JSON-ready result (see the command's help)."""
    from planning.sequencing import (
        TspOptions,
        read_optimum,
        read_solutions,
        read_tsplib,
        solve_tsp,
        tsplib_distance_matrix,
    )

    t0 = time.perf_counter()
    inst = read_tsplib(path)
    D = tsplib_distance_matrix(inst)
    # small instances in plain Python: numba's import and cache (~1.3 s of CPU) would cost
    # more than their whole solve; larger ones with the compiled kernels
    opts = TspOptions(engine="auto")
    res = solve_tsp(D, time_limit_s=time_limit_s, seed=seed, kind="matrix", options=opts)
    if solutions is not None:
        known = read_solutions(solutions)
        optimum = known.get(inst.name, known.get(path.stem))
    else:
        optimum = read_optimum(path)
    tour = [c + 1 for c in res.tour]
    return {
        "name": inst.name,
        "n": inst.dimension,
        "edge_weight_type": inst.edge_weight_type,
        "tour": [*tour, tour[0]],
        "length": _number(res.length),
        "optimum": None if optimum is None else _number(optimum),
        "gap": None if not optimum else res.length / optimum - 1.0,
        "method": res.method,
        "kicks": res.kicks,
        "stopped_by": res.stopped_by,
        "seed": seed,
        "time_limit_s": time_limit_s,
        "wall_time_s": time.perf_counter() - t0,
    }


_HELP = "\n\n".join(
    [
        "Solve a symmetric TSPLIB instance under TSPLIB's distance rules; print JSON.",
        'Keys: "name", "n", "edge_weight_type", "tour", "length", "optimum", "gap", "method", '
        '"kicks", "stopped_by", "seed", "time_limit_s", "wall_time_s".',
        'The "tour" is CLOSED: the 1-based TSPLIB node ids in visiting order with the first node '
        'repeated at the end (n + 1 entries); "length" includes the closing edge.',
        '"optimum" is the best-known length when a solutions file knows the instance, else null; '
        '"gap" = length / optimum - 1.',
    ]
)


def register(app: typer.Typer) -> None:
    @app.command("tsp", help=_HELP)
    def tsp(
        file: Path = typer.Argument(..., help="A symmetric TSPLIB95 .tsp file."),
        time_limit: float = typer.Option(
            10.0, "--time-limit", min=0.001, help="Wall-time cap in seconds."
        ),
        seed: int = typer.Option(0, "--seed", help="Seed of every random choice."),
        solutions: Path | None = typer.Option(
            None,
            "--solutions",
            help="'name : length' file of best-known lengths "
            "(default: solutions.txt or solutions next to FILE).",
        ),
        output: Path | None = typer.Option(
            None, "--output", "-o", help="Also write the JSON to this file."
        ),
    ) -> None:
        """Solve a symmetric TSP under TSPLIB's distance rules and print JSON (see --help)."""
        from planning.errors import SequencingError

        try:
            result = solve_file(file, time_limit_s=time_limit, seed=seed, solutions=solutions)
        except (SequencingError, OSError) as exc:
            raise typer.BadParameter(str(exc), param_hint="FILE") from exc
        text = json.dumps(result)
        if output is not None:
            output.write_text(text + "\n")
        typer.echo(text)
