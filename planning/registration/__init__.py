"""Part registration: the part's pose in the world from a depth scan.

- :func:`register_scan` — global initialisation over the fixture's plausible poses, then
  point-to-plane ICP with outlier rejection; fitness and RMSE; :class:`ScanMismatchError`
  when the scan does not show the part.
- :func:`icp_point_to_plane`, :class:`SurfaceModel` — the ICP and its target.
- :func:`read_scan` / :func:`write_scan` — PLY, PCD, XYZ point clouds.
- :func:`synthetic_scan`, :func:`perturbed_pose` — scans with a known truth.
"""

from planning.registration.errors import RegistrationError, ScanMismatchError
from planning.registration.icp import IcpResult, SurfaceModel, icp_point_to_plane
from planning.registration.register import register_scan, score_pose
from planning.registration.scan_io import SCAN_SUFFIXES, read_scan, write_scan
from planning.registration.synthetic import perturbed_pose, synthetic_scan

__all__ = [
    "SCAN_SUFFIXES",
    "IcpResult",
    "RegistrationError",
    "ScanMismatchError",
    "SurfaceModel",
    "icp_point_to_plane",
    "perturbed_pose",
    "read_scan",
    "register_scan",
    "score_pose",
    "synthetic_scan",
    "write_scan",
]
