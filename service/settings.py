"""Service settings from the environment (``THERMOPLAN_`` prefix) via pydantic-settings."""

from __future__ import annotations

from pathlib import Path
from typing import Literal

from pydantic import Field
from pydantic_settings import BaseSettings, SettingsConfigDict

__all__ = ["Settings"]


class Settings(BaseSettings):
    """Every knob of the API server and the workers; defaults suit one machine, local use."""

    model_config = SettingsConfigDict(env_prefix="THERMOPLAN_", extra="ignore")

    data_dir: Path = Field(
        default=Path("data"), description="Uploaded files, artifacts and the SQLite file live here."
    )
    # Empty means a SQLite file inside data_dir: zero set-up for a single machine.
    database_url: str = Field(default="", description="sqlite:///path or postgresql://...")
    # Local use only: without keys every request would otherwise be refused.
    allow_anonymous: bool = Field(default=False)
    # JSON bodies are small (options); 1 MiB leaves room without inviting abuse.
    max_body_bytes: int = Field(default=1 << 20, ge=1024)
    # A bicycle-frame STL at 5 mm elements is ~10 MB; thermograms (640x512x1000 f16) ~650 MB.
    max_upload_bytes: int = Field(default=64 << 20, ge=1024)
    # A worker renews its lease every lease_s / 3: a dead worker's job is requeued in <= lease_s.
    lease_s: float = Field(default=30.0, gt=0.1)
    # A job that killed its worker this many times fails instead of taking more workers down.
    max_attempts: int = Field(default=3, ge=1)
    poll_interval_s: float = Field(default=0.2, gt=0.0)
    webhook_secret: str = Field(
        default="whsec_dGhlcm1vcGxhbi1kZXZlbG9wbWVudC1zZWNyZXQ=",
        description="Standard Webhooks secret (whsec_ + base64); set your own in production.",
    )
    webhook_max_attempts: int = Field(default=8, ge=1)
    # First retry after 1 s, then 2, 4, ... (exponential backoff).
    webhook_backoff_s: float = Field(default=1.0, gt=0.0)
    webhook_timeout_s: float = Field(default=10.0, gt=0.0)
    # Seconds a client is told to wait between polls of a running job.
    retry_after_s: int = Field(default=1, ge=1)
    # Inner parallel work (FE runs): process pool size; a Dask scheduler when an address is given.
    executor_workers: int = Field(default=2, ge=1)
    dask_address: str = Field(default="")
    # Validated keys are cached this long, s: a revoked key stops working within this time.
    key_cache_s: float = Field(default=30.0, ge=0.0)
    # Robot execution (``execute`` jobs): the in-process simulator unless a robot is wired up.
    robot_adapter: Literal["sim", "rsi"] = Field(
        default="sim", description="sim (digital twin) or rsi (KUKA RSI over UDP)."
    )
    # KUKA's RSI examples send to port 49152; all interfaces so the controller's LAN reaches it.
    rsi_bind: str = Field(
        default="0.0.0.0:49152",
        pattern=r"^[^:]+:[0-9]{1,5}$",
        description="HOST:PORT the RSI server listens on.",
    )
    # 12 ms works on every KR C4 / KR C2 RSI set-up; 4 ms needs the fast IPO mode.
    rsi_cycle_ms: Literal[4, 12] = Field(default=12)

    def resolved_database_url(self) -> str:
        """The configured URL, or the default SQLite file in the data directory."""
        if self.database_url:
            return self.database_url
        return f"sqlite:///{(self.data_dir / 'thermoplan.sqlite3').resolve()}"
