"""The verdict block at the top of the inspection report (summary.json's ``verdict``)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from service.virtual.report import TableBlock, TextBlock

__all__ = ["verdict_blocks"]


def verdict_blocks(v: Mapping[str, Any]) -> tuple[TextBlock | TableBlock, ...]:
    """The verdict in words, then each criterion (measured, limit, outcome) and the failed
    regions (where they are), from a ``VerdictModel`` dumped as JSON."""
    where = "; ".join(
        f"{r['criterion']} on {r['region']} ({len(r['face_ids'])} faces, "
        f"{r['area_m2'] * 1e6:.0f} mm² around "
        f"({', '.join(f'{c * 1e3:.0f}' for c in r['centroid_m'])}) mm)"
        for r in v["failed_regions"]
    )
    text = f"Verdict: {v['verdict'].upper()}." + (f" Failed: {where}." if where else "")
    # what share the verdict rests on: the rest of the part was not seen, so not judged
    seen = next((c for c in v["criteria"] if c["criterion"] == "min_coverage"
                 and c["scope"] == "part" and c["measured"] is not None), None)  # fmt: skip
    if seen is not None:
        text += f" Judged on the {seen['measured']:.0%} of the part's area the views saw."
    rows = tuple(
        (
            c["scope"],
            c["criterion"],
            c["measured"],
            c.get("uncertainty"),
            c["limit"],
            c["outcome"],
            c["effect"],
        )
        for c in v["criteria"]
    )
    table = TableBlock(
        (
            "scope",
            "criterion",
            "measured (SI)",
            "± 1σ scatter",
            "limit (SI)",
            "outcome",
            "on failure",
        ),
        rows,
        caption="Acceptance criteria (SI units: m, m², shares)",
        float_format="{:.4g}",
    )
    return (TextBlock(text), table)
