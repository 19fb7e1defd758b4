"""Anthropomorphic arm model: segment poses <-> joint angles (Sec. IV-A).

The paper derives the demonstrator's joint angles from the tracked marker
compounds "using an anthropomorphic arm model and straightforward geometric
operations". The model here is the one of `models/human_arm.sdf` (a right
arm, base frame B at the shoulder centre, x forward, y to the person's
left, z up; at q = 0 the arm hangs along -z):

    R_BU = Ry(-q0) Rx(-q1) Rz(q2)    shoulder flexion, abduction, rotation
    R_UF = Ry(-q3)                   elbow flexion, at p_U + R_U (0, 0, -l_u)
    R_FH = Rz(q4) Rx(q5) Ry(q6)      wrist pronation, flexion, deviation,
                                     at p_F + R_F (0, 0, -l_f)
    tool = hand * (p = (0, 0, -l_h), R = Rx(pi))

U, F, H are the frames of the links upper_arm, forearm and hand; their
origins are the shoulder, elbow and wrist centres. (Verified against
Drake's MultibodyPlant in tests/test_arm_model.py.)

The inverse is geometric, positions first (the markers' positions are far
more accurate than their orientations):

- shoulder flexion and abduction from the direction shoulder -> elbow;
- elbow flexion from the angle between upper arm and forearm;
- humeral rotation from the direction elbow -> wrist seen in the upper
  arm's frame, blended towards the upper-arm compound's own rotation where
  the elbow is nearly straight (there the plane of the arm is undefined);
- the three wrist angles from the hand compound's rotation relative to the
  forearm frame implied by the first four angles.

Lengths in metres, angles in radians, poses as (4, 4) arrays.
"""

import dataclasses

import numpy as np

from drake_imitation.errors import ImitationError

#: Joint names of models/human_arm.sdf, in the order of q.
JOINT_NAMES = (
    "shoulder_flexion",
    "shoulder_abduction",
    "shoulder_rotation",
    "elbow_flexion",
    "wrist_pronation",
    "wrist_flexion",
    "wrist_deviation",
)
#: Segment names (link names of models/human_arm.sdf).
SEGMENTS = ("upper_arm", "forearm", "hand")


def rot_x(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def rot_y(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def rot_z(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


@dataclasses.dataclass(frozen=True)
class ArmLengths:
    """Segment lengths (metres).

    Attributes:
        upper_arm: Shoulder to elbow centre.
        forearm: Elbow to wrist centre.
        hand: Wrist centre to the tool point (between the fingertips).
    """

    upper_arm: float = 0.30
    forearm: float = 0.27
    hand: float = 0.08


def _pose(R, p):
    X = np.eye(4)
    X[:3, :3] = R
    X[:3, 3] = p
    return X


def forward_kinematics(q, shoulder, lengths=ArmLengths(), R_WB=None):
    """Segment poses of the arm for joint angles q.

    Args:
        q: (7,) joint angles (rad), `JOINT_NAMES` order.
        shoulder: (3,) world position of the shoulder centre (m).
        lengths: `ArmLengths`.
        R_WB: (3, 3) orientation of the arm's base frame, identity if None.

    Returns:
        mapping "upper_arm", "forearm", "hand", "tool" -> (4, 4) world pose.
    """
    q = np.asarray(q, dtype=float)
    if q.shape != (7,):
        raise ImitationError(f"q must hold 7 joint angles, got {q.shape}")
    R_WB = np.eye(3) if R_WB is None else np.asarray(R_WB, dtype=float)
    s = np.asarray(shoulder, dtype=float)
    R_U = R_WB @ rot_y(-q[0]) @ rot_x(-q[1]) @ rot_z(q[2])
    R_F = R_U @ rot_y(-q[3])
    p_F = s + R_U @ [0.0, 0.0, -lengths.upper_arm]
    R_H = R_F @ rot_z(q[4]) @ rot_x(q[5]) @ rot_y(q[6])
    p_H = p_F + R_F @ [0.0, 0.0, -lengths.forearm]
    p_T = p_H + R_H @ [0.0, 0.0, -lengths.hand]
    return {
        "upper_arm": _pose(R_U, s),
        "forearm": _pose(R_F, p_F),
        "hand": _pose(R_H, p_H),
        "tool": _pose(R_H @ rot_x(np.pi), p_T),
    }


def _unit(v, what):
    n = np.linalg.norm(v)
    if not n > 1e-9:
        raise ImitationError(f"{what}: the joint centres coincide")
    return v / n


def _circular_blend(a, b, alpha):
    """Angle a fraction (1 - alpha) of the way from a towards b."""
    return float(
        np.arctan2(
            alpha * np.sin(a) + (1 - alpha) * np.sin(b),
            alpha * np.cos(a) + (1 - alpha) * np.cos(b),
        )
    )


#: Joint limits (rad) of models/human_arm.sdf, `JOINT_NAMES` order.
LOWER_LIMITS = np.array([-1.0, -0.5, -1.5, 0.0, -1.5, -1.2, -0.5])
UPPER_LIMITS = np.array([3.0, 2.5, 1.5, 2.6, 1.5, 1.2, 0.6])


def _wrap(a):
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


def inverse_kinematics(
    shoulder,
    elbow,
    wrist,
    R_WH,
    *,
    R_WU=None,
    R_WB=None,
    q_previous=None,
    straight_elbow=0.35,
    limits=(LOWER_LIMITS, UPPER_LIMITS),
):
    """Joint angles from joint centres and segment orientations.

    The direction of the upper arm fixes flexion and abduction up to two
    branches, (q0, q1) and (q0 - pi, -pi - q1) (wrapped); the one whose
    seven angles violate the joint limits least is taken, ties going to the
    one nearer `q_previous`.

    Args:
        shoulder, elbow, wrist: (3,) world positions of the joint centres
            (the origins of the base, forearm and hand frames) (m).
        R_WH: (3, 3) world orientation of the hand.
        R_WU: (3, 3) world orientation of the upper arm, or None; used for
            the humeral rotation where the elbow is nearly straight.
        R_WB: (3, 3) orientation of the arm's base frame (identity if None).
        q_previous: (7,) angles of the previous frame or None; used at the
            shoulder's singularity (upper arm along the abduction axis) and
            to choose between branches.
        straight_elbow: Elbow angle (rad) below which the humeral rotation
            is blended towards R_WU's.
        limits: (lower (7,), upper (7,)) joint limits (rad), or None.

    Returns:
        (7,) joint angles (rad), `JOINT_NAMES` order.
    """
    R_WB = np.eye(3) if R_WB is None else np.asarray(R_WB, dtype=float)
    s, e, w = (np.asarray(x, dtype=float) for x in (shoulder, elbow, wrist))
    d_u = R_WB.T @ _unit(e - s, "upper arm")
    v_W = R_WB.T @ _unit(w - e, "forearm")
    q1 = -np.arcsin(np.clip(d_u[1], -1.0, 1.0))
    if np.hypot(d_u[0], d_u[2]) > 1e-6:
        q0 = np.arctan2(d_u[0], -d_u[2])
    elif q_previous is not None:
        q0 = q_previous[0]
    else:
        q0 = 0.0
    best, best_key = None, None
    for b0, b1 in ((q0, q1), (_wrap(q0 - np.pi), _wrap(-np.pi - q1))):
        q = _branch(b0, b1, v_W, R_WB, R_WH, R_WU, q_previous, straight_elbow)
        violation = 0.0
        if limits is not None:
            lo, hi = limits
            violation = float(
                np.sum(np.maximum(lo - q, 0.0))
                + np.sum(np.maximum(q - hi, 0.0))
            )
        distance = (
            0.0
            if q_previous is None
            else float(np.sum(np.abs(_wrap(q - q_previous))))
        )
        key = (round(violation, 9), distance)
        if best_key is None or key < best_key:
            best, best_key = q, key
    return best


def _branch(q0, q1, v_W, R_WB, R_WH, R_WU, q_previous, straight_elbow):
    q = np.zeros(7)
    q[0], q[1] = q0, q1
    R_U0 = rot_y(-q[0]) @ rot_x(-q[1])
    v = R_U0.T @ v_W
    q[3] = np.arccos(np.clip(-v[2], -1.0, 1.0))
    q3_position = np.arctan2(v[1], v[0])
    alpha = min(1.0, np.sin(q[3]) / np.sin(straight_elbow))
    if R_WU is not None:
        M = R_U0.T @ R_WB.T @ np.asarray(R_WU, dtype=float)
        q3_rotation = np.arctan2(M[1, 0], M[0, 0])
    elif q_previous is not None:
        q3_rotation = q_previous[2]
    else:
        q3_rotation, alpha = q3_position, 1.0
    q[2] = _circular_blend(q3_position, q3_rotation, alpha)
    if alpha < 1.0:
        # The forearm through the wrist, in the blended upper-arm frame.
        v2 = rot_z(q[2]).T @ v
        q[3] = np.arctan2(v2[0], -v2[2])
    R_F = R_WB @ R_U0 @ rot_z(q[2]) @ rot_y(-q[3])
    M = R_F.T @ np.asarray(R_WH, dtype=float)
    q[5] = np.arcsin(np.clip(M[2, 1], -1.0, 1.0))
    q[6] = np.arctan2(-M[2, 0], M[2, 2])
    q[4] = np.arctan2(-M[0, 1], M[1, 1])
    return q


class ArmModel:
    """Joint angles and end effector of the demonstrator from compounds.

    Segment lengths are given, or calibrated from the first
    `calibration_frames` frames as the median distances between successive
    joint centres (shoulder-elbow, elbow-wrist); the hand length (wrist to
    tool point, not a pair of joint centres) is always given.

    Args:
        shoulder: (3,) world position of the shoulder centre (m).
        lengths: `ArmLengths`, or None to calibrate upper arm and forearm.
        hand_length: Wrist to tool point (m) when calibrating.
        calibration_frames: Frames used for the calibration.
        R_WB: (3, 3) orientation of the base frame (identity if None).
    """

    def __init__(
        self,
        shoulder,
        lengths=None,
        *,
        hand_length=0.08,
        calibration_frames=10,
        R_WB=None,
    ):
        self.shoulder = np.asarray(shoulder, dtype=float)
        self.R_WB = np.eye(3) if R_WB is None else np.asarray(R_WB, float)
        self.lengths = lengths
        self.hand_length = float(
            hand_length if lengths is None else lengths.hand
        )
        self.calibration_frames = int(calibration_frames)
        self._samples = []
        self._q = None

    @property
    def calibrated(self):
        """Whether the segment lengths are known."""
        return self.lengths is not None

    def observe(self, elbow, wrist):
        """Adds a frame to the calibration (no-op once calibrated)."""
        if self.calibrated:
            return
        self._samples.append(
            (
                np.linalg.norm(np.asarray(elbow) - self.shoulder),
                np.linalg.norm(np.asarray(wrist) - np.asarray(elbow)),
            )
        )
        if len(self._samples) >= self.calibration_frames:
            u, f = np.median(np.array(self._samples), axis=0)
            self.lengths = ArmLengths(float(u), float(f), self.hand_length)

    def joint_angles(self, elbow, wrist, R_WH, R_WU=None):
        """(7,) joint angles (rad) from one frame's estimates.

        Args:
            elbow, wrist: (3,) world positions (m) of the forearm's and
                hand's frame origins.
            R_WH: (3, 3) hand orientation; R_WU: upper-arm orientation or
                None.
        """
        self.observe(elbow, wrist)
        q = inverse_kinematics(
            self.shoulder,
            elbow,
            wrist,
            R_WH,
            R_WU=R_WU,
            R_WB=self.R_WB,
            q_previous=self._q,
        )
        self._q = q
        return q

    def end_effector(self, wrist, R_WH):
        """(3,) tool point (m): wrist + R_WH (0, 0, -hand length)."""
        return np.asarray(wrist, dtype=float) + np.asarray(R_WH) @ [
            0.0,
            0.0,
            -self.hand_length,
        ]

    @staticmethod
    def end_effector_rotation(R_WH):
        """(3, 3) the tool frame's rotation R_WT: the hand frame turned
        half a turn about its x axis, so that the tool's +z is the approach
        direction out of the hand (-z of the hand), as `human_arm.sdf`'s
        frame `tool`."""
        return np.asarray(R_WH, dtype=float) * [1.0, -1.0, -1.0]
