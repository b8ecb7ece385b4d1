"""Robot kinematics: FK, Jacobian and all-branch IK throughput against pinocchio / plain DLS."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from bench.timing_utils import median_time
from planning.robot import Robot, load_robot, rotation_error

N = 2000  # configurations per timing
N_IK = 300  # poses per IK timing


def _dls_ik(robot, model, data, fid, T: np.ndarray, q0: np.ndarray) -> np.ndarray | None:
    """Reference: plain damped-least-squares IK on pinocchio's FK/Jacobian from one seed."""
    q = q0.copy()
    target = pin.SE3(T[:3, :3], T[:3, 3])
    for _ in range(200):
        pin.forwardKinematics(model, data, q)
        pin.updateFramePlacements(model, data)
        M = data.oMf[fid]
        e = np.concatenate(
            [target.translation - M.translation, rotation_error(target.rotation, M.rotation)]
        )
        if np.max(np.abs(e)) < 1e-10:
            return q
        J = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)
        q = q + J.T @ np.linalg.solve(J @ J.T + 1e-4 * np.eye(6), e)
    return None


def run() -> str:
    robot = load_robot("kr16_2")
    rng = np.random.default_rng(0)
    qs = rng.uniform(robot.limits.lower, robot.limits.upper, size=(N, 6))
    return _fk_section(robot, qs) + _ik_section(robot, qs)


def _row(name: str, t: float, ref: float, refname: str) -> str:
    return f"| {name} | {t * 1e6:.1f} us | {1 / t:,.0f} /s | {t / ref:.2f} x {refname} |"


def _fk_section(robot: Robot, qs: np.ndarray) -> str:
    """FK and Jacobians against pinocchio called from Python on the same URDF and q."""
    model, data, fid = robot.pinocchio

    def pin_fk() -> None:
        for q in qs:
            pin.forwardKinematics(model, data, q)
            pin.updateFramePlacements(model, data)

    def pin_jac() -> None:
        for q in qs:
            pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)

    t_pin = median_time(pin_fk, repeats=5) / N
    t_fk = median_time(lambda: [robot.fk(q) for q in qs], repeats=5) / N
    t_cf = median_time(lambda: [robot.kinematics.flange(q) for q in qs], repeats=5) / N
    t_tcp = median_time(lambda: [robot.tcp(q) for q in qs], repeats=5) / N
    t_many = median_time(lambda: robot.fk_many(qs), repeats=5) / N
    t_lp = median_time(lambda: [robot.link_poses(q) for q in qs], repeats=5) / N
    t_pjac = median_time(pin_jac, repeats=5) / N
    t_jac = median_time(lambda: [robot.jacobian(q) for q in qs], repeats=5) / N
    t_jmany = median_time(lambda: robot.jacobian_many(qs), repeats=5) / N

    lines = [
        "## Robot kinematics (KR 16-2)",
        "",
        f"Random q inside the limits; per-call times are medians of repeated loops over {N} "
        f"configurations ({N_IK} poses for IK). Reference = pinocchio called from Python on the "
        "same URDF and q (forwardKinematics + updateFramePlacements; computeFrameJacobian).",
        "",
        "| operation | time per call | rate | ratio |",
        "|---|---|---|---|",
        f"| pinocchio FK (reference) | {t_pin * 1e6:.1f} us | {1 / t_pin:,.0f} /s | 1.00 |",
        _row("robot.fk (pinocchio backend, returns a 4x4 array)", t_fk, t_pin, "pinocchio FK"),
        _row("closed-form FK, scalar Python (kinematics.flange)", t_cf, t_pin, "pinocchio FK"),
        _row("tcp", t_tcp, t_pin, "pinocchio FK"),
        _row("fk_many (batched NumPy, per q)", t_many, t_pin, "pinocchio FK"),
        _row("link_poses (8 frames)", t_lp, t_pin, "pinocchio FK"),
        f"| pinocchio Jacobian (reference) | {t_pjac * 1e6:.1f} us | {1 / t_pjac:,.0f} /s | 1.00 |",
        _row("jacobian", t_jac, t_pjac, "pinocchio Jacobian"),
        _row("jacobian_many (per q)", t_jmany, t_pjac, "pinocchio Jacobian"),
        "",
    ]
    return "\n".join(lines) + "\n"


def _ik_section(robot: Robot, qs: np.ndarray) -> str:
    """All-branch IK against damped least squares (one branch) on the same poses."""
    model, data, fid = robot.pinocchio
    Ts = robot.fk_many(qs[:N_IK])
    n_sol = sum(len(robot.ik(T, frame="flange")) for T in Ts)
    t_ik = median_time(lambda: [robot.ik(T, frame="flange") for T in Ts], repeats=3) / N_IK
    seed = robot.home.copy()
    sols = [_dls_ik(robot, model, data, fid, T, seed) for T in Ts[:100]]
    ok = sum(s is not None for s in sols)
    t_dls = (
        median_time(
            lambda: [_dls_ik(robot, model, data, fid, T, seed) for T in Ts[:100]], repeats=3
        )
        / 100
    )
    per_sol = t_ik / (n_sol / N_IK)
    dls_per_sol = t_dls / max(ok / 100, 1e-9)

    lines = [
        f"IK: closed form + refinement returns all branches ({n_sol / N_IK:.1f} on average per "
        f"pose); the reference is damped least squares (pinocchio FK/Jacobian, seed = home, "
        f"tol 1e-10) which finds one branch and converged on {ok}/100 poses.",
        "",
        "| IK | time per pose | time per solution | solutions/s | ratio per solution |",
        "|---|---|---|---|---|",
        f"| DLS reference (1 branch) | {t_dls * 1e6:.0f} us | {dls_per_sol * 1e6:.0f} us | "
        f"{1 / dls_per_sol:,.0f} | 1.00 |",
        f"| robot.ik (all branches) | {t_ik * 1e6:.0f} us | {per_sol * 1e6:.1f} us | "
        f"{1 / per_sol:,.0f} | {per_sol / dls_per_sol:.3f} |",
    ]
    return "\n".join(lines) + "\n"
