"""The angular rows of the fusion (Eq. 12-16 extended to orientation) and
the simulated person's hand rotation, against closed forms (core, no
pydrake)."""

import numpy as np
import pytest

from drake_imitation.core import rotations
from drake_imitation.core.kernels import rotation_log
from drake_imitation.core.relations import (
    GaussianTrack,
    RotationTrack,
    TaskModel,
)
from drake_imitation.core.reproduction import (
    TIGHT_ORIENTATION_VARIANCE,
    IncrementalPolicy,
    reproduce,
)
from drake_imitation.core.tasks.human_motion import (
    FACING,
    facing,
    pick_and_place_motion,
    wiping_motion,
)
from drake_imitation.core.tasks.whiteboard import NORMAL, Board
from drake_imitation.errors import ImitationError

Z = np.array([0.0, 0.0, 1.0])


def about_z(angle):
    return rotations.exp_map(angle * Z)


def constant_rotation_track(R, variances, duration=2.0):
    times = np.array([0.0, duration])
    return RotationTrack(
        times, np.stack([R, R]), np.tile(np.asarray(variances, float), (2, 1))
    )


def model_with(orientations, duration=2.0):
    """A model with one far, loose relation ("box") and the given
    orientation tracks."""
    times = np.array([0.0, duration])
    box = GaussianTrack(times, np.zeros((2, 3)), np.full((2, 3), 1e6))
    return TaskModel(
        duration=duration, relations={"box": box}, orientations=orientations
    )


def rotation_step(policy, R_WE, object_rotation=None, m=3):
    """One step of a wrist whose 3 joints turn the end effector about the
    world axes (J_w = I) and do not move it (J = 0)."""
    if object_rotation is None:
        object_rotation = np.eye(3)
    q_next, _, _ = policy.step(
        1.0,
        np.zeros(m),
        np.zeros(3),
        np.zeros((3, m)),
        np.zeros((1, 3)),
        rotation=R_WE,
        angular_jacobian=np.eye(3)[:, :m],
        object_rotations=object_rotation[None],
    )
    return q_next


def test_rotation_log_matches_the_core_log_map_near_0_and_pi():
    rng = np.random.default_rng(0)
    vectors = [
        rng.normal(size=3) * s for s in (1e-9, 1e-4, 0.5, 2.0, np.pi - 1e-5)
    ]
    vectors.append(np.array([0.0, np.pi, 0.0]))
    for v in vectors:
        R = rotations.exp_map(v)
        np.testing.assert_allclose(
            rotation_log(R), rotations.log_map(R), atol=1e-7
        )


def test_two_gaussians_on_one_axis_fuse_to_the_1d_product():
    """A world track and an object track, both about z: the step is the
    precision-weighted mean of their angles (the 1-D product)."""
    a1, v1, a2, v2 = 0.3, 0.01, -0.1, 0.03
    model = model_with(
        {
            "world": constant_rotation_track(about_z(a1), [1e-3, 1e-3, v1]),
            "box": constant_rotation_track(about_z(a2), [1e-3, 1e-3, v2]),
        }
    )
    policy = IncrementalPolicy(
        model, 3, damping=0.0, joint_constraints=False, rest_variance=np.inf
    )
    q_next = rotation_step(policy, np.eye(3))
    product = (a1 / v1 + a2 / v2) / (1 / v1 + 1 / v2)
    np.testing.assert_allclose(q_next, [0.0, 0.0, product], atol=1e-9)


def test_an_object_track_is_relative_to_the_object_frame():
    """The box turned by 0.4 about z and a track asking R_OE = identity:
    the end effector turns by 0.4 with it."""
    model = model_with({"box": constant_rotation_track(np.eye(3), [1e-3] * 3)})
    policy = IncrementalPolicy(
        model, 3, damping=0.0, joint_constraints=False, rest_variance=np.inf
    )
    q_next = rotation_step(policy, np.eye(3), object_rotation=about_z(0.4))
    np.testing.assert_allclose(q_next, [0.0, 0.0, 0.4], atol=1e-9)


def test_a_held_objects_track_constrains_nothing():
    model = model_with(
        {
            "world": constant_rotation_track(about_z(0.2), [1e-3] * 3),
            "box": constant_rotation_track(about_z(-0.5), [1e-3] * 3),
        }
    )
    policy = IncrementalPolicy(
        model, 3, damping=0.0, joint_constraints=False, rest_variance=np.inf
    )
    q_next, _, _ = policy.step(
        1.0,
        np.zeros(3),
        np.zeros(3),
        np.zeros((3, 3)),
        np.zeros((1, 3)),
        attached=[True],
        rotation=np.eye(3),
        angular_jacobian=np.eye(3),
        object_rotations=np.eye(3)[None],
    )
    np.testing.assert_allclose(q_next, [0.0, 0.0, 0.2], atol=1e-9)


def test_an_axis_never_tight_does_not_constrain():
    """Upright kept (x, y tight), yaw loose at every time: a yaw error asks
    for no turn, a tilt error for all of it."""
    loose = 2 * TIGHT_ORIENTATION_VARIANCE
    mean = rotations.exp_map([0.05, 0.0, 0.8])
    model = model_with(
        {"world": constant_rotation_track(mean, [1e-3, 1e-3, loose])}
    )
    policy = IncrementalPolicy(
        model, 3, damping=0.0, joint_constraints=False, rest_variance=1.0
    )
    q_next = rotation_step(policy, np.eye(3))
    assert abs(q_next[2]) < 1e-9
    full = rotation_log(mean)
    assert q_next[0] == pytest.approx(full[0] / (1 + 1e-3), rel=1e-6)


def test_a_5_dof_arm_fuses_positions_and_orientation_as_least_squares():
    """6 task rows on 5 joints: the fused step (no damping, no rest prior)
    is the weighted least-squares solution of the stacked rows."""
    rng = np.random.default_rng(3)
    m = 5
    J, J_w = rng.normal(size=(3, m)), rng.normal(size=(3, m))
    times = np.array([0.0, 2.0])
    relation = np.array([0.02, -0.01, 0.03])
    v_pos, v_rot = 1e-4, 1e-2
    box = GaussianTrack(
        times, np.tile(relation, (2, 1)), np.full((2, 3), v_pos)
    )
    target = rotations.exp_map([0.1, -0.05, 0.2])
    model = TaskModel(
        duration=2.0,
        relations={"box": box},
        orientations={"world": constant_rotation_track(target, [v_rot] * 3)},
    )
    policy = IncrementalPolicy(
        model, m, damping=0.0, joint_constraints=False, rest_variance=np.inf
    )
    objects = np.array([[0.3, 0.1, 0.2]])
    q_next, sigma, _ = policy.step(
        1.0,
        np.zeros(m),
        np.zeros(3),
        J,
        objects,
        rotation=np.eye(3),
        angular_jacobian=J_w,
    )
    assert np.all(np.isfinite(q_next)) and np.all(np.isfinite(sigma))
    rows = np.vstack([J / np.sqrt(v_pos), J_w / np.sqrt(v_rot)])
    wanted = np.concatenate(
        [(objects[0] - relation) / np.sqrt(v_pos), rotation_log(target) / 0.1]
    )
    expected, *_ = np.linalg.lstsq(rows, wanted, rcond=None)
    np.testing.assert_allclose(q_next, expected, rtol=1e-6, atol=1e-9)


def test_orientation_off_or_tracks_missing():
    model = model_with(
        {"world": constant_rotation_track(np.eye(3), [1e-3] * 3)}
    )
    off = IncrementalPolicy(
        model, 3, joint_constraints=False, orientation=False
    )
    assert off.orientation_names == ()
    on = IncrementalPolicy(model, 3, joint_constraints=False)
    assert on.orientation_names == ("world",)
    with pytest.raises(ImitationError, match="rotation and angular_jacobian"):
        on.step(1.0, np.zeros(3), np.zeros(3), np.eye(3), np.zeros((1, 3)))
    with pytest.raises(ImitationError, match="angular_jacobian must have"):
        on.step(
            1.0,
            np.zeros(3),
            np.zeros(3),
            np.eye(3),
            np.zeros((1, 3)),
            rotation=np.eye(3),
            angular_jacobian=np.eye(2),
        )


def test_quaternion_table_keeps_its_sign_through_a_half_turn():
    """A track turning through pi about x (w crosses 0): the policy's
    interpolated mean stays on the geodesic, not through the identity."""
    times = np.linspace(0.0, 2.0, 21)
    means = rotations.exp_map(np.outer(np.linspace(2.8, 3.4, 21), [1, 0, 0]))
    track = RotationTrack(times, means, np.full((21, 3), 1e-3))
    policy = IncrementalPolicy(
        model_with({"world": track}),
        3,
        damping=0.0,
        joint_constraints=False,
        rest_variance=np.inf,
    )
    for t in (0.95, 1.05):  # between grid points, around the half turn
        q_next, _, _ = policy.step(
            t,
            np.zeros(3),
            np.zeros(3),
            np.zeros((3, 3)),
            np.zeros((1, 3)),
            rotation=track.mean(t),
            angular_jacobian=np.eye(3),
            object_rotations=np.eye(3)[None],
        )
        assert np.linalg.norm(q_next) < 1e-3


class Wrist:
    """A point robot with a spherical wrist: q = (x, y, z, rotation
    vector); the kinematics `reproduce` takes, with rotation."""

    num_positions = 6

    def position(self, q):
        return np.asarray(q[:3], float)

    def jacobian(self, q):
        return np.hstack([np.eye(3), np.zeros((3, 3))])

    def rotation(self, q):
        return rotations.exp_map(np.asarray(q[3:], float))

    def angular_jacobian(self, q):
        # Right Jacobian of exp at q[3:] (world angular velocity per
        # rotation-vector rate), by central differences.
        v, step = np.asarray(q[3:], float), 1e-6
        R = rotations.exp_map(v)
        columns = []
        for a in range(3):
            dv = np.zeros(3)
            dv[a] = step
            dR = (rotations.exp_map(v + dv) - rotations.exp_map(v - dv)) / (
                2 * step
            )
            W = dR @ R.T
            columns.append([W[2, 1], W[0, 2], W[1, 0]])
        return np.hstack([np.zeros((3, 3)), np.array(columns).T])


def test_reproduce_follows_the_orientation_track_and_ignores_it_when_off():
    times = np.linspace(0.0, 2.0, 41)
    yaw = np.linspace(0.0, 1.0, 41)
    track = RotationTrack(
        times, rotations.exp_map(np.outer(yaw, Z)), np.full((41, 3), 1e-3)
    )
    box = GaussianTrack(times, np.zeros((41, 3)), np.full((41, 3), 1e-4))
    model = TaskModel(
        duration=2.0, relations={"box": box}, orientations={"world": track}
    )
    q0 = np.zeros(6)
    on = reproduce(
        model, Wrist(), q0, {"box": [0.1, 0.0, 0.0]}, joint_constraints=False
    )
    final = Wrist().rotation(on.q[-1])
    assert np.degrees(rotations.geodesic_angle(final, about_z(1.0))) < 2.0
    np.testing.assert_allclose(on.end_effector[-1], [0.1, 0.0, 0.0], atol=1e-3)
    off = reproduce(
        model,
        Wrist(),
        q0,
        {"box": [0.1, 0.0, 0.0]},
        joint_constraints=False,
        orientation=False,
    )
    np.testing.assert_allclose(off.q[:, 3:], 0.0, atol=1e-12)


def test_reproduce_rejects_bad_object_rotations():
    model = model_with({"box": constant_rotation_track(np.eye(3), [1e-3] * 3)})
    with pytest.raises(ImitationError, match="not the task model's objects"):
        reproduce(
            model,
            Wrist(),
            np.zeros(6),
            {"box": np.zeros(3)},
            joint_constraints=False,
            object_rotations={"cup": np.eye(3)},
        )
    with pytest.raises(ImitationError, match=r"object_rotations\['box'\]"):
        reproduce(
            model,
            Wrist(),
            np.zeros(6),
            {"box": np.zeros(3)},
            joint_constraints=False,
            object_rotations={"box": 2 * np.eye(3)},
        )


def test_the_person_turns_to_a_side_grasp_and_keeps_the_cup_upright():
    rest = rotations.exp_map([0.1, -0.6, 0.2]) @ FACING
    motion = pick_and_place_motion(
        np.random.default_rng(0),
        home=[0.35, 0.0, 1.0],
        grasp=[0.33, -0.16, 0.80],
        place=[0.33, 0.14, 0.82],
        duration=6.0,
        rest_orientation=rest,
        origin=[0.0, 0.0, 1.12],
    )
    R = motion.orientation
    np.testing.assert_allclose(R[0], rest, atol=1e-9)
    np.testing.assert_allclose(R[-1], rest, atol=1e-9)
    holding = motion.gripper > 0.5
    # While the hand is closed its x axis is up: no tilt, only a turn
    # about the vertical, facing away from the person.
    np.testing.assert_allclose(
        R[holding][:, :, 0], np.tile(Z, (holding.sum(), 1)), atol=1e-9
    )
    away = motion.hand[holding] - [0.0, 0.0, 1.12]
    azimuth = np.arctan2(away[:, 1], away[:, 0])
    np.testing.assert_allclose(R[holding], facing(azimuth), atol=1e-9)
    # Smooth: no jump between samples larger than the reach's turn allows.
    steps = rotations.geodesic_angle(R[1:], R[:-1])
    assert steps.max() < 0.1


def test_the_wiping_hand_holds_the_sponge_flat_on_the_board():
    board = Board((0.6, 0.0, 1.0), 0.4, 0.3)
    motion = wiping_motion(
        np.random.default_rng(1),
        home=[0.35, 0.0, 1.0],
        board=board,
        strokes=2,
        duration=8.0,
        sponge_radius=0.04,
        rest_orientation=np.eye(3),
    )
    on_board = np.abs(board.coordinates(motion.hand)[2] - 0.04) < 1e-6
    assert on_board.sum() > 100
    approach = motion.orientation[on_board][:, :, 2]
    np.testing.assert_allclose(
        approach, np.tile(-NORMAL, (on_board.sum(), 1)), atol=1e-9
    )
    np.testing.assert_allclose(
        motion.orientation[on_board],
        np.tile(FACING, (on_board.sum(), 1, 1)),
        atol=1e-9,
    )


def test_a_far_target_is_approached_at_max_speed_with_the_turn_in_full():
    """A target 1 m away and a 0.1 rad turn: with max_speed the step moves
    the end effector max_speed * dt towards the target and still makes the
    whole turn (uncapped, the velocity limit would scale the turn down with
    the 1 m step)."""
    box = GaussianTrack([0.0, 2.0], np.zeros((2, 3)), np.full((2, 3), 1e-4))
    model = TaskModel(
        duration=2.0,
        relations={"box": box},
        orientations={
            "world": constant_rotation_track(about_z(0.1), [1e-3] * 3)
        },
    )
    dt, wrist = 0.01, Wrist()
    q = np.zeros(6)
    target = np.array([[1.0, 0.0, 0.0]])
    for max_speed, velocity in ((0.5, 100.0), (np.inf, 1.0)):
        policy = IncrementalPolicy(
            model,
            6,
            damping=0.0,
            joint_constraints=False,
            rest_variance=np.inf,
            velocity_limits=np.full(6, velocity),
            max_speed=max_speed,
        )
        q_next, _, _ = policy.step(
            1.0,
            q,
            wrist.position(q),
            wrist.jacobian(q),
            target,
            dt=dt,
            rotation=wrist.rotation(q),
            angular_jacobian=wrist.angular_jacobian(q),
        )
        moved = np.linalg.norm(q_next[:3])
        turned = np.linalg.norm(q_next[3:])
        if np.isfinite(max_speed):
            assert moved == pytest.approx(max_speed * dt, rel=1e-6)
            assert turned == pytest.approx(0.1, rel=1e-6)
        else:  # the whole step scaled down to the velocity limit
            assert moved == pytest.approx(velocity * dt, rel=1e-6)
            assert turned == pytest.approx(0.1 * velocity * dt, rel=1e-6)


def test_a_turn_is_capped_at_max_turn_rate():
    model = model_with(
        {"world": constant_rotation_track(about_z(0.5), [1e-3] * 3)}
    )
    policy = IncrementalPolicy(
        model,
        3,
        damping=0.0,
        joint_constraints=False,
        rest_variance=np.inf,
        max_turn_rate=2.0,
    )
    q_next, _, _ = policy.step(
        1.0,
        np.zeros(3),
        np.zeros(3),
        np.zeros((3, 3)),
        np.zeros((1, 3)),
        dt=0.01,
        rotation=np.eye(3),
        angular_jacobian=np.eye(3),
        object_rotations=np.eye(3)[None],
    )
    np.testing.assert_allclose(q_next, [0.0, 0.0, 0.02], atol=1e-9)
    with pytest.raises(ImitationError, match="max_turn_rate"):
        IncrementalPolicy(model, 3, joint_constraints=False, max_turn_rate=0)
    with pytest.raises(ImitationError, match="max_speed"):
        IncrementalPolicy(model, 3, joint_constraints=False, max_speed=-1)
