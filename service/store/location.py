"""Where the store lives: the data directory and the database URL, without pydantic.

``service.settings.Settings`` takes its defaults from here, and the store commands of the CLI
(``thermoplan keys ...``) read the same two variables through :func:`store_location` so they
start without importing pydantic-settings (~0.3 s of CPU, more than the command itself).
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path

__all__ = ["database_url", "default_data_dir", "store_location"]

_PREFIX = "THERMOPLAN_"


def default_data_dir() -> Path:
    """``$XDG_DATA_HOME/thermoplan`` (``~/.local/share/thermoplan``): absolute, so a server
    and a worker started in different folders still share one store."""
    base = os.environ.get("XDG_DATA_HOME") or str(Path.home() / ".local" / "share")
    return Path(base).expanduser().resolve() / "thermoplan"


def database_url(data_dir: Path, configured: str = "") -> str:
    """``configured``, or (empty) the default SQLite file in ``data_dir``."""
    if configured:
        return configured
    return f"sqlite:///{(data_dir / 'thermoplan.sqlite3').resolve()}"


def store_location(environ: Mapping[str, str] | None = None) -> tuple[Path, str]:
    """``(data_dir, database URL)`` exactly as ``Settings`` resolves them from ``environ``.

    Like pydantic-settings (``case_sensitive=False``), variable names match in any case."""
    env = {k.upper(): v for k, v in (os.environ if environ is None else environ).items()}
    raw = env.get(f"{_PREFIX}DATA_DIR")
    data_dir = default_data_dir() if raw is None else Path(raw).expanduser().resolve()
    return data_dir, database_url(data_dir, env.get(f"{_PREFIX}DATABASE_URL", ""))
