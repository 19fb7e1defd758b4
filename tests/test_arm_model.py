"""The anthropomorphic arm model: its forward kinematics equals Drake's for
models/human_arm.sdf, and the geometric inverse recovers the joint angles."""

from pathlib import Path

import numpy as np
import pytest

from drake_imitation.core.capture.arm_model import (
    JOINT_NAMES,
    ArmLengths,
    ArmModel,
    forward_kinematics,
    inverse_kinematics,
)

pytestmark = pytest.mark.drake  # needs pydrake (see conftest.py)

HUMAN_ARM = Path(__file__).resolve().parent.parent / "models/human_arm.sdf"
SHOULDER = np.array([0.0, 0.0, 1.12])


@pytest.fixture(scope="module")
def drake_arm():
    from pydrake.math import RigidTransform
    from pydrake.multibody.parsing import Parser
    from pydrake.multibody.plant import MultibodyPlant

    plant = MultibodyPlant(0.0)
    (arm,) = Parser(plant).AddModels(str(HUMAN_ARM))
    plant.WeldFrames(
        plant.world_frame(),
        plant.GetFrameByName("base", arm),
        RigidTransform(SHOULDER),
    )
    plant.Finalize()
    lower = plant.GetPositionLowerLimits()
    upper = plant.GetPositionUpperLimits()
    names = [
        plant.get_joint(plant.GetJointIndices(arm)[i]).name()
        for i in range(plant.num_positions())
    ]
    return plant, plant.CreateDefaultContext(), lower, upper, names


def random_q(rng, lower, upper, n, margin=0.05):
    return rng.uniform(lower + margin, upper - margin, size=(n, 7))


def test_forward_kinematics_equals_drake(drake_arm):
    plant, context, lower, upper, names = drake_arm
    assert tuple(names) == JOINT_NAMES
    rng = np.random.default_rng(0)
    for q in random_q(rng, lower, upper, 20):
        plant.SetPositions(context, q)
        ours = forward_kinematics(q, SHOULDER)
        for name in ("upper_arm", "forearm", "hand", "tool"):
            frame = plant.GetFrameByName(name)
            X = frame.CalcPoseInWorld(context).GetAsMatrix4()
            np.testing.assert_allclose(ours[name], X, atol=1e-12)


def test_round_trip_recovers_joint_angles(drake_arm):
    _, _, lower, upper, _ = drake_arm
    rng = np.random.default_rng(1)
    # The elbow bent by at least 0.4 rad: the arm's plane is defined.
    lower = lower.copy()
    lower[3] = 0.4
    worst = 0.0
    for q in random_q(rng, lower, upper, 200):
        X = forward_kinematics(q, SHOULDER)
        q_hat = inverse_kinematics(
            SHOULDER,
            X["forearm"][:3, 3],
            X["hand"][:3, 3],
            X["hand"][:3, :3],
            R_WU=X["upper_arm"][:3, :3],
        )
        worst = max(worst, np.abs(q_hat - q).max())
    assert worst < 1e-9


def test_straight_elbow_uses_upper_arm_rotation():
    q = np.array([0.4, 0.3, 0.7, 0.0, 0.2, -0.3, 0.1])
    X = forward_kinematics(q, SHOULDER)
    q_hat = inverse_kinematics(
        SHOULDER,
        X["forearm"][:3, 3],
        X["hand"][:3, 3],
        X["hand"][:3, :3],
        R_WU=X["upper_arm"][:3, :3],
    )
    np.testing.assert_allclose(q_hat, q, atol=1e-9)


def test_lengths_calibrated_from_first_frames():
    rng = np.random.default_rng(2)
    true = ArmLengths(0.31, 0.26, 0.08)
    model = ArmModel(SHOULDER, calibration_frames=8)
    # Away from the shoulder singularity (abduction pi/2).
    qs = rng.uniform(
        [-0.5, 0, -1, 0.5, -1, -1, -0.4],
        [2.5, 1.2, 1, 2.4, 1, 1, 0.5],
        size=(12, 7),
    )
    errors = []
    for q in qs:
        X = forward_kinematics(q, SHOULDER, true)
        noise = rng.normal(0.0, 0.002, size=(2, 3))
        q_hat = model.joint_angles(
            X["forearm"][:3, 3] + noise[0],
            X["hand"][:3, 3] + noise[1],
            X["hand"][:3, :3],
            X["upper_arm"][:3, :3],
        )
        errors.append(np.abs(q_hat - q).max())
        tool = model.end_effector(X["hand"][:3, 3], X["hand"][:3, :3])
        np.testing.assert_allclose(tool, X["tool"][:3, 3], atol=1e-12)
    assert model.calibrated
    assert abs(model.lengths.upper_arm - 0.31) < 0.003
    assert abs(model.lengths.forearm - 0.26) < 0.003
    # 2 mm of joint-centre noise costs well under 0.05 rad.
    assert max(errors) < 0.05
