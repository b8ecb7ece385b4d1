"""The webhook delivery state shown on a job (``Job.webhook``)."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from api_schemas.common import Frozen

__all__ = ["WebhookStatus"]


class WebhookStatus(Frozen):
    """Attempts and outcome of the job's `job.completed` delivery to its `webhook_url`."""

    state: Literal["waiting", "pending", "delivered", "failed"] = Field(
        description="waiting: the job has not ended; pending: being delivered (retries with "
        "backoff); delivered: a 2xx answer; failed: attempts exhausted or the target refused."
    )
    delivered: bool = Field(description="True once the receiver answered 2xx.")
    attempts: int = Field(ge=0, description="POSTs made so far.")
    last_status: int | None = Field(
        default=None, description="HTTP status of the last attempt; null when none answered."
    )
    last_error: str = Field(
        default="", description="Why the last attempt failed (empty when it succeeded)."
    )
