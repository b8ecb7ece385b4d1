"""Part meshes: loading and validation, and the procedural demo parts.

- :class:`Part` — a labelled surface mesh in metres with per-face nominal wall thickness.
- :func:`load_part` / :func:`validate_mesh` — STL (ASCII/binary), OBJ, PLY, GLB with explicit
  units, STEP/IGES meshed by OpenCASCADE to a chordal tolerance (:class:`CadOptions`), open
  shells with a stated wall; errors raise :class:`planning.errors.PartError`, non-fatal
  findings become warnings.
- :func:`load_regions`, :func:`apply_regions`, :func:`nominal_thickness` — a per-region
  nominal wall file (box / plane / label selectors) onto ``Part.face_thickness_m`` and labels,
  which the twin, the verdict and the report read.
- :func:`bicycle_frame` — the CFRP diamond frame of the paper (tubes labelled, Table 2 walls).
- :func:`plate`, :func:`tube` — simple parts with analytic areas for tests.
- :func:`demo_part` — the demo-part registry (``DEMO_PARTS``: name -> maker), cached.
- :class:`Delamination`, :func:`thermal_thickness_m` — hidden defects and the wall they leave.
"""

from planning.parts.bicycle import LABELS as BICYCLE_LABELS
from planning.parts.bicycle import FrameGeometry, TubeSpec, bicycle_frame, frame_tubes
from planning.parts.cad import CadOptions
from planning.parts.defects import Delamination, defect_faces, thermal_thickness_m
from planning.parts.demo import DEMO_PARTS, demo_part, demo_part_names
from planning.parts.loading import (
    FILE_TYPES,
    UNIT_SCALE,
    load_part,
    orient_outward,
    precheck_part_bytes,
    validate_mesh,
)
from planning.parts.part import Part, PartLimits
from planning.parts.regions import apply_regions, load_regions, nominal_thickness
from planning.parts.shapes import plate, tube

__all__ = [
    "BICYCLE_LABELS",
    "DEMO_PARTS",
    "FILE_TYPES",
    "UNIT_SCALE",
    "CadOptions",
    "Delamination",
    "FrameGeometry",
    "Part",
    "PartLimits",
    "TubeSpec",
    "apply_regions",
    "bicycle_frame",
    "defect_faces",
    "demo_part",
    "demo_part_names",
    "frame_tubes",
    "load_part",
    "load_regions",
    "nominal_thickness",
    "orient_outward",
    "plate",
    "precheck_part_bytes",
    "thermal_thickness_m",
    "tube",
    "validate_mesh",
]
