"""The incremental policy (Eq. 10-16) and `reproduce` on a free point
(`PointKinematics`, J = I), against closed forms. No Drake."""

import numpy as np
import pytest

from drake_imitation.core.demonstration import Demonstration
from drake_imitation.core.kinematics import PointKinematics
from drake_imitation.core.learning import learn_task
from drake_imitation.core.obstacles import Obstacle
from drake_imitation.core.relations import GaussianTrack, TaskModel
from drake_imitation.core.reproduction import IncrementalPolicy, reproduce
from drake_imitation.errors import ImitationError

DAMPING = 0.1
RATE = 100.0
DT = 1.0 / RATE


def constant_track(mean, variance, duration=2.0):
    mean = np.broadcast_to(np.asarray(mean, dtype=float), (3,))
    variance = np.broadcast_to(np.asarray(variance, dtype=float), (3,))
    return GaussianTrack(
        [0.0, duration], np.stack([mean, mean]), np.stack([variance] * 2)
    )


def model_of(duration=2.0, **relations):
    return TaskModel(duration=duration, relations=relations)


def gain(variance, damping=DAMPING, rest_variance=1.0):
    """Fraction f of Delta one step covers for a free point.

    With J = I the damped pseudo-inverse is B = (1 + lambda^2) I, so the
    fused step of one relation with precision P and the rest prior is
    step = (1 + l^2) P Delta / ((1 + l^2)^2 P + 1 / rest_variance).
    """
    b = 1.0 + damping**2
    p = 1.0 / np.asarray(variance, dtype=float)
    return b * p / (b * b * p + 1.0 / rest_variance)


# ----------------------------------------------------- one relation


def test_one_step_is_closed_form():
    c = np.array([0.05, -0.02, 0.1])
    variance = np.array([1e-3, 4e-3, 2e-2])
    model = model_of(cup=constant_track(c, variance))
    policy = IncrementalPolicy(
        model, 3, joint_constraints=False, damping=DAMPING
    )
    q0 = np.array([1.0, -0.5, 0.3])
    x_o = np.array([0.2, 0.4, 0.8])
    q1, cov, grip = policy.step(0.01, q0, q0, np.eye(3), [x_o])
    delta = x_o - q0 - c  # Eq. 11
    np.testing.assert_allclose(q1, q0 + gain(variance) * delta, rtol=1e-12)
    b = 1.0 + DAMPING**2
    np.testing.assert_allclose(
        np.diag(cov), 1.0 / (b * b / variance + 1.0), rtol=1e-12
    )
    assert grip is None


@pytest.mark.parametrize(
    "argument, call",
    [
        (
            "q",
            lambda p: p.step(
                0.01, np.zeros(2), np.zeros(3), np.eye(3), [np.zeros(3)]
            ),
        ),
        (
            "end_effector",
            lambda p: p.step(
                0.01, np.zeros(3), np.zeros(2), np.eye(3), [np.zeros(3)]
            ),
        ),
        (
            "jacobian",
            lambda p: p.step(
                0.01, np.zeros(3), np.zeros(3), np.eye(3)[:, :2], [np.zeros(3)]
            ),
        ),
        (
            "objects",
            lambda p: p.step(
                0.01, np.zeros(3), np.zeros(3), np.eye(3), [np.zeros(3)] * 2
            ),
        ),
        (
            "attached",
            lambda p: p.step(
                0.01,
                np.zeros(3),
                np.zeros(3),
                np.eye(3),
                [np.zeros(3)],
                attached=[True, False],
            ),
        ),
        (
            "distance_constraints gradients",
            lambda p: p.step(
                0.01,
                np.zeros(3),
                np.zeros(3),
                np.eye(3),
                [np.zeros(3)],
                distance_constraints=(np.ones((1, 4)), [0.1], [1e-3]),
            ),
        ),
        (
            "distance_constraints variances",
            lambda p: p.step(
                0.01,
                np.zeros(3),
                np.zeros(3),
                np.eye(3),
                [np.zeros(3)],
                distance_constraints=(np.ones((1, 3)), [0.1], [1e-3, 1e-3]),
            ),
        ),
    ],
)
def test_step_names_an_argument_of_the_wrong_shape(argument, call):
    policy = IncrementalPolicy(
        model_of(cup=constant_track(0.0, 1e-3)), 3, joint_constraints=False
    )
    with pytest.raises(ImitationError, match=f"step: {argument} must have"):
        call(policy)


@pytest.mark.parametrize("where", ["q", "objects", "jacobian", "distance"])
def test_step_refuses_a_nan_by_name(where):
    policy = IncrementalPolicy(
        model_of(cup=constant_track(0.0, 1e-3)), 3, joint_constraints=False
    )
    q, objects, jacobian = np.zeros(3), [np.zeros(3)], np.eye(3)
    distances = (np.ones((1, 3)), [0.1], [1e-3])
    if where == "q":
        q = np.array([0.0, np.nan, 0.0])
    elif where == "objects":
        objects = [np.array([np.inf, 0.0, 0.0])]
    elif where == "jacobian":
        jacobian = np.full((3, 3), np.nan)
    else:
        distances = (np.ones((1, 3)), [np.nan], [1e-3])
    with pytest.raises(ImitationError, match="not finite"):
        policy.step(
            0.01,
            q,
            np.zeros(3),
            jacobian,
            objects,
            distance_constraints=distances,
        )


def test_one_constant_relation_converges_to_object_minus_mean():
    c = np.array([0.05, -0.02, 0.1])
    x_o = np.array([0.4, 0.1, 0.9])
    model = model_of(cup=constant_track(c, 1e-3))
    q0 = np.array([-1.0, 2.0, 0.0])  # 2.5 m away
    rep = reproduce(
        model, PointKinematics(), q0, {"cup": x_o}, joint_constraints=False
    )
    assert rep.q.shape == (201, 3)
    np.testing.assert_allclose(rep.time[[0, -1]], [0.0, 2.0])
    np.testing.assert_allclose(rep.q[0], q0)
    np.testing.assert_allclose(rep.end_effector[-1], x_o - c, atol=1e-9)
    # Geometric convergence with the closed-form rate (1 - f) per step.
    f = gain(1e-3)
    error = np.linalg.norm(rep.q - (x_o - c), axis=1)
    np.testing.assert_allclose(
        error[1:4], error[0] * (1.0 - f) ** np.arange(1, 4), rtol=1e-9
    )
    assert np.all(np.isnan(rep.gripper))


def test_two_relations_converge_to_precision_weighted_combination():
    c_a, v_a = np.array([0.0, 0.0, 0.05]), np.array([1e-3, 1e-2, 4e-3])
    c_b, v_b = np.array([0.1, -0.1, 0.0]), np.array([1e-2, 1e-3, 4e-3])
    x_a, x_b = np.array([0.3, 0.2, 0.8]), np.array([0.5, -0.3, 0.7])
    model = model_of(a=constant_track(c_a, v_a), b=constant_track(c_b, v_b))
    rep = reproduce(
        model,
        PointKinematics(),
        np.zeros(3),
        {"a": x_a, "b": x_b},
        joint_constraints=False,
    )
    expected = ((x_a - c_a) / v_a + (x_b - c_b) / v_b) / (1.0 / v_a + 1.0 / v_b)
    np.testing.assert_allclose(rep.end_effector[-1], expected, atol=1e-9)
    # Neither relation alone is satisfied.
    assert np.linalg.norm(expected - (x_a - c_a)) > 0.05
    assert np.linalg.norm(expected - (x_b - c_b)) > 0.05


def test_time_varying_mean_is_tracked_with_closed_form_lag():
    m0, slope = np.array([0.0, 0.1, 0.05]), np.array([0.2, -0.1, 0.05])
    times = np.linspace(0.0, 2.0, 21)
    variance = 1e-3
    track = GaussianTrack(
        times, m0 + slope * times[:, None], np.full((21, 3), variance)
    )
    model = model_of(cup=track)
    x_o = np.array([0.5, 0.0, 0.8])
    rep = reproduce(
        model,
        PointKinematics(),
        x_o - m0 + 0.3,
        {"cup": x_o},
        joint_constraints=False,
    )
    inside = (rep.time > 0.3) & (rep.time < 1.9)
    target = x_o - (m0 + slope * rep.time[:, None])
    error = rep.end_effector - target
    # e_{k+1} = (1 - f)(e_k + slope dt) -> e = (1 - f) slope dt / f.
    f = gain(variance)
    expected = (1.0 - f) * slope * DT / f
    np.testing.assert_allclose(
        error[inside],
        np.broadcast_to(expected, error[inside].shape),
        rtol=1e-6,
        atol=1e-12,
    )
    assert np.abs(error[inside]).max() < 1e-4


# --------------------------------------------------------- limits


def test_velocity_limits_are_honoured():
    kin = PointKinematics()
    limits = np.array([0.5, 0.2, 1.0])
    kin.velocity_limits = limits
    c, x_o = np.zeros(3), np.array([1.0, -1.0, 0.5])
    model = model_of(duration=8.0, cup=constant_track(c, 1e-3, 8.0))
    rep = reproduce(
        model, kin, np.zeros(3), {"cup": x_o}, joint_constraints=False
    )
    steps = np.abs(np.diff(rep.q, axis=0))
    assert np.all(steps <= limits * DT + 1e-12)
    # The limit binds at the start (the unlimited step would be ~1 m): the
    # whole step is scaled down until its tightest joint (y) is at its
    # limit, keeping its direction (x_o - c).
    direction = np.abs(x_o - c)
    np.testing.assert_allclose(
        steps[0], direction * (limits[1] * DT / direction[1]), rtol=1e-9
    )
    np.testing.assert_allclose(rep.q[-1], x_o - c, atol=1e-6)


def test_joint_limits_are_honoured():
    kin = PointKinematics()
    kin.position_lower_limits = np.array([-0.1, -0.2, -0.3])
    kin.position_upper_limits = np.array([0.2, 0.3, 0.4])
    c = np.zeros(3)
    x_o = np.array([1.0, -1.0, 0.1])  # x above, y below the limits
    model = model_of(cup=constant_track(c, 1e-3))
    rep = reproduce(
        model, kin, np.zeros(3), {"cup": x_o}, joint_constraints=False
    )
    assert np.all(rep.q >= kin.position_lower_limits - 1e-15)
    assert np.all(rep.q <= kin.position_upper_limits + 1e-15)
    np.testing.assert_allclose(rep.q[-1], [0.2, -0.2, 0.1], atol=1e-9)


# --------------------------------------------------- held objects


def test_attached_relation_exerts_no_pull():
    model = model_of(cup=constant_track([0.1, 0.0, 0.0], 1e-3))
    policy = IncrementalPolicy(model, 3, joint_constraints=False)
    q = np.array([0.3, 0.2, 0.1])
    x_o = np.array([[2.0, 2.0, 2.0]])
    q_held, _, _ = policy.step(0.5, q, q, np.eye(3), x_o, attached=[True])
    np.testing.assert_array_equal(q_held, q)
    q_free, _, _ = policy.step(0.5, q, q, np.eye(3), x_o, attached=[False])
    assert np.linalg.norm(q_free - q) > 1.0


def test_attached_object_is_ignored_among_others():
    c_a, c_b = np.array([0.0, 0.0, 0.05]), np.array([0.1, -0.1, 0.0])
    model = model_of(a=constant_track(c_a, 1e-3), b=constant_track(c_b, 2e-3))
    policy = IncrementalPolicy(model, 3, joint_constraints=False)
    q = np.array([0.3, 0.2, 0.1])
    objects = np.array([[0.5, 0.5, 0.5], [-0.4, 0.2, 0.9]])
    q_next, _, _ = policy.step(
        0.5, q, q, np.eye(3), objects, attached=[True, False]
    )
    delta_b = objects[1] - q - c_b
    np.testing.assert_allclose(q_next, q + gain(2e-3) * delta_b, rtol=1e-12)


# --------------------------------------------------- obstacles


def test_obstacle_pushes_the_point_away():
    model = TaskModel(duration=1.0, relations={})
    policy = IncrementalPolicy(model, 3, joint_constraints=False)
    q = np.array([0.0, 0.0, 1.0])
    obstacle = Obstacle(position=(0.0, 0.0, 0.9), alpha=0.25, beta=1e-3)
    q_next, _, _ = policy.step(
        0.1, q, q, np.eye(3), np.zeros((0, 3)), obstacles=[obstacle]
    )
    # d = 0.1 < alpha: asked to move (alpha - d) = 0.15 away (Eq. 17, 11).
    variance = 1e-3 * np.exp(0.1**2)
    np.testing.assert_allclose(
        q_next, q + gain(variance) * np.array([0.0, 0.0, 0.15]), rtol=1e-12
    )


def test_a_far_obstacle_does_not_hold_the_point():
    """Beyond alpha the obstacle's Gaussian is not added: its mean asks for
    no motion and its variance (about beta) would hold the end effector
    back. The relation moves (the point must follow it), so a hold shows
    as a lag: 2.5 mm at the end here before the fix."""
    track = GaussianTrack(
        [0.0, 1.0],
        np.array([[0.0, 0.0, 0.0], [-0.3, -0.2, 0.0]]),
        np.full((2, 3), 1e-4),
    )
    model = TaskModel(duration=1.0, relations={"cup": track})
    far = Obstacle(position=(0.0, 0.0, 0.5), alpha=0.08, beta=1e-4)
    runs = [
        reproduce(
            model,
            PointKinematics(),
            np.zeros(3),
            {"cup": np.zeros(3)},
            obstacles=obstacles,
            joint_constraints=False,
            duration=1.0,
        )
        for obstacles in ((), (far,))
    ]
    free, with_far = (r.end_effector[-1] for r in runs)
    # cup - x_E follows the mean: the point ends at [0.3, 0.2, 0].
    assert np.linalg.norm(free - [0.3, 0.2, 0.0]) < 1e-4
    np.testing.assert_array_equal(with_far, free)


# --------------------------------------------------------- errors


def test_joint_constraints_without_joint_relation_raise():
    model = model_of(cup=constant_track(np.zeros(3), 1e-3))
    with pytest.raises(ImitationError, match="joint relation"):
        reproduce(
            model,
            PointKinematics(),
            np.zeros(3),
            {"cup": np.zeros(3)},
            joint_constraints=True,
        )


def test_joint_constraints_with_wrong_joint_count_raise():
    joints = GaussianTrack([0.0, 2.0], np.zeros((2, 7)), np.ones((2, 7)))
    model = TaskModel(
        duration=2.0,
        relations={"cup": constant_track(np.zeros(3), 1e-3)},
        joints=joints,
    )
    with pytest.raises(ImitationError, match=r"7 joints.*got 3"):
        reproduce(
            model,
            PointKinematics(),
            np.zeros(3),
            {"cup": np.zeros(3)},
            joint_constraints=True,
        )


def _joint_only_model(mean):
    joints = GaussianTrack(
        [0.0, 2.0], np.stack([mean] * 2), np.full((2, 3), 1e-2)
    )
    return TaskModel(duration=2.0, relations={}, joints=joints)


def test_joint_relation_pulls_towards_the_joint_mean():
    mean = np.array([0.3, -0.2, 0.1])
    policy = IncrementalPolicy(_joint_only_model(mean), 3)
    q = np.zeros(3)
    for _ in range(300):
        q_next, _, _ = policy.step(1.0, q, q, np.eye(3), np.zeros((0, 3)))
        if np.array_equal(q, np.zeros(3)):
            # One step: P (mu - q) / (P + 1 / rest_variance), Eq. 14-15.
            np.testing.assert_allclose(q_next, mean * 100.0 / 101.0, rtol=1e-12)
        q = q_next
    np.testing.assert_allclose(q, mean, atol=1e-9)


def test_reproduce_a_joint_only_model():
    mean = np.array([0.3, -0.2, 0.1])
    rep = reproduce(
        _joint_only_model(mean),
        PointKinematics(),
        np.zeros(3),
        {},
        joint_constraints=True,
    )
    np.testing.assert_allclose(rep.q[1], mean * 100.0 / 101.0, rtol=1e-12)
    np.testing.assert_allclose(rep.q[-1], mean, atol=1e-9)


def test_missing_object_is_named():
    model = model_of(
        cup=constant_track(np.zeros(3), 1e-3),
        target=constant_track(np.zeros(3), 1e-3),
    )
    with pytest.raises(ImitationError, match="target"):
        reproduce(
            model,
            PointKinematics(),
            np.zeros(3),
            {"cup": np.zeros(3), "plate": np.zeros(3)},
            joint_constraints=False,
        )


def test_bad_q0_shape_raises():
    model = model_of(cup=constant_track(np.zeros(3), 1e-3))
    with pytest.raises(ImitationError, match="q0"):
        reproduce(
            model,
            PointKinematics(),
            np.zeros(4),
            {"cup": np.zeros(3)},
            joint_constraints=False,
        )


# --------------------------------------------------- moving objects


def test_moving_object_is_followed():
    c = np.array([0.0, 0.05, 0.1])
    p0, v = np.array([0.2, -0.3, 0.8]), np.array([0.1, 0.15, -0.05])
    model = model_of(cup=constant_track(c, 1e-3))
    rep = reproduce(
        model,
        PointKinematics(),
        np.zeros(3),
        lambda t: {"cup": p0 + v * t},
        joint_constraints=False,
    )
    target = p0 + v * rep.time[:, None] - c
    late = rep.time > 0.3
    # Eq. 11 uses x_i(t): e_{k+1} = (1 - f) e_k - v dt -> e = -v dt / f.
    expected = -v * DT / gain(1e-3)
    error = rep.end_effector[late] - target[late]
    np.testing.assert_allclose(
        error,
        np.broadcast_to(expected, error.shape),
        rtol=1e-6,
        atol=1e-12,
    )


# --------------------------------------- learned from demonstrations


def _relation(t, c0, c1, t_end=1.2):
    phase = np.clip(t / t_end, 0.0, 1.0)
    s = phase * phase * (3.0 - 2.0 * phase)  # smoothstep
    return c0 + (c1 - c0) * s[:, None]


C0 = np.array([0.3, -0.2, -0.25])
C1 = np.array([0.0, 0.0, -0.02])


def _demonstrations(seed=7):
    rng = np.random.default_rng(seed)
    time = np.linspace(0.0, 2.0, 41)
    cups = [
        np.array([0.4, -0.1, 0.77]),
        np.array([0.35, 0.0, 0.77]),
        np.array([0.45, 0.05, 0.77]),
    ]
    demos = []
    for cup in cups:
        relation = _relation(time, C0, C1)
        ee = cup - relation + rng.normal(scale=1e-3, size=(41, 3))
        demos.append(
            Demonstration(
                time=time,
                end_effector=ee,
                objects={"cup": np.tile(cup, (41, 1))},
            )
        )
    return demos


def test_learned_model_generalises_to_a_new_object_position():
    demos = _demonstrations()
    model = learn_task(demos)
    assert model.relation_names == ("cup",)
    np.testing.assert_allclose(model.duration, 2.0)
    np.testing.assert_allclose(model.relations["cup"].mean(2.0), C1, atol=2e-3)
    new_cup = np.array([0.2, 0.3, 0.9])
    rep = reproduce(
        model,
        PointKinematics(),
        new_cup - C0,
        {"cup": new_cup},
        joint_constraints=False,
    )
    # Closed form: the end effector ends where the relation says.
    np.testing.assert_allclose(rep.end_effector[-1], new_cup - C1, atol=3e-3)
    # The whole reproduced relation follows the demonstrated one.
    np.testing.assert_allclose(
        new_cup - rep.end_effector, _relation(rep.time, C0, C1), atol=0.04
    )
    # It is not a replay: every demonstration's path is far away.
    for demo in demos:
        ee = np.stack(
            [
                np.interp(rep.time, demo.time, demo.end_effector[:, k])
                for k in range(3)
            ],
            axis=1,
        )
        gap = np.linalg.norm(rep.end_effector - ee, axis=1)
        assert gap.min() > 0.2, gap.min()


# ------------------------------------------------------- known bugs


def test_policy_targets_tracks_on_different_grids():
    relation = constant_track(np.array([0.1, 0.0, 0.0]), 1e-3, 4.0)
    gripper = GaussianTrack(
        [0.0, 1.0, 1.2, 4.0], [0.0, 0.0, 1.0, 1.0], [1e-2] * 4
    )
    joints = GaussianTrack(
        [0.0, 4.0], np.zeros((2, 3)) + [[0.0], [4.0]], np.ones((2, 3))
    )
    model = TaskModel(
        duration=4.0,
        relations={"cup": relation},
        joints=joints,
        gripper=gripper,
    )
    policy = IncrementalPolicy(model, 3)
    for t in [0.5, 1.05, 1.1, 1.2, 3.0]:
        target = policy.targets(t)
        np.testing.assert_allclose(
            target["gripper"], gripper.mean(t)[0], atol=1e-12
        )
        np.testing.assert_allclose(
            target["joint_mean"], joints.mean(t), atol=1e-12
        )
