"""The command line loads a command's module only when that command runs."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from service.cli import COMMANDS, app, load_command
from service.settings import Settings
from service.store import store_location

HEAVY = ("planning", "thermal", "scipy", "matplotlib", "trimesh", "numba", "fastapi", "rich")


def test_help_lists_every_command_without_importing_the_libraries() -> None:
    code = (
        "import sys\n"
        "from typer.testing import CliRunner\n"
        "from service.cli import app\n"
        "r = CliRunner().invoke(app, ['--help'])\n"
        "assert r.exit_code == 0, r.output\n"
        f"print(sorted(m for m in {HEAVY!r} if m in sys.modules))\n"
        "print(r.output)\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120
    ).stdout
    loaded, _, listing = out.partition("\n")
    assert loaded == "[]", f"--help imported {loaded}"
    for name in COMMANDS:
        assert f" {name} " in listing, name


@pytest.mark.parametrize("name", sorted(COMMANDS))
def test_each_summary_is_the_command_s_own_help(name: str) -> None:
    cmd = load_command(name)
    assert cmd.name == name
    assert cmd.get_short_help_str(200) == COMMANDS[name][1]


def test_an_unknown_command_is_refused_with_a_suggestion() -> None:
    r = CliRunner().invoke(app, ["dmeo"])
    assert r.exit_code == 2
    assert "No such command 'dmeo'" in r.output and "'demo'" in r.output


def test_a_group_runs_its_subcommands() -> None:
    r = CliRunner().invoke(app, ["keys", "--help"])
    assert r.exit_code == 0
    assert all(s in r.output for s in ("create", "list", "revoke"))


def _loaded_after(statements: str, modules: tuple[str, ...]) -> list[str]:
    code = f"import sys\n{statements}\nprint(sorted(m for m in {modules!r} if m in sys.modules))"
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120
    ).stdout
    return [m.strip(" '") for m in out.strip().strip("[]").split(",") if m.strip()]


def test_the_tsp_command_loads_neither_pydantic_nor_the_rest_of_sequencing() -> None:
    # What `thermoplan tsp` imports: the error tree and the TSPLIB reader without numba, the
    # solver (numba for large instances only); pydantic and the robot models never.
    light = "import planning.errors\nfrom planning.sequencing import read_tsplib, read_optimum"
    assert _loaded_after(light, ("numba", "pydantic", "api_schemas.common")) == []
    solver = "from service.cli.tsp import solve_file\nfrom planning.sequencing import solve_tsp"
    heavy = ("pydantic", "api_schemas.common", "planning.robot", "planning.sequencing.gtsp")
    assert _loaded_after(solver, heavy) == []


def test_the_key_commands_load_neither_pydantic_nor_the_web_stack(tmp_path: Path) -> None:
    # `keys` reads the store's location without pydantic-settings and creates keys without
    # FastAPI; a whole process, as a user runs it.
    code = (
        "import sys\n"
        "from service.cli import main\n"
        "for argv in (['keys', 'create', '--scope', 'read'], ['keys', 'list']):\n"
        "    sys.argv = ['thermoplan', *argv]\n"
        "    try:\n"
        "        main()\n"
        "    except SystemExit as e:\n"
        "        assert not e.code, e.code\n"
        "heavy = ('pydantic', 'pydantic_settings', 'fastapi', 'anyio', 'rich', 'numpy')\n"
        "print(sorted(m for m in heavy if m in sys.modules))\n"
    )
    env = {**os.environ, "THERMOPLAN_DATA_DIR": str(tmp_path), "THERMOPLAN_DATABASE_URL": ""}
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=120
    )
    assert out.returncode == 0, out.stderr
    key_line, listed, loaded = out.stdout.strip().splitlines()
    assert key_line.startswith("tpk_") and listed.endswith("\tread\tactive")
    assert loaded == "[]", f"keys imported {loaded}"
    assert (tmp_path / "thermoplan.sqlite3").is_file()


@pytest.mark.parametrize(
    "env",
    [
        {},
        {"THERMOPLAN_DATA_DIR": "rel/dir"},
        {"thermoplan_data_dir": "~/tp"},
        {"THERMOPLAN_DATA_DIR": "/srv/tp", "THERMOPLAN_DATABASE_URL": "postgresql://u@h/db"},
        {"XDG_DATA_HOME": "/var/xdg"},
        {"Thermoplan_Database_Url": "sqlite:////tmp/x.sqlite3"},
    ],
)
def test_the_light_store_location_agrees_with_settings(
    env: dict[str, str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """The oracle is pydantic-settings itself, reading the same environment."""
    for name in list(os.environ):
        if name.upper().startswith("THERMOPLAN_") or name == "XDG_DATA_HOME":
            monkeypatch.delenv(name)
    for name, value in env.items():
        monkeypatch.setenv(name, value)
    settings = Settings()
    assert store_location() == (settings.data_dir, settings.resolved_database_url())


def test_a_small_tsp_instance_is_solved_without_numba(tmp_path: Path) -> None:
    rng = np.random.default_rng(0)
    nodes = "\n".join(
        f"{i + 1} {x:.0f} {y:.0f}" for i, (x, y) in enumerate(rng.random((40, 2)) * 1e3)
    )
    (tmp_path / "r40.tsp").write_text(
        f"NAME: r40\nTYPE: TSP\nDIMENSION: 40\nEDGE_WEIGHT_TYPE: EUC_2D\n"
        f"NODE_COORD_SECTION\n{nodes}\nEOF\n"
    )
    statements = (
        "from pathlib import Path\nfrom service.cli.tsp import solve_file\n"
        f"r = solve_file(Path({str(tmp_path / 'r40.tsp')!r}), time_limit_s=10.0, seed=0)\n"
        "assert r['method'] == 'ils' and len(r['tour']) == 41, r"
    )
    assert _loaded_after(statements, ("numba", "pydantic", "scipy")) == []
