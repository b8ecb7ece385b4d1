"""Service settings from the environment (``THERMOPLAN_`` prefix) via pydantic-settings."""

from __future__ import annotations

from pathlib import Path
from typing import Literal

from pydantic import Field, field_validator
from pydantic_settings import BaseSettings, SettingsConfigDict

from service.store import database_url, default_data_dir

__all__ = ["Settings", "default_data_dir"]


class Settings(BaseSettings):
    """Every knob of the API server and the workers; defaults suit one machine, local use."""

    model_config = SettingsConfigDict(env_prefix="THERMOPLAN_", extra="ignore")

    data_dir: Path = Field(
        default_factory=default_data_dir,
        description="Uploaded files, artifacts and the SQLite file live here (made absolute).",
    )
    # Empty means a SQLite file inside data_dir: zero set-up for a single machine.
    database_url: str = Field(default="", description="sqlite:///path or postgresql://...")
    # Local use only: without keys every request would otherwise be refused.
    allow_anonymous: bool = Field(default=False)
    # JSON bodies are small (options); 1 MiB leaves room without inviting abuse.
    max_body_bytes: int = Field(default=1 << 20, ge=1024)
    # A bicycle-frame STL at 5 mm elements is ~10 MB; thermograms (640x512x1000 f16) ~650 MB.
    max_upload_bytes: int = Field(default=64 << 20, ge=1024)
    # A worker renews its lease every min(lease_s / 3, 0.5) s and the sweeper (in every worker
    # and API process) requeues expired leases every sweep_interval_s: a dead worker's job is
    # queued again within lease_s + sweep_interval_s (3.5 s), yet a worker must miss ~6
    # heartbeats in a row (a stalled disk, a GC pause) before it loses a healthy job.
    lease_s: float = Field(default=3.0, gt=0.1)
    sweep_interval_s: float = Field(default=0.5, gt=0.0)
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
    # Webhook targets must resolve to public addresses; these CIDRs are allowed as well
    # (JSON list in the environment, e.g. '["10.20.0.0/16"]' for the plant's MES network).
    webhook_allow_networks: list[str] = Field(default_factory=list)
    # Per API key (anonymous: per client address) token bucket in each API process: a
    # sustained rate_limit_per_s requests/s with bursts of rate_limit_burst; more get 429 +
    # Retry-After. 20/s is 20x what a client pacing by Retry-After (1 s) needs per job.
    rate_limit_per_s: float = Field(default=20.0, gt=0.0)
    rate_limit_burst: int = Field(default=40, ge=1)
    # Failed authentications (unknown, revoked or malformed keys, or none where one is
    # needed) per client address in each API process: bursts of auth_failure_burst, then
    # auth_failure_per_s; beyond that 429 before any store lookup. A working key is never
    # held back by failures from its address once it is in use (in the key cache).
    auth_failure_per_s: float = Field(default=2.0, gt=0.0)
    auth_failure_burst: int = Field(default=30, ge=1)
    # Requests being served at once by one API process; the next gets 429 at once instead of
    # queueing, so under overload an answer never waits behind more than this many others.
    max_in_flight: int = Field(default=64, ge=1)
    # ... and when its event loop runs this late (the CPU is saturated, requests wait to be
    # read): 50 ms of lag is ~10x a poll's own service time.
    max_loop_lag_s: float = Field(default=0.05, gt=0.0)
    # Part uploads: meshes with more faces are refused (planning.parts.PartLimits.max_faces);
    # 64 MiB of binary STL hold at most 1.34 M faces (50 bytes each), ASCII STL far fewer.
    max_part_faces: int = Field(default=2_000_000, ge=1)
    # Uploads up to this size are validated inside the request (~0.5 s at 4 MiB, ~80k
    # binary-STL faces); larger ones are stored at once and checked by a part_validate job.
    part_inline_max_bytes: int = Field(default=4 << 20, ge=0)
    # Prometheus /metrics needs this scope; "" serves it without a key (a private bind).
    metrics_scope: str = Field(default="read", pattern=r"^(|read|write|admin)$")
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

    # The worker touches this file every poll and every heartbeat (empty: none); the
    # container health check (python -m service.healthcheck worker) reads its age.
    worker_alive_file: str = Field(default="")
    # Crash tests only: the API process SIGKILLs itself at this named point (see
    # service.web.middleware.fault_point); empty in every real deployment.
    fault_point: str = Field(
        default="",
        pattern=r"^(|after-idempotency-begin|after-job-commit)$",
        description="Testing only: crash the process at this point.",
    )

    @field_validator("data_dir")
    @classmethod
    def _absolute(cls, value: Path) -> Path:
        return value.expanduser().resolve()

    def resolved_database_url(self) -> str:
        """The configured URL, or the default SQLite file in the data directory."""
        return database_url(self.data_dir, self.database_url)
