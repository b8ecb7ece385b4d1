"""Directional emissivity models, all vectorised callables ``model(theta_rad) -> eps``.

``CosineFit`` is the paper's fit (read as documented in ``planning.emissivity.cosine``),
``FresnelDielectric`` the smooth-dielectric physics, ``TableModel`` a user table. Any callable
with the same signature (``EmissivityModel``) plugs in wherever a model is taken.
"""

from planning.emissivity.base import EmissivityModel, as_angles
from planning.emissivity.cosine import CosineFit
from planning.emissivity.fresnel import FresnelDielectric
from planning.emissivity.spec import emissivity_from_schema
from planning.emissivity.table import TableModel

__all__ = [
    "CosineFit",
    "EmissivityModel",
    "FresnelDielectric",
    "TableModel",
    "as_angles",
    "emissivity_from_schema",
]
