"""``make bench`` runs every ``bench/bench_*.py`` module's ``run()``: each one has it."""

from __future__ import annotations

import ast
from pathlib import Path

BENCH = Path(__file__).resolve().parents[1] / "bench"


def test_every_bench_module_has_the_run_the_runner_calls() -> None:
    modules = sorted(BENCH.glob("bench_*.py"))
    assert modules, "no bench modules found"
    missing = [
        p.name
        for p in modules
        if not any(
            isinstance(n, ast.FunctionDef) and n.name == "run" and not n.args.args
            for n in ast.parse(p.read_text()).body
        )
    ]
    assert not missing, f"{missing}: no run() (a tool belongs outside the bench_* names)"
