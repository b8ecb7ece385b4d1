"""The report's setups section: per clamping, the operator's instruction and the part's pose.

The pose is given as the operator reads it at the KUKA edge: X, Y, Z in mm and A, B, C in
degrees (R = Rz(A) Ry(B) Rx(C)), the same numbers as the KRL program's comment block
(``planning.export.krl_setups``).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from planning.coverage import CoverageResult
from planning.export import pose_frame_text
from service.virtual.report.document import Section, TableBlock, TextBlock

__all__ = ["setups_section", "setups_summary"]


def setups_summary(coverage: CoverageResult) -> list[dict[str, Any]]:
    """JSON-ready rows, one per setup: instruction, pose (mm/deg text), views, coverage."""
    return [
        {
            "setup": k,
            "instruction": st.instruction,
            "part_pose_kuka": pose_frame_text(np.asarray(st.part_pose)),
            "views": len(st.viewpoint_indices),
            "area_coverage": st.area_coverage,
            "added_coverage": st.added_coverage,
        }
        for k, st in enumerate(coverage.setups, start=1)
    ]


def setups_section(rows: Sequence[Mapping[str, Any]]) -> Section | None:
    """The section when the plan has several setups (None for one: nothing to re-clamp)."""
    if len(rows) < 2:
        return None
    table = TableBlock(
        ("setup", "operator's instruction before it", "part pose X Y Z mm, A B C deg",
         "views", "added coverage (%)"),
        tuple(
            (r["setup"], r["instruction"], r["part_pose_kuka"], r["views"],
             100.0 * r["added_coverage"])
            for r in rows
        ),
        caption="The clampings in order; the KRL program stops (HALT) before each setup after "
        "the first, with the instruction as its acknowledgement message",
        float_format="{:.1f}",
    )  # fmt: skip
    note = TextBlock(
        "Between setups the robot waits at home: re-clamp the part as instructed, check its "
        "pose against the table, acknowledge the message on the pendant and restart."
    )
    return Section("Setups", (table, note))
