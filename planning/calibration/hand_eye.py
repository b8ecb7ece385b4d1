"""Hand-eye calibration: the camera's pose in the flange frame, and the target's in the world.

Every pair ``k`` (``world_from_flange[k]`` from forward kinematics, ``camera_from_target[k]``
from the camera, e.g. ``solvePnP`` or ``calibrateCamera``) implies a target pose
``world_from_flange[k] @ flange_from_camera @ camera_from_target[k]``; the target does not
move, so the spread of these poses is the residual of a mount. OpenCV's closed forms (Tsai,
Park, Horaud, Andreff, Daniilidis) each give a mount; the one with the smallest score
(translation RMS + ``length_scale_m`` x rotation RMS) is kept, then optionally refined by joint
least squares over the mount and the target pose, kept only when the score drops.

Frames at the edge: the robot poses a user brings come from the controller, so
``PAIRS.json`` reads them as KUKA ``$FLANGE`` (= ROS-I ``tool0``) poses unless it says
``pose_frame = "link6"``; they are converted to the project's flange frame (link 6) here, and
the result gives the mount both in ``$FLANGE`` (matrix and KRL FRAME, for ``$TOOL``) and in
link 6 (for the tool model).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy.optimize import least_squares
from scipy.spatial.transform import Rotation

from api_schemas.kinds.calibration import (
    HandEyeOptionsModel,
    HandEyePairsModel,
    HandEyeResultModel,
    HandEyeSolverModel,
    KukaFrameModel,
    PoseFrame,
)
from planning.calibration.errors import CalibrationError
from planning.export.krl_frames import LINK6_FROM_FLANGE, kuka_frame

__all__ = [
    "calibrate_hand_eye",
    "hand_eye_residuals",
    "link6_poses",
    "mean_pose",
    "pairs_from_model",
]

_CV_METHODS = {
    "tsai": "CALIB_HAND_EYE_TSAI",
    "park": "CALIB_HAND_EYE_PARK",
    "horaud": "CALIB_HAND_EYE_HORAUD",
    "andreff": "CALIB_HAND_EYE_ANDREFF",
    "daniilidis": "CALIB_HAND_EYE_DANIILIDIS",
}


def _rigid(T: np.ndarray, what: str) -> np.ndarray:
    """A (4, 4) float64 rigid transform with its rotation re-orthonormalised (SVD)."""
    M = np.asarray(T, dtype=np.float64)
    if M.shape != (4, 4) or not np.all(np.isfinite(M)) or not np.allclose(M[3], [0, 0, 0, 1]):
        raise CalibrationError(f"{what}: expected a finite 4 x 4 homogeneous transform")
    U, S, Vt = np.linalg.svd(M[:3, :3])
    if np.linalg.det(U @ Vt) < 0 or np.abs(S - 1.0).max() > 1e-3:
        raise CalibrationError(f"{what}: the 3 x 3 block is not a rotation (orthonormal, det +1)")
    out = M.copy()
    out[:3, :3] = U @ Vt
    return out


def link6_poses(world_from_flange: np.ndarray, pose_frame: PoseFrame) -> np.ndarray:
    """(n, 4, 4) world_from_link6 from flange poses in ``pose_frame``: KUKA ``$FLANGE`` poses
    (``"kuka_flange"``) are ``world_from_link6 @ LINK6_FROM_FLANGE``."""
    wf = np.asarray(world_from_flange, dtype=np.float64)
    if pose_frame == "link6":
        return wf
    if pose_frame == "kuka_flange":
        return wf @ np.linalg.inv(LINK6_FROM_FLANGE)
    raise CalibrationError(f"pose_frame: expected 'kuka_flange' or 'link6', got {pose_frame!r}")


def pairs_from_model(model: HandEyePairsModel) -> tuple[np.ndarray, np.ndarray]:
    """(n, 4, 4) world_from_link6 (converted from ``model.pose_frame``) and
    camera_from_target arrays from ``PAIRS.json``."""
    wf = np.stack(
        [
            _rigid(np.array(T), f"world_from_flange[{k}]")
            for k, T in enumerate(model.world_from_flange)
        ]
    )
    wf = link6_poses(wf, model.pose_frame)
    ct = np.stack(
        [
            _rigid(np.array(T), f"camera_from_target[{k}]")
            for k, T in enumerate(model.camera_from_target)
        ]
    )
    return wf, ct


def mean_pose(poses: np.ndarray) -> np.ndarray:
    """(4, 4) chordal mean of (n, 4, 4) rigid transforms (rotation: quaternion mean)."""
    T = np.eye(4)
    T[:3, :3] = Rotation.from_matrix(poses[:, :3, :3]).mean().as_matrix()
    T[:3, 3] = poses[:, :3, 3].mean(axis=0)
    return T


def hand_eye_residuals(
    world_from_flange: np.ndarray, camera_from_target: np.ndarray, flange_from_camera: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Target pose implied by a mount, and each pair's deviation from it.

    Returns
    -------
    world_from_target : (4, 4) float64 mean of the per-pair target poses.
    rotation_rad : (n,) float64 angle of each pair's target pose from the mean.
    translation_m : (n,) float64 distance of each pair's target position from the mean.
    """
    per_pair = world_from_flange @ flange_from_camera @ camera_from_target
    wt = mean_pose(per_pair)
    rel = Rotation.from_matrix(wt[:3, :3].T @ per_pair[:, :3, :3])
    return wt, rel.magnitude(), np.linalg.norm(per_pair[:, :3, 3] - wt[:3, 3], axis=1)


def _score(
    name: str, wf: np.ndarray, ct: np.ndarray, X: np.ndarray, length_scale_m: float
) -> tuple[HandEyeSolverModel, np.ndarray]:
    wt, rot, tr = hand_eye_residuals(wf, ct, X)
    r_rms = float(np.sqrt(np.mean(rot**2)))
    t_rms = float(np.sqrt(np.mean(tr**2)))
    return (
        HandEyeSolverModel(
            method=name,
            rotation_rms_rad=r_rms,
            translation_rms_m=t_rms,
            score_m=t_rms + length_scale_m * r_rms,
        ),
        wt,
    )


def _closed_form(method: str, wf: np.ndarray, ct: np.ndarray) -> np.ndarray | None:
    import cv2

    try:
        R, t = cv2.calibrateHandEye(
            list(wf[:, :3, :3]),
            list(wf[:, :3, 3]),
            list(ct[:, :3, :3]),
            list(ct[:, :3, 3]),
            method=getattr(cv2, _CV_METHODS[method]),
        )
    except cv2.error:
        return None
    X = np.eye(4)
    X[:3, :3] = np.asarray(R, dtype=np.float64)
    X[:3, 3] = np.asarray(t, dtype=np.float64).ravel()
    if not np.all(np.isfinite(X)):
        return None
    try:
        return _rigid(X, method)
    except CalibrationError:
        return None


def _to_pose(v: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = Rotation.from_rotvec(v[:3]).as_matrix()
    T[:3, 3] = v[3:]
    return T


def _refine(
    wf: np.ndarray, ct: np.ndarray, X0: np.ndarray, Y0: np.ndarray, length_scale_m: float
) -> np.ndarray:
    """Mount X of the joint least squares over X and the target pose Y of
    ``Y^-1 W_k X C_k = I`` (the target pose is re-derived from X by the caller)."""
    Yi0 = np.linalg.inv(Y0)

    def pack(T: np.ndarray) -> np.ndarray:
        return np.concatenate([Rotation.from_matrix(T[:3, :3]).as_rotvec(), T[:3, 3]])

    def fun(p: np.ndarray) -> np.ndarray:
        X, Yi = _to_pose(p[:6]), _to_pose(p[6:])
        E = Yi @ wf @ X @ ct
        rot = Rotation.from_matrix(E[:, :3, :3]).as_rotvec() * length_scale_m
        return np.concatenate([rot, E[:, :3, 3]], axis=1).ravel()

    sol = least_squares(fun, np.concatenate([pack(X0), pack(Yi0)]), method="lm", xtol=1e-14)
    return _to_pose(sol.x[:6])


def _check_motion(wf: np.ndarray) -> None:
    """Hand-eye needs rotations about at least two non-parallel axes between the poses."""
    rel = Rotation.from_matrix(wf[0, :3, :3].T @ wf[1:, :3, :3])
    angles = rel.magnitude()
    axes = rel.as_rotvec()[angles > np.deg2rad(2.0)]
    if (
        len(axes) < 2
        or np.linalg.matrix_rank(axes / np.linalg.norm(axes, axis=1)[:, None], 0.1) < 2
    ):
        raise CalibrationError(
            "world_from_flange: the robot poses must rotate the flange by more than 2 deg "
            "about at least two different axes (the mount is not observable otherwise)"
        )


def calibrate_hand_eye(
    world_from_flange: np.ndarray | Sequence[np.ndarray],
    camera_from_target: np.ndarray | Sequence[np.ndarray],
    options: HandEyeOptionsModel = HandEyeOptionsModel(),
) -> HandEyeResultModel:
    """The camera mount ``flange_from_camera`` and the target pose ``world_from_target``.

    Parameters
    ----------
    world_from_flange : (n, 4, 4) float64 flange poses in the project's flange frame (link 6,
        robot FK), m; controller ($FLANGE) poses go through ``link6_poses`` first
        (``pairs_from_model`` does it for ``PAIRS.json``).
    camera_from_target : (n, 4, 4) float64 target poses seen by the camera, m.
    options : solvers to compare, refinement, the rotation-to-length scale of the score.

    Returns
    -------
    HandEyeResultModel with the chosen mount, the target pose, the residuals of the choice and
    of every solver.
    """
    wf = np.stack([_rigid(T, f"world_from_flange[{k}]") for k, T in enumerate(world_from_flange)])
    ct = np.stack([_rigid(T, f"camera_from_target[{k}]") for k, T in enumerate(camera_from_target)])
    if len(wf) != len(ct):
        raise CalibrationError(
            f"world_from_flange has {len(wf)} poses, camera_from_target {len(ct)}: one each per pair"
        )
    if len(wf) < 3:
        raise CalibrationError(f"hand-eye needs at least 3 pose pairs, got {len(wf)}")
    _check_motion(wf)
    ls = options.length_scale_m
    solvers: list[HandEyeSolverModel] = []
    best: tuple[float, str, np.ndarray, np.ndarray] | None = None
    for name in options.methods:
        X = _closed_form(name, wf, ct)
        if X is None:
            continue
        model, wt = _score(name, wf, ct, X, ls)
        solvers.append(model)
        if best is None or model.score_m < best[0]:
            best = (model.score_m, name, X, wt)
    if best is None:
        raise CalibrationError(f"no hand-eye solver of {options.methods} found a solution")
    score, method, X, wt = best
    if options.refine:
        Xr = _refine(wf, ct, X, wt, ls)
        model, wtr = _score(f"{method}+refined", wf, ct, Xr, ls)
        solvers.append(model)
        if model.score_m < score:
            method, X, wt = model.method, _rigid(Xr, "refined mount"), wtr
    chosen = next(s for s in solvers if s.method == method)
    x, y, z, a, b, c = kuka_frame(X)
    return HandEyeResultModel(
        kuka_flange_from_camera=(np.linalg.inv(LINK6_FROM_FLANGE) @ X).tolist(),
        flange_from_camera=X.tolist(),
        kuka_tool=KukaFrameModel(x_mm=x, y_mm=y, z_mm=z, a_deg=a, b_deg=b, c_deg=c),
        world_from_target=wt.tolist(),
        method=method,
        rotation_rms_rad=chosen.rotation_rms_rad,
        translation_rms_m=chosen.translation_rms_m,
        n_pairs=len(wf),
        solvers=solvers,
    )
