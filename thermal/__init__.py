"""Thermal physics and thermogram processing (no web imports).

Modules: ``laminate``, ``excitation`` (the lamp), ``quadrupole`` (exact 1-D), ``fe1d``,
``fe3d``, ``simulate``, ``thermogram`` (the sequence type), ``io`` (readers/writers),
``heating`` (flash / pulse / step of a record), ``slab`` (1-D slab under any heating),
``preprocess``, ``ppt`` (pulsed phase thermography), ``thickness`` (forward models, blind
frequency, model inversion, flags), ``adequacy`` (does the model describe the pixel),
``defects`` (defect maps), ``delamination`` (delaminations by their contrast against the
sound ring of their own laminate, depth from its time structure), ``material_fit`` (slab parameters on a sound area),
``analysis`` + ``analysis_options`` (the pipeline), ``mapping``. Units are SI, temperatures in K.

Exception tree (``thermal.errors``)::

    ThermalError
    ├── LaminateError        layer properties missing, non-physical
    ├── ExcitationError      power, pulse, lag or footprint out of range
    ├── SimulationError      model or sampling cannot be run as asked
    ├── ThermogramError      sequence malformed (shape, NaN, frame rate)
    │   └── ReadError        file missing, truncated or of an unknown layout
    └── AnalysisError        PPT / thickness / mapping cannot proceed
"""

from thermal.errors import (
    AnalysisError,
    ExcitationError,
    LaminateError,
    ReadError,
    SimulationError,
    ThermalError,
    ThermogramError,
)
from thermal.thermogram import Thermogram

__all__ = [
    "AnalysisError",
    "ExcitationError",
    "LaminateError",
    "ReadError",
    "SimulationError",
    "ThermalError",
    "Thermogram",
    "ThermogramError",
]
