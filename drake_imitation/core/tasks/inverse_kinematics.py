"""Inverse kinematics of a path for the simulated demonstrator.

A person moving the hand along a path keeps a comfortable posture; here
that is the same Gaussian fusion the reproduction uses: a tight task-space
Gaussian on the hand position, optionally one on the hand's rotation, and a
loose joint-space
Gaussian towards a natural posture. Pure numpy over any kinematics
(`PlantKinematics`).
"""

import numpy as np

from drake_imitation.core.fusion import solve_information, task_information
from drake_imitation.core.rotations import log_map
from drake_imitation.errors import ImitationError


def solve_path(
    kinematics,
    positions,
    q_start,
    *,
    posture=None,
    position_tolerance=1e-3,
    posture_variance=0.5,
    damping=0.05,
    iterations=20,
    orientations=None,
    orientation_tolerance=0.03,
    free_roll=False,
):
    """Joint configurations that put the end effector on `positions`.

    Args:
        kinematics: `num_positions`, `position(q)`, `jacobian(q)` and joint
            limits (`position_lower_limits`, `position_upper_limits`).
        positions: (N, 3) end-effector positions, metres.
        q_start: (m,) configuration to start the first solve from.
        posture: (m,) comfortable posture; `q_start` by default.
        position_tolerance: Standard deviation of the hand-position
            Gaussian, metres; also the largest error accepted.
        posture_variance: rad^2 of the posture Gaussian.
        damping: lambda of the damped least squares.
        iterations: Gauss-Newton iterations per sample at most.
        orientations: (N, 3, 3) rotations R_WE the end-effector frame
            should have, or None. Needs `rotation(q)` and
            `angular_jacobian(q)` of the kinematics.
        orientation_tolerance: Standard deviation of the rotation's angle
            about each axis, radians.
        free_roll: Leave the turn about the target's approach axis (its
            +z) free: only where that axis points is asked (a round sponge
            on a board).

    Returns:
        (N, m) configurations, each warm-started from the previous one.

    Raises:
        ImitationError: if a position cannot be reached within 5 times the
            tolerance, or a rotation within 5 times its tolerance
            (naming the sample index and the error).
    """
    positions = np.asarray(positions, dtype=float)
    q = np.array(q_start, dtype=float)
    posture = q.copy() if posture is None else np.asarray(posture, float)
    lower = getattr(kinematics, "position_lower_limits", -np.inf)
    upper = getattr(kinematics, "position_upper_limits", np.inf)
    precision = np.full(3, 1.0 / position_tolerance**2)
    joint_precision = np.full(len(q), 1.0 / posture_variance)
    joint_information = np.diag(joint_precision)
    out = np.empty((len(positions), len(q)))
    for k, target in enumerate(positions):
        rotation = None if orientations is None else orientations[k]
        turning = np.eye(3) / orientation_tolerance**2
        if free_roll and rotation is not None:
            axis = np.asarray(rotation)[:, 2]
            turning -= np.outer(axis, axis) / orientation_tolerance**2
        best = (np.inf, q)
        for _ in range(iterations):
            error = target - kinematics.position(q)
            turn = _turn_to(kinematics, q, rotation, free_roll)
            # Steps clipped at the joint limits need not descend: keep the
            # best configuration seen.
            cost = (error @ error) / position_tolerance**2 + (
                turn @ turn
            ) / orientation_tolerance**2
            if cost < best[0]:
                best = (cost, q)
            miss, angle = np.linalg.norm(error), np.linalg.norm(turn)
            if (
                miss < 0.1 * position_tolerance
                and angle < 0.1 * orientation_tolerance
            ):
                break  # (miss and angle are q's)
            terms = [
                task_information(
                    kinematics.jacobian(q),
                    precision,
                    precision * error,
                    damping,
                ),
                (joint_information, joint_precision * (posture - q)),
            ]
            if rotation is not None:
                terms.append(
                    task_information(
                        kinematics.angular_jacobian(q),
                        turning,
                        turning @ turn,
                        damping,
                    )
                )
            # Eq. 15's mean (`fusion.fuse` without the covariance).
            step, _ = solve_information(
                sum(L for L, _ in terms),
                sum(e for _, e in terms),
                covariance=False,
            )
            q = np.clip(q + step, lower, upper)
        else:
            q = best[1]
            miss = np.linalg.norm(target - kinematics.position(q))
            angle = np.linalg.norm(_turn_to(kinematics, q, rotation, free_roll))
        if miss > 5 * position_tolerance:
            raise ImitationError(
                f"demonstrator cannot reach path sample {k} at "
                f"{np.round(target, 3).tolist()}: {miss:.3f} m away"
            )
        if angle > 5 * orientation_tolerance:
            raise ImitationError(
                f"demonstrator cannot turn the hand as planned at path "
                f"sample {k}: {np.degrees(angle):.1f} degrees off"
            )
        out[k] = q
    return out


def _turn_to(kinematics, q, rotation, free_roll=False):
    """(3,) the rotation vector (world axes) from the end effector's
    rotation at q to `rotation` (zeros for None); with `free_roll`, the
    shortest turn of its +z axis onto the target's."""
    if rotation is None:
        return np.zeros(3)
    R = kinematics.rotation(q)
    if not free_roll:
        return log_map(np.asarray(rotation) @ R.T)
    z, axis = R[:, 2], np.asarray(rotation)[:, 2]
    cross = np.cross(z, axis)
    sine, cosine = np.linalg.norm(cross), float(z @ axis)
    if sine < 1e-12:
        return np.zeros(3)  # aligned (or exactly opposite: no direction)
    return np.arctan2(sine, cosine) * cross / sine
