"""The ``thermoplan`` command line: one module per command (or command group), loaded on use.

Every command module defines ``register(app: typer.Typer) -> None`` and imports what it needs
at its top. The table below names each command's module and its one-line summary, so that
``thermoplan --help`` lists them without importing planning, thermal, scipy or matplotlib
(those cost ~3 s; a command loads only its own module). A test keeps each summary equal to
its command's own help.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

import typer
from typer.core import TyperCommand, TyperGroup

if TYPE_CHECKING:
    # typer runs on its own copy of click (typer._click), whose classes TyperGroup's methods
    # take and return: the overrides below take the same. typer does not re-export them
    # (typer.Context is a subclass, too narrow for a parameter; the installed click is another
    # package's), so the types come from the copy, for mypy only: nothing depends on it at
    # run time, whichever typer is installed.
    from typer._click import Command, Context, HelpFormatter

__all__ = ["COMMANDS", "app", "main"]

# name -> (module, summary). Add a command here and in its module's ``register``.
COMMANDS: dict[str, tuple[str, str]] = {
    "demo": (
        "service.cli.demo",
        "Plan, simulate and evaluate the inspection of the demo frame on embedded defaults.",
    ),
    "serve": (
        "service.cli.serve",
        "Serve the thermoplan API (settings from THERMOPLAN_* environment variables).",
    ),
    "worker": (
        "service.cli.worker",
        "Run jobs until SIGINT/SIGTERM (the current job is finished first).",
    ),
    "keys": ("service.cli.keys", "Manage API keys."),
    "tsp": (
        "service.cli.tsp",
        "Solve a symmetric TSPLIB instance under TSPLIB's distance rules; print JSON.",
    ),
    "coverage": (
        "service.cli.coverage",
        "Plan the views covering the part at the best directional emissivity.",
    ),
    "motion": (
        "service.cli.motion",
        "Order the viewpoints (GTSP over IK branches), plan collision-free RRT-Connect "
        "transitions and time them with ruckig; write the MotionPlanModel JSON "
        "(api_schemas.motion) to --out and optionally the...",
    ),
    "analyse": (
        "service.cli.analyse",
        "Cold-frame subtraction, PPT, wall thickness, model-adequacy and defect maps.",
    ),
    "simulate": (
        "service.cli.simulate",
        "Simulate a lamp pulse on a laminate; write times_s and temperature_k (+ PNG).",
    ),
    "femu": (
        "service.cli.femu",
        "FEMU: design lamp power/pulse/frame rate, or fit the material; writes result.json.",
    ),
    "calibrate": (
        "service.cli.calibrate",
        "Calibrate the camera (intrinsics) and its mount (hand-eye).",
    ),
    "register": (
        "service.cli.register",
        "Register a depth scan against the part mesh: world_from_part, fitness, RMSE.",
    ),
    "rsi-sim": (
        "service.cli.rsi_sim",
        "Simulate a KUKA controller streaming RSI packets to a server.",
    ),
    "execute": (
        "service.cli.execute",
        "Stream a plan over KUKA RSI (or to the simulator) and report how it went.",
    ),
    "krl": (
        "service.cli.krl",
        "Write the KRL program and the RSI program/context of a motion plan.",
    ),
    "opcua": (
        "service.cli.opcua",
        "Serve ISA-95 Job Control over OPC UA (user 'apikey', password an API key; "
        "Basic256Sha256 Sign or SignAndEncrypt; anonymous refused).",
    ),
}


def load_command(name: str) -> Command:
    """The click command ``name``, its module imported and registered now."""
    sub = typer.Typer(rich_markup_mode=None)
    importlib.import_module(COMMANDS[name][0]).register(sub)
    cmd = typer.main.get_command(sub)
    if isinstance(cmd, TyperGroup) and name in cmd.commands:
        return cmd.commands[name]  # a group (``keys``, ``calibrate``) comes wrapped in its parent
    cmd.name = name
    return cmd


class _LazyGroup(TyperGroup):
    """Resolves a command by importing only its module; help lists the table's summaries."""

    _listing = False

    def list_commands(self, ctx: Context) -> list[str]:
        return list(COMMANDS)

    def get_command(self, ctx: Context, cmd_name: str) -> Command | None:
        if cmd_name not in COMMANDS:
            return None
        if self._listing:  # a help listing reads only names and summaries
            return TyperCommand(cmd_name, help=COMMANDS[cmd_name][1])
        return load_command(cmd_name)

    def format_help(self, ctx: Context, formatter: HelpFormatter) -> None:
        self._listing = True
        try:
            super().format_help(ctx, formatter)
        finally:
            self._listing = False

    def resolve_command(
        self, ctx: Context, args: list[str]
    ) -> tuple[str | None, Command | None, list[str]]:
        # click's "did you mean" reads ``self.commands``: give it the names.
        self.commands = dict.fromkeys(COMMANDS)  # type: ignore[assignment]
        return super().resolve_command(ctx, args)


app = typer.Typer(
    name="thermoplan",
    help="Plan, run and evaluate robotic active-thermography inspections.",
    no_args_is_help=True,
    add_completion=False,
    # click's plain help and errors: rich's formatter costs ~0.3 s of CPU to import, more than
    # a numpy + scipy import, on every --help and every usage error.
    rich_markup_mode=None,
    cls=_LazyGroup,
)


@app.callback()
def _root() -> None:
    """Plan, run and evaluate robotic active-thermography inspections."""


def main() -> None:
    """Console-script entry point."""
    app()
