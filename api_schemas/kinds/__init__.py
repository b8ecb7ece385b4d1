"""One module per job kind: its request model (``kind: Literal[name]``) and result model.

A result model carries the same ``kind`` literal, so ``Job.result`` is a discriminated union
of every kind's result (``oneOf`` of ``$ref`` in ``openapi.json``).
"""
