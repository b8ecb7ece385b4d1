"""Job kinds (one module per kind in ``service.jobs.kinds``), the job context, the inputs.

``registry.job_kinds()`` pairs each kind's models (``api_schemas.kinds``) with its run
function; ``inputs`` resolves what a request references into domain objects; ``context`` is
what a running job sees (progress, cancel, artifacts, the executor).
"""

from service.jobs.context import JobContext
from service.jobs.registry import JobKind, job_kinds, job_request_union

__all__ = ["JobContext", "JobKind", "job_kinds", "job_request_union"]
