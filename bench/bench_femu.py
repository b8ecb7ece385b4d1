"""FEMU: least squares against ARS, Nelder-Mead, DE, CMA-ES, TPE, the GA; Dask; design.

1. **FE calls to come within 1 % of the best objective any method found** (in the same run),
   medians over 5 seeds, ratios both ways against least squares. Problems:
   - *material*: fit diffusivity, absorbed fraction and h of the painted 2.64 mm CFRP wall
     (quadrupole forward model) to a thermogram made with fe1d and nonlinear radiation plus
     50 mK noise on 16 pixels (the issue's material-updating set-up);
   - *rosenbrock+1*: the 2-D Rosenbrock valley as a residual with a constant third component
     (minimum 1, so "1 %" has a meaning).
   Same information: least squares (``thermal.femu.lsq``, scipy's trf with the batched
   finite-difference Jacobian) and ARS get the residual vector; Nelder-Mead, differential
   evolution (popsize 5, Sobol init, ``polish=False``), CMA-ES (``cma``, sigma0 0.3), TPE
   (optuna) and the direct Gray GA get its norm. Same box (unit cube) and start (its centre).
2. **FEMU wall time on one and two Dask workers** (scheduler and workers as local subprocesses,
   one thread each): the same design problem (fe1d forward model), speed-up = t1 / t2.
3. **Designed time per view on the demo walls** against the paper's 1 + 5 + 20 s protocol at
   the same 0.1 mm thickness tolerance (the pipeline's own error with the paper's protocol is
   shown beside it).
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import os
import socket
import statistics
import subprocess
import sys
import tempfile
import time
import warnings
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np

from api_schemas.thermal import LaminateModel, SimulationSpecModel
from thermal.boundary import Boundary
from thermal.excitation import Excitation
from thermal.femu import ARSCall, BatchEvaluator, GAOptions, ars_minimize, gray_ga_minimize
from thermal.femu.design import PAPER_TIME_PER_VIEW_S, DesignObjective, design_excitation
from thermal.femu.evaluator import BudgetExhausted
from thermal.femu.lsq import lsq_minimize
from thermal.femu.material import MaterialObjective, measured_curve, with_diffusivity
from thermal.femu.objective import CameraNoise, add_camera_noise
from thermal.laminate import Laminate
from thermal.simulate import simulate_spec

SEEDS = (0, 1, 2, 3, 4)
ARS_BUDGET = 150
WALLS_M = (2.05e-3, 2.21e-3, 2.64e-3, 3.61e-3, 4.05e-3)  # demo frame (paper Table 2)
DESIGN_NAMES = ("power_w", "pulse_s", "frame_rate_hz", "cooling_s")
DESIGN_BOUNDS = np.array([[100.0, 500.0], [2.0, 20.0], [5.0, 50.0], [3.0, 30.0]])


def _material_problem() -> tuple[Callable[[np.ndarray], object], np.ndarray]:
    spec = SimulationSpecModel(laminate=LaminateModel(preset="paper_cfrp", thickness_m=2.64e-3))
    fe1d = spec.model_copy(update={"model": "fe1d"})
    bnd = Boundary.from_schema(fe1d.boundary)
    record = simulate_spec(
        fe1d,
        laminate=with_diffusivity(Laminate.from_schema(fe1d.laminate), 3.9e-7),
        excitation=dataclasses.replace(
            Excitation.from_schema(fe1d.excitation), absorbed_fraction=0.82
        ),
        boundary=dataclasses.replace(bnd, h_front_w_m2k=14.0, h_back_w_m2k=14.0),
    )
    noisy = add_camera_noise(record, CameraNoise(netd_k=0.05, pixels=16, seed=3))
    names = ("diffusivity_m2s", "absorbed_fraction", "h_w_m2k")
    return MaterialObjective(spec, names, measured_curve(noisy)), np.array(
        [[2e-7, 8e-7], [0.5, 1.0], [2.0, 30.0]]
    )


def _rosenbrock(x: np.ndarray) -> np.ndarray:
    return np.array([10.0 * (x[1] - x[0] ** 2), 1.0 - x[0], 1.0])


def _scalar(fn: Callable[[np.ndarray], object]) -> Callable[[np.ndarray], float]:
    def f(x: np.ndarray) -> float:
        v = fn(np.asarray(x, dtype=np.float64))
        r = getattr(v, "residual", v)
        return float(np.linalg.norm(np.asarray(r, dtype=np.float64)))

    return f


class _Stop(Exception):
    """Raised by the objective to stop a scalar optimiser (cap or target reached)."""


class _Trace:
    """Counts every call of the objective on the caller's units and keeps its value; stops
    the optimiser (_Stop) at the cap or once a value <= ``stop_at`` is recorded."""

    def __init__(
        self, f: Callable[[np.ndarray], float], bounds: np.ndarray, cap: int, stop_at: float
    ) -> None:
        self.f, self.lo, self.span, self.cap = f, bounds[:, 0], np.ptp(bounds, axis=1), cap
        self.stop_at = stop_at
        self.values: list[float] = []

    def unit(self, u: np.ndarray) -> float:
        if len(self.values) >= self.cap or (self.values and min(self.values) <= self.stop_at):
            raise _Stop
        v = self.f(self.lo + np.clip(np.asarray(u, float), 0.0, 1.0) * self.span)
        self.values.append(v)
        return v


def _run_nm(tr: _Trace, d: int, seed: int) -> None:
    from scipy.optimize import minimize

    with contextlib.suppress(_Stop):
        minimize(
            tr.unit,
            np.full(d, 0.5),
            method="Nelder-Mead",
            bounds=[(0.0, 1.0)] * d,
            options={"maxfev": tr.cap, "xatol": 1e-9, "fatol": 0.0},
        )


def _run_de(tr: _Trace, d: int, seed: int) -> None:
    from scipy.optimize import differential_evolution

    with contextlib.suppress(_Stop), warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # Sobol' with 15 points: not 2^k
        differential_evolution(
            tr.unit,
            [(0.0, 1.0)] * d,
            seed=seed,
            popsize=5,
            init="sobol",
            x0=np.full(d, 0.5),
            polish=False,
            maxiter=10_000,
            tol=0.0,
        )


def _run_cma(tr: _Trace, d: int, seed: int) -> None:
    import cma

    es = cma.CMAEvolutionStrategy(
        [0.5] * d, 0.3, {"bounds": [0.0, 1.0], "seed": seed + 1, "verbose": -9, "maxfevals": tr.cap}
    )
    try:
        while not es.stop():
            xs = es.ask()
            es.tell(xs, [tr.unit(np.asarray(x)) for x in xs])
    except _Stop:
        pass


def _run_tpe(tr: _Trace, d: int, seed: int) -> None:
    import optuna

    optuna.logging.set_verbosity(optuna.logging.ERROR)  # not the stopped trial
    study = optuna.create_study(sampler=optuna.samplers.TPESampler(seed=seed))
    study.enqueue_trial({f"x{i}": 0.5 for i in range(d)})  # the common start: the centre

    def objective(trial: object) -> float:
        return tr.unit(np.array([trial.suggest_float(f"x{i}", 0.0, 1.0) for i in range(d)]))  # type: ignore[attr-defined]

    with contextlib.suppress(_Stop):
        study.optimize(objective, n_trials=tr.cap + 1)


# method -> (label, information it is given, deterministic: one run serves every seed)
METHODS = {
    "lsq": ("least squares (trf, ours)", "residual", True),
    "ars": ("ARS", "residual", False),
    "nm": ("Nelder-Mead", "norm", True),
    "de": ("DE popsize 5, Sobol", "norm", False),
    "cma": ("CMA-ES", "norm", False),
    "tpe": ("TPE (optuna)", "norm", False),
    "ga": ("Gray GA (direct)", "norm", False),
}
CAPS = {"lsq": 300, "ars": ARS_BUDGET, "nm": 2000, "de": 2000, "cma": 2000, "tpe": 300, "ga": 2400}


def _one(
    method: str, fn: Callable[[np.ndarray], object], bounds: np.ndarray, seed: int, stop: float
) -> list[float]:
    """Objective of every FE call in order (distinct runs for the cached evaluators); the
    scalar methods stop once they reach ``stop``."""
    d = bounds.shape[0]
    if method == "lsq":
        return [r.objective for r in lsq_minimize(fn, bounds, CAPS["lsq"]).runs]  # type: ignore[arg-type]
    if method == "ars":
        return [r.objective for r in ars_minimize(fn, bounds, ARS_BUDGET, seed).runs]  # type: ignore[arg-type]
    f = _scalar(fn)
    if method == "ga":
        ev = BatchEvaluator(f, CAPS["ga"])
        with contextlib.suppress(BudgetExhausted):
            gray_ga_minimize(
                ev.batch_objective, bounds, options=GAOptions(generations=1000), seed=seed
            )
        return [r.objective for r in ev.runs]
    tr = _Trace(f, bounds, CAPS[method], stop)
    {"nm": _run_nm, "de": _run_de, "cma": _run_cma, "tpe": _run_tpe}[method](tr, d, seed)
    return tr.values


def _histories(
    fn: Callable[[np.ndarray], object], bounds: np.ndarray, methods: tuple[str, ...]
) -> tuple[dict[str, list[list[float]]], dict[str, float]]:
    """Per method, the objective histories of the seeds and the median wall time per run.

    Least squares runs first (deterministic): the others stop at 1 % above its optimum (a
    method that finds a lower minimum moves the final threshold, see :func:`_table`).
    """
    out: dict[str, list[list[float]]] = {m: [] for m in methods}
    wall: dict[str, list[float]] = {m: [] for m in methods}
    stop = -math.inf
    for seed in SEEDS:
        print(f"  seed {seed}", file=sys.stderr, flush=True)
        for m in methods:
            if METHODS[m][2] and seed != SEEDS[0]:
                out[m].append(out[m][0])
                continue
            t0 = time.perf_counter()
            out[m].append(_one(m, fn, bounds, seed, stop))
            wall[m].append(time.perf_counter() - t0)
            if m == "lsq":
                stop = 1.01 * min(out[m][0])
    return out, {m: statistics.median(w) for m, w in wall.items()}


def _calls_to(values: list[float], threshold: float) -> int | None:
    for i, v in enumerate(values):
        if v <= threshold:
            return i + 1
    return None


def _table(
    label: str,
    fn: Callable[[np.ndarray], object],
    bounds: np.ndarray,
    methods: tuple[str, ...] = tuple(METHODS),
) -> list[str]:
    hist, wall = _histories(fn, bounds, methods)
    best = min(min(v) for runs in hist.values() for v in runs if v)
    thr = best * 1.01
    med: dict[str, float] = {}
    reached: dict[str, int] = {}
    for m, runs in hist.items():
        calls = [_calls_to(v, thr) for v in runs]
        reached[m] = sum(c is not None for c in calls)
        # a run that never gets there counts as 10 x its cap (so the median says ">cap")
        med[m] = statistics.median([c if c is not None else 10 * CAPS[m] for c in calls])
    ours = med["lsq"]
    lines = [
        f"**{label}**: best objective {best:.5g} (any method, any seed); threshold {thr:.5g}.",
        "",
        "| method | told | FE calls to 1 % (median) | seeds there | X / least squares | least squares / X | wall s to get there or stop (median) |",
        "|---|---|---|---|---|---|---|",
    ]
    for m in methods:
        name, told, det = METHODS[m]
        cap = CAPS[m]
        ok = med[m] <= cap
        shown = f"{med[m]:.0f}" if ok else f">{cap}"
        x_over = f"{med[m] / ours:.2f}" if ok else f">{cap / ours:.1f}"
        over_x = f"{ours / med[m]:.2f}" if ok else f"<{ours / cap:.3f}"
        seeds = f"{reached[m]}/{len(SEEDS)}" + (" (deterministic)" if det else "")
        lines.append(
            f"| {name} | {told} | {shown} | {seeds} | {x_over} | {over_x} | {wall[m]:.2f} |"
        )
    winner = min(methods, key=lambda m: (med[m], m != "lsq"))
    rest = [m for m in methods if m != winner]
    runner_up = min(rest, key=lambda m: med[m])
    lines += [
        "",
        f"Fewest FE calls: **{METHODS[winner][0]}** ({med[winner]:.0f}); next "
        f"{METHODS[runner_up][0]} ({med[runner_up]:.0f}, "
        f"{med[runner_up] / max(med[winner], 1):.2f}x).",
    ]
    return lines


def _section_calls() -> str:
    lines = [
        "### FE calls to come within 1 % of the best objective (median over 5 seeds)",
        "",
        "Every method gets the same box (normalised to the unit cube) and starts from its centre "
        "(least squares, Nelder-Mead, CMA-ES's mean, DE's x0, TPE's first trial; ARS runs the "
        "corners and the centre). Methods that can use the residual vector get it (least "
        "squares, ARS); the others get its norm. Least squares and ARS count distinct FE runs "
        "(cached); the scalar methods count every call. A method that never gets there within "
        "its cap shows '>cap'. Ratios are given both ways against least squares. Least "
        "squares runs first; the scalar methods stop once within 1 % of its optimum (the "
        "threshold below is 1 % above the best of all). The direct Gray GA runs on "
        "rosenbrock only (on the material problem it is an ARS ingredient, not a contender, "
        "and never got there in 2,400 calls in the previous bench).",
        "",
    ]
    material, mbounds = _material_problem()
    no_ga = tuple(m for m in METHODS if m != "ga")
    lines += _table(
        "material (3 par.: diffusivity, absorbed fraction, h)", material, mbounds, no_ga
    )
    print("\n".join(lines), file=sys.stderr, flush=True)
    lines.append("")
    rosen_bounds = np.array([[-2.0, 2.0], [-1.0, 3.0]])
    lines += _table("rosenbrock+1 (2 par.)", _rosenbrock, rosen_bounds)
    lines.append("")
    lines.append(
        "Target: the material problem solved in fewer FE calls than every other method given "
        "the same information, or the table says which wins."
    )
    return "\n".join(lines)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _design_objective(model: str, target: float) -> DesignObjective:
    spec = SimulationSpecModel(laminate=LaminateModel(preset="paper_cfrp"), model=model)  # type: ignore[arg-type]
    return DesignObjective(spec, DESIGN_NAMES, (target,), time_weight=3.0)  # the SPEC default


@contextlib.contextmanager
def _dask_cluster(address: str) -> Iterator[Callable[[str], None]]:
    """A dask scheduler at ``address`` (subprocess); yields ``add_worker(name)``; stops all."""
    dask_bin = str(Path(sys.executable).parent / "dask")
    repo = Path(__file__).resolve().parents[1]
    env = {**os.environ, "PYTHONPATH": str(repo)}
    procs: list[subprocess.Popen[bytes]] = []
    with tempfile.TemporaryDirectory() as tmp:

        def spawn(*args: str) -> None:
            log = open(Path(tmp) / f"{len(procs)}.log", "wb")
            procs.append(
                subprocess.Popen(
                    [dask_bin, *args], cwd=repo, env=env, stdout=log, stderr=subprocess.STDOUT
                )
            )

        def worker(name: str) -> None:
            spawn("worker", address, "--name", name, "--nthreads", "1", "--no-nanny",
                  "--no-dashboard", "--host", "127.0.0.1", "--death-timeout", "60")  # fmt: skip

        try:
            port = address.rsplit(":", 1)[1]
            spawn("scheduler", "--host", "127.0.0.1", "--port", port, "--no-dashboard")
            yield worker
        finally:
            for p in procs:
                p.terminate()
            for p in procs:
                try:
                    p.wait(timeout=20)
                except subprocess.TimeoutExpired:
                    p.kill()


def _section_dask() -> str:
    from service.jobs.executor import dask_executor

    address = f"tcp://127.0.0.1:{_free_port()}"
    objective = _design_objective("fe1d", 2.64e-3)
    budget = 40
    with _dask_cluster(address) as add_worker:
        add_worker("w0")
        t0 = time.perf_counter()
        local = design_excitation(objective, ARSCall(DESIGN_BOUNDS, budget, 0))
        t_local = time.perf_counter() - t0
        times = {}
        for n in (1, 2):
            if n == 2:
                add_worker("w1")
            ex = dask_executor(address, timeout_s=90)
            ex._client.wait_for_workers(n, timeout=90)  # type: ignore[attr-defined]
            t0 = time.perf_counter()
            out = design_excitation(objective, ARSCall(DESIGN_BOUNDS, budget, 0, ex))
            times[n] = time.perf_counter() - t0
            ex.shutdown()
            same = [r.objective for r in out.ars.runs] == [r.objective for r in local.ars.runs]
            if not same:
                return "### Dask\n\nERROR: the Dask run differs from the local run\n"
    batches = local.ars.n_batches
    return "\n".join(
        [
            "### FEMU wall time on Dask (design, fe1d forward model, 4 parameters, 40 FE runs)",
            "",
            f"{batches} FE batches (the first: the 17-run central-composite start). Both Dask runs give the local run's history exactly.",
            "",
            "| executor | wall s | speed-up vs 1 worker |",
            "|---|---|---|",
            f"| in-process (reference) | {t_local:.2f} | {times[1] / t_local:.2f} |",
            f"| Dask, 1 worker | {times[1]:.2f} | 1.00 |",
            f"| Dask, 2 workers | {times[2]:.2f} | {times[1] / times[2]:.2f} |",
            "",
            f"Machine: {os.cpu_count()} cores shared with other jobs (load average {os.getloadavg()[0]:.1f} at the end).",
        ]
    )


def _paper_protocol_error(target: float) -> float:
    objective = _design_objective("quadrupole", target)
    ev = objective(np.array([500.0, 5.0, 40.0, 20.0]))
    return float(ev.info["max_thickness_error_m"])


def _section_design() -> str:
    lines = [
        "### Designed time per view against the paper's 26 s protocol (tolerance 0.1 mm)",
        "",
        "Design: power 100-500 W, pulse 2-20 s, frame rate 5-50 Hz, cooling 3-30 s; budget 80 FE runs; time weight 3; "
        "quadrupole forward model, the default model-method analysis (it inverts with the "
        "simulation's own laminate, boundary and lamp lag, so only the noise enters the error: "
        "not a robustness figure), 50 mK noise on 16 px.",
        "",
        "| wall mm | chosen (W, s, Hz, s cooling) | time/view s | ratio to 26 s | error mm | within 0.1 mm | paper protocol error mm | FE runs | wall s |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for target in WALLS_M:
        obj = _design_objective("quadrupole", target)
        t0 = time.perf_counter()
        out = design_excitation(obj, ARSCall(DESIGN_BOUNDS, 80, 0))
        wall = time.perf_counter() - t0
        c = out.chosen
        d = obj.design(c.x)
        tv = c.info["time_per_view_s"]
        lines.append(
            f"| {target * 1e3:.2f} | {d['power_w']:.0f}, {d['pulse_s']:.2f}, {d['frame_rate_hz']:.1f}, "
            f"{d['cooling_s']:.2f} | {tv:.1f} | {tv / PAPER_TIME_PER_VIEW_S:.2f} | "
            f"{c.info['max_thickness_error_m'] * 1e3:.3f} | {'yes' if out.within_tolerance else 'no'} | "
            f"{_paper_protocol_error(target) * 1e3:.3f} | {out.ars.n_fe} | {wall:.1f} |"
        )
    lines.append("")
    lines.append("Target: time per view <= 0.6 x 26 s = 15.6 s with error < 0.1 mm.")
    return "\n".join(lines)


def run() -> str:
    return "\n\n".join(["## FEMU", _section_calls(), _section_design(), _section_dask()])


if __name__ == "__main__":
    print(run())
