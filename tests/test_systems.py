"""Each LeafSystem in isolation: fixed inputs, evaluated outputs and
discrete updates, against closed forms or independent computations."""

from pathlib import Path

import numpy as np
import pytest
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.multibody.plant import (
    AddMultibodyPlant,
    AddMultibodyPlantSceneGraph,
    MultibodyPlant,
)
from pydrake.multibody.tree import BodyIndex, RevoluteJoint, SpatialInertia
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from drake_imitation.core.relations import GaussianTrack, TaskModel
from drake_imitation.core.reproduction import IncrementalPolicy
from drake_imitation.station.models import make_arm_kinematics, make_parser
from drake_imitation.station.scenario import ArmConfig, GraspConfig
from drake_imitation.systems.body_positions import add_object_positions
from drake_imitation.systems.grasp import GraspLatch
from drake_imitation.systems.person import SimulatedDemonstrator
from drake_imitation.systems.plant_kinematics import PlantKinematics
from drake_imitation.systems.recorder import DemonstrationRecorder
from drake_imitation.systems.relation_controller import RelationController

pytestmark = pytest.mark.drake  # needs pydrake (see conftest.py)

MODELS_DIR = Path(__file__).resolve().parent.parent / "models"
HUMAN_ARM = str(MODELS_DIR / "human_arm.sdf")
Q0 = np.array([0.2, 0.15, 0.0, 1.9, 0.0, 0.0, 0.0])
GRAVITY = np.array([0.0, 0.0, -9.81])


def arm_kinematics():
    return make_arm_kinematics(
        ArmConfig(file=HUMAN_ARM, base_position=[0.0, 0.0, 1.12]),
        "imitator",
    )


@pytest.fixture(scope="module")
def kinematics():
    return arm_kinematics()


def apply_periodic_update(system, context):
    values = system.EvalUniquePeriodicDiscreteUpdate(context)
    context.get_mutable_discrete_state().SetFrom(values)


# ------------------------------------------------------ PlantKinematics


def test_plant_jacobian_matches_finite_differences(kinematics):
    rng = np.random.default_rng(0)
    lower = kinematics.position_lower_limits
    upper = kinematics.position_upper_limits
    for _ in range(3):
        q = rng.uniform(lower + 0.1, upper - 0.1)
        J = kinematics.jacobian(q)
        assert J.shape == (3, 7)
        h = 1e-6
        numeric = np.empty((3, 7))
        for k in range(7):
            e = np.zeros(7)
            e[k] = h
            numeric[:, k] = (
                kinematics.position(q + e) - kinematics.position(q - e)
            ) / (2 * h)
        np.testing.assert_allclose(J, numeric, rtol=0, atol=1e-6)


def test_plant_kinematics_limits_and_base(kinematics):
    assert kinematics.num_positions == 7
    np.testing.assert_allclose(kinematics.velocity_limits, np.full(7, 3.0))
    np.testing.assert_allclose(
        kinematics.position_lower_limits,
        [-1.0, -0.5, -1.5, 0.0, -1.5, -1.2, -0.5],
    )
    np.testing.assert_allclose(
        kinematics.position_upper_limits, [3.0, 2.5, 1.5, 2.6, 1.5, 1.2, 0.6]
    )
    # All joints zero: the arm hangs straight down from the shoulder at
    # 1.12 m (its Jacobian has no vertical row then).
    J = kinematics.jacobian(np.zeros(7))
    np.testing.assert_allclose(J[2], np.zeros(7), atol=1e-12)
    p = kinematics.position(np.zeros(7))
    np.testing.assert_allclose(p[:2], [0.0, 0.0], atol=1e-12)
    assert p[2] < 1.12 - 0.5


def body_point_in_world(kinematics, q, body, p_B):
    plant = kinematics.plant
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, q)
    return plant.CalcPointsPositions(
        context,
        plant.GetBodyByName(body).body_frame(),
        np.asarray(p_B, float),
        plant.world_frame(),
    ).ravel()


@pytest.mark.parametrize("arm", ["human_arm.sdf", "schunk_arm.sdf"])
def test_distance_gradients_are_point_jacobians_along_normals(arm):
    # One spatial Jacobian of the end effector gives every body's points:
    # equal to Drake's Jacobian of each point and to finite differences of
    # n . p_W(q), zero for a body no joint moves.
    kinematics = make_arm_kinematics(
        ArmConfig(file=str(MODELS_DIR / arm)), "imitator"
    )
    plant = kinematics.plant
    rng = np.random.default_rng(1)
    m = kinematics.num_positions
    bodies = [
        plant.get_body(BodyIndex(i)).name()
        for i in range(1, plant.num_bodies())
    ]
    q = rng.uniform(
        kinematics.position_lower_limits + 0.1,
        kinematics.position_upper_limits - 0.1,
    )
    in_body = rng.normal(scale=0.05, size=(len(bodies), 3))
    normals = rng.normal(size=(len(bodies), 3))
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    points = np.array(
        [
            body_point_in_world(kinematics, q, b, p)
            for b, p in zip(bodies, in_body, strict=True)
        ]
    )
    _, J = kinematics.position_and_jacobian(q)
    np.testing.assert_array_equal(J, kinematics.jacobian(q))
    gradients = kinematics.distance_gradients(q, bodies, points, normals)
    # The same at q whatever was computed before, at another q or none.
    kinematics.position_and_jacobian(np.zeros(m))
    np.testing.assert_array_equal(
        kinematics.distance_gradients(q, bodies, points, normals), gradients
    )
    assert gradients.shape == (len(bodies), m)
    h = 1e-6
    for i, (body, p_B, n) in enumerate(
        zip(bodies, in_body, normals, strict=True)
    ):
        np.testing.assert_allclose(
            gradients[i],
            n @ kinematics.point_jacobian(body, p_B),
            rtol=0,
            atol=1e-12,
        )
        numeric = [
            (
                n @ body_point_in_world(kinematics, q + h * e, body, p_B)
                - n @ body_point_in_world(kinematics, q - h * e, body, p_B)
            )
            / (2 * h)
            for e in np.eye(m)
        ]
        np.testing.assert_allclose(gradients[i], numeric, rtol=0, atol=1e-8)
    assert np.all(gradients[bodies.index("base")] == 0.0)
    assert np.abs(gradients).max() > 0.01


def test_distance_gradients_need_a_known_body(kinematics):
    with pytest.raises(ValueError, match="'elbow' is not a body"):
        kinematics.distance_gradients(Q0, ["elbow"], [[0, 0, 1]], [[1, 0, 0]])
    # A point or normal per body, or the compiled loop would read past them.
    with pytest.raises(ValueError, match=r"shape \(2, 3\)"):
        kinematics.distance_gradients(
            Q0, ["hand", "forearm"], [[0, 0, 1]], [[1, 0, 0], [0, 1, 0]]
        )


def test_distance_gradients_refuse_a_branch_off_the_chain():
    # Two links on one base, the end effector on the first: the second
    # moves by a joint the end effector does not feel.
    plant = MultibodyPlant(0.0)
    base = plant.AddRigidBody(
        "base", SpatialInertia.SolidSphereWithMass(1.0, 0.1)
    )
    plant.WeldFrames(plant.world_frame(), base.body_frame())
    for name in ("link", "branch"):
        body = plant.AddRigidBody(
            name, SpatialInertia.SolidSphereWithMass(1.0, 0.1)
        )
        plant.AddJoint(
            RevoluteJoint(
                f"{name}_joint",
                base.body_frame(),
                body.body_frame(),
                [0.0, 0.0, 1.0],
            )
        )
    plant.Finalize()
    kinematics = PlantKinematics(plant, plant.GetFrameByName("link"))
    assert kinematics.distance_gradients(
        np.zeros(2), ["link"], [[0.1, 0.0, 0.0]], [[0.0, 1.0, 0.0]]
    ).shape == (1, 2)
    with pytest.raises(ValueError, match="'branch'.*serial chain"):
        kinematics.distance_gradients(
            np.zeros(2), ["branch"], [[0.1, 0.0, 0.0]], [[0.0, 1.0, 0.0]]
        )


# ---------------------------------------------------- RelationController

PERIOD = 0.01
CUP_MEAN = np.array([0.0, 0.0, -0.02])


def controller_model(mean=CUP_MEAN):
    times = [0.0, 1.0, 2.0, 3.0]
    relation = GaussianTrack(
        times, np.tile(mean, (4, 1)), np.full((4, 3), 1e-3)
    )
    # The mean gripper command passes 0.5 at t = 1.5 s.
    gripper = GaussianTrack(times, [0.0, 0.0, 1.0, 1.0], [1e-2] * 4)
    return TaskModel(duration=3.0, relations={"cup": relation}, gripper=gripper)


def controller_policy(kin, model):
    return IncrementalPolicy(
        model,
        7,
        joint_constraints=False,
        position_lower_limits=kin.position_lower_limits,
        position_upper_limits=kin.position_upper_limits,
        velocity_limits=kin.velocity_limits,
    )


def make_controller(kin, model=None):
    model = controller_model() if model is None else model
    controller = RelationController(
        controller_policy(kin, model), kin, update_rate=1.0 / PERIOD
    )
    return controller, controller.CreateDefaultContext()


def fix_controller_inputs(controller, context, q, cup, held=0.0, clearances=()):
    controller.GetInputPort("arm_positions").FixValue(context, q)
    controller.GetInputPort("object_positions").FixValue(context, cup)
    controller.GetInputPort("held_objects").FixValue(context, [held])
    controller.GetInputPort("obstacle_constraints").FixValue(
        context, AbstractValue.Make(list(clearances))
    )


def test_controller_initialises_to_measured_positions(kinematics):
    controller, context = make_controller(kinematics)
    fix_controller_inputs(controller, context, Q0, [0.4, -0.1, 0.8])
    Simulator(controller, context).Initialize()
    desired = controller.GetOutputPort("desired_state").Eval(context)
    np.testing.assert_array_equal(desired, np.concatenate([Q0, np.zeros(7)]))
    assert controller.GetOutputPort("gripper_command").Eval(context)[0] == 0


@pytest.mark.parametrize("held", [0.0, 1.0])
def test_controller_update_is_one_policy_step(kinematics, held):
    controller, context = make_controller(kinematics)
    cup = np.array([0.4, -0.1, 0.8])
    fix_controller_inputs(controller, context, Q0, cup, held)
    Simulator(controller, context).Initialize()
    t = 0.7
    context.SetTime(t)
    apply_periodic_update(controller, context)
    desired = controller.GetOutputPort("desired_state").Eval(context)

    # The same step computed outside the system.
    kin = arm_kinematics()
    policy = controller_policy(kin, controller_model())
    q_next, _, grip = policy.step(
        t + PERIOD,
        Q0,
        kin.position(Q0),
        kin.jacobian(Q0),
        [cup],
        dt=PERIOD,
        attached=[held > 0.5],
    )
    np.testing.assert_allclose(desired[:7], q_next, rtol=0, atol=1e-12)
    np.testing.assert_allclose(
        desired[7:], (q_next - Q0) / PERIOD, rtol=0, atol=1e-9
    )
    if held:
        np.testing.assert_allclose(desired[:7], Q0, atol=1e-12)
    else:
        assert np.linalg.norm(q_next - Q0) > 1e-3
    assert grip < 0.5
    np.testing.assert_array_equal(
        controller.GetOutputPort("gripper_command").Eval(context), [0.0]
    )


def test_controller_velocity_uses_previous_desired(kinematics):
    controller, context = make_controller(kinematics)
    cup = np.array([0.4, -0.1, 0.8])
    fix_controller_inputs(controller, context, Q0, cup)
    q_prev = Q0 + 0.01
    # The desired state [q_hat, velocity] is the first discrete state.
    context.SetDiscreteState(0, np.concatenate([q_prev, np.zeros(7)]))
    context.SetTime(0.2)
    apply_periodic_update(controller, context)
    desired = controller.GetOutputPort("desired_state").Eval(context)
    np.testing.assert_allclose(
        desired[7:], (desired[:7] - q_prev) / PERIOD, rtol=1e-12, atol=1e-9
    )


@pytest.mark.parametrize(
    ("t", "closed"),
    [
        (0.0, 0.0),
        (1.0, 0.0),
        (1.485, 0.0),
        (1.495, 1.0),
        (1.6, 1.0),
        (2.9, 1.0),
    ],
)
def test_controller_gripper_closes_where_mean_passes_half(
    kinematics, t, closed
):
    # The update at t targets t + period: the mean is 0.5 at t + 0.01 = 1.5.
    controller, context = make_controller(kinematics)
    fix_controller_inputs(controller, context, Q0, [0.4, -0.1, 0.8])
    Simulator(controller, context).Initialize()
    context.SetTime(t)
    apply_periodic_update(controller, context)
    command = controller.GetOutputPort("gripper_command").Eval(context)
    np.testing.assert_array_equal(command, [closed])


@pytest.mark.parametrize("where", ["at_end_effector", "far", "singular"])
def test_controller_outputs_stay_finite_and_within_limits(kinematics, where):
    mean = np.zeros(3) if where == "at_end_effector" else CUP_MEAN
    controller, context = make_controller(kinematics, controller_model(mean))
    q = np.zeros(7) if where == "singular" else Q0.copy()
    cup = {
        "at_end_effector": kinematics.position(q),
        "far": np.array([100.0, 0.0, 0.0]),
        "singular": kinematics.position(q) + [0.0, 0.0, -0.2],
    }[where]
    lower = kinematics.position_lower_limits
    upper = kinematics.position_upper_limits
    fix_controller_inputs(controller, context, q, cup)
    Simulator(controller, context).Initialize()
    for k in range(30):
        context.SetTime(k * PERIOD)
        controller.GetInputPort("arm_positions").FixValue(context, q)
        apply_periodic_update(controller, context)
        desired = controller.GetOutputPort("desired_state").Eval(context)
        assert np.all(np.isfinite(desired)), (k, desired)
        q_next = desired[:7]
        assert np.all(q_next >= lower) and np.all(q_next <= upper)
        # Velocity limit 3 rad/s.
        assert np.all(np.abs(desired[7:]) <= 3.0 + 1e-9)
        q = q_next
    if where == "at_end_effector":
        # Nothing to do: the arm stays.
        np.testing.assert_allclose(q, Q0, atol=1e-12)


# ----------------------------------------------------------- GraspLatch

HAND, CUP, PLATE, PAD = BodyIndex(1), BodyIndex(2), BodyIndex(3), BodyIndex(4)
X_HT = RigidTransform(RollPitchYaw(np.pi, 0.0, 0.0), [0.0, 0.0, -0.08])
X_WH = RigidTransform(RollPitchYaw(0.3, -0.2, 0.5), [0.3, 0.0, 1.0])
# Tool point by hand: p_WT = R_WH p_HT + p_WH.
TOOL = X_WH.rotation().matrix() @ np.array([0.0, 0.0, -0.08]) + [0.3, 0.0, 1.0]
FAR = np.array([2.0, 2.0, 0.0])
CUP_TILT = RotationMatrix(RollPitchYaw(0.1, 0.4, -0.7))


def make_latch():
    latch = GraspLatch(
        HAND,
        X_HT,
        [(CUP, True), (PLATE, True), (PAD, False)],
        GraspConfig(),
    )
    return latch, latch.CreateDefaultContext()


def set_world(
    latch,
    context,
    cup=FAR,
    plate=FAR + 1,
    pad=FAR + 2,
    command=0.0,
    hand=X_WH,
    cup_rotation=CUP_TILT,
):
    poses = [
        RigidTransform(),
        hand,
        RigidTransform(cup_rotation, np.asarray(cup, float)),
        RigidTransform(np.asarray(plate, float)),
        RigidTransform(np.asarray(pad, float)),
    ]
    latch.GetInputPort("body_poses").FixValue(
        context, AbstractValue.Make(poses)
    )
    latch.GetInputPort("gripper_command").FixValue(context, [command])


def held(latch, context):
    return latch.GetOutputPort("held_objects").Eval(context)


def offset(distance, direction=(1.0, 2.0, -0.5)):
    u = np.asarray(direction) / np.linalg.norm(direction)
    return TOOL + distance * u


def assert_same_pose(a, b, atol=1e-12):
    np.testing.assert_allclose(
        a.GetAsMatrix4(), b.GetAsMatrix4(), rtol=0, atol=atol
    )


def test_tool_point_by_hand_matches_rigid_transform():
    np.testing.assert_allclose((X_WH @ X_HT).translation(), TOOL, atol=1e-15)


def test_latch_starts_open():
    latch, context = make_latch()
    set_world(latch, context, cup=TOOL)
    np.testing.assert_array_equal(held(latch, context), [0, 0, 0])
    assert latch.held(context) == -1
    assert latch.grasps(context) == 0 and latch.drops(context) == 0
    # Only the grasp rule's ports: no force output any more.
    assert [
        latch.get_output_port(i).get_name()
        for i in range(latch.num_output_ports())
    ] == ["held_objects"]


def test_latch_set_held_starts_mid_carry_in_the_present_pose():
    latch, context = make_latch()
    set_world(latch, context, plate=offset(0.2))
    latch.set_held(context, 1)
    np.testing.assert_array_equal(held(latch, context), [0, 1, 0])
    assert latch.grasps(context) == 0
    assert_same_pose(
        latch.grip_pose(context),
        X_WH.inverse() @ RigidTransform(offset(0.2)),
    )
    latch.set_held(context, -1)
    np.testing.assert_array_equal(held(latch, context), [0, 0, 0])
    with pytest.raises(IndexError, match="object 3 of 3"):
        latch.set_held(context, 3)


def test_closing_within_reach_grasps_in_the_measured_pose():
    latch, context = make_latch()
    set_world(latch, context, cup=offset(0.025), command=0.0)
    apply_periodic_update(latch, context)
    np.testing.assert_array_equal(held(latch, context), [0, 0, 0])
    set_world(latch, context, cup=offset(0.025), command=1.0)
    apply_periodic_update(latch, context)
    np.testing.assert_array_equal(held(latch, context), [1, 0, 0])
    assert latch.grasps(context) == 1
    # The grip holds the cup where it was, turned as it was, in the hand.
    X_WC = RigidTransform(CUP_TILT, offset(0.025))
    assert_same_pose(latch.grip_pose(context), X_WH.inverse() @ X_WC)


def test_closing_beyond_reach_does_not_grasp():
    latch, context = make_latch()
    set_world(latch, context, cup=offset(0.035), command=1.0)
    apply_periodic_update(latch, context)
    np.testing.assert_array_equal(held(latch, context), [0, 0, 0])
    assert latch.grasps(context) == 0


def test_closest_graspable_object_is_grasped():
    latch, context = make_latch()
    set_world(
        latch,
        context,
        cup=offset(0.02),
        plate=offset(0.01, (0, 1, 0)),
        pad=TOOL,
        command=1.0,
    )
    apply_periodic_update(latch, context)
    # The pad (welded, not graspable) is closest; the plate is next.
    np.testing.assert_array_equal(held(latch, context), [0, 1, 0])


def test_grasp_needs_the_command_to_close():
    latch, context = make_latch()
    set_world(latch, context, cup=offset(0.2), command=1.0)
    apply_periodic_update(latch, context)
    set_world(latch, context, cup=offset(0.01), command=1.0)
    for _ in range(3):
        apply_periodic_update(latch, context)
    np.testing.assert_array_equal(held(latch, context), [0, 0, 0])
    assert latch.grasps(context) == 0
    # Open, then close again: now it grasps.
    set_world(latch, context, cup=offset(0.01), command=0.0)
    apply_periodic_update(latch, context)
    set_world(latch, context, cup=offset(0.01), command=1.0)
    apply_periodic_update(latch, context)
    np.testing.assert_array_equal(held(latch, context), [1, 0, 0])
    assert latch.grasps(context) == 1


def grasped_latch(cup=TOOL):
    latch, context = make_latch()
    set_world(latch, context, cup=cup, command=1.0)
    apply_periodic_update(latch, context)
    np.testing.assert_array_equal(held(latch, context), [1, 0, 0])
    return latch, context


def test_opening_releases():
    latch, context = grasped_latch()
    set_world(latch, context, cup=TOOL, command=0.0)
    apply_periodic_update(latch, context)
    np.testing.assert_array_equal(held(latch, context), [0, 0, 0])
    assert latch.grasps(context) == 1 and latch.drops(context) == 0


def test_an_object_moving_with_the_hand_stays_held_wherever_the_hand_goes():
    latch, context = grasped_latch(cup=offset(0.028))
    X_HC = X_WH.inverse() @ RigidTransform(CUP_TILT, offset(0.028))
    # The hand lifts 0.4 m and turns 90 deg; the cup turns with it.
    hand = RigidTransform([0.1, 0.2, 0.4]) @ X_WH
    hand = RigidTransform(
        RotationMatrix.MakeXRotation(np.pi / 2) @ hand.rotation(),
        hand.translation(),
    )
    X_WC = hand @ X_HC
    for _ in range(3):
        set_world(
            latch,
            context,
            cup=X_WC.translation(),
            cup_rotation=X_WC.rotation(),
            hand=hand,
            command=1.0,
        )
        apply_periodic_update(latch, context)
    np.testing.assert_array_equal(held(latch, context), [1, 0, 0])
    assert latch.drops(context) == 0


def test_pushed_beyond_break_distance_from_the_grip_is_a_drop():
    latch, context = grasped_latch(cup=offset(0.02))
    p_WG = offset(0.02)  # where the grip holds the cup (the hand is still)
    # 0.05 from the grip (0.07 from the tool point): still held.
    set_world(latch, context, cup=p_WG + [0.0, 0.05, 0.0], command=1.0)
    apply_periodic_update(latch, context)
    np.testing.assert_array_equal(held(latch, context), [1, 0, 0])
    # 0.065 from the grip (break_distance 0.06): dropped.
    set_world(latch, context, cup=p_WG + [0.0, 0.0, -0.065], command=1.0)
    apply_periodic_update(latch, context)
    np.testing.assert_array_equal(held(latch, context), [0, 0, 0])
    assert latch.drops(context) == 1 and latch.grasps(context) == 1


def test_a_latch_without_welds_cannot_apply():
    latch, context = grasped_latch()
    with pytest.raises(RuntimeError, match="without welds"):
        latch.apply(context)


# A hand on a vertical slider and a revolute joint about x, position
# controlled, above a free box resting on a table (a body welded to the
# world: geometry on the world body itself and a locked joint crash SAP).
BOX_SIZE, BOX_MASS, TABLE_TOP = 0.05, 0.2, 0.5
X_HAND_TOOL = RigidTransform([0.0, 0.0, -0.01])


def hand_and_box():
    from pydrake.geometry import Box
    from pydrake.multibody.plant import CoulombFriction, MultibodyPlantConfig
    from pydrake.multibody.tree import PdControllerGains, PrismaticJoint

    from drake_imitation.systems.grasp import add_grasp_welds

    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlant(
        MultibodyPlantConfig(
            time_step=0.001, discrete_contact_approximation="sap"
        ),
        builder,
    )
    friction = CoulombFriction(0.5, 0.5)
    table = plant.AddRigidBody(
        "table", SpatialInertia.SolidBoxWithMass(10.0, 0.6, 0.6, 0.1)
    )
    plant.WeldFrames(
        plant.world_frame(),
        table.body_frame(),
        RigidTransform([0.0, 0.0, TABLE_TOP - 0.05]),
    )
    plant.RegisterCollisionGeometry(
        table, RigidTransform(), Box(0.6, 0.6, 0.1), "table", friction
    )
    box = plant.AddRigidBody(
        "box",
        SpatialInertia.SolidBoxWithMass(BOX_MASS, BOX_SIZE, BOX_SIZE, BOX_SIZE),
    )
    plant.RegisterCollisionGeometry(
        box, RigidTransform(), Box(*[BOX_SIZE] * 3), "box", friction
    )
    arm = plant.AddModelInstance("hand")
    slider = plant.AddRigidBody(
        "slider", arm, SpatialInertia.SolidBoxWithMass(1.0, 0.05, 0.05, 0.05)
    )
    hand = plant.AddRigidBody(
        "hand", arm, SpatialInertia.SolidBoxWithMass(1.0, 0.05, 0.05, 0.05)
    )
    lift = plant.AddJoint(
        PrismaticJoint(
            "lift", plant.world_frame(), slider.body_frame(), [0, 0, 1]
        )
    )
    turn = plant.AddJoint(
        RevoluteJoint("turn", slider.body_frame(), hand.body_frame(), [1, 0, 0])
    )
    for joint in (lift, turn):
        actuator = plant.AddJointActuator(joint.name(), joint)
        # (With p=2e4, d=400 SAP 1.51 fails to converge once the hand rests
        # exactly on its target, with or without the grasp's proxies.)
        actuator.set_controller_gains(PdControllerGains(p=5e3, d=200.0))
    plant.set_gravity_enabled(arm, False)
    welds = add_grasp_welds(plant, hand, [(box, True)])
    plant.Finalize()
    box_center = TABLE_TOP + BOX_SIZE / 2
    plant.SetDefaultFloatingBaseBodyPose(
        box, RigidTransform([0.0, 0.0, box_center])
    )
    # The tool point 5 mm above the box's origin: within reach.
    lift.set_default_translation(box_center + 0.015)
    latch = builder.AddSystem(
        GraspLatch(
            hand.index(),
            X_HAND_TOOL,
            [(box.index(), True)],
            GraspConfig(),
            welds=welds,
        )
    )
    builder.Connect(
        plant.get_body_poses_output_port(), latch.GetInputPort("body_poses")
    )
    builder.ExportInput(latch.GetInputPort("gripper_command"), "command")
    builder.ExportInput(plant.get_desired_state_input_port(arm), "desired")
    diagram = builder.Build()
    return diagram, plant, latch, hand, box, welds, box_center + 0.015


def test_a_welded_grasp_lifts_and_turns_the_box_with_the_hand():
    from drake_imitation.systems.grasp import advance_with_grip

    diagram, plant, latch, hand, box, welds, z0 = hand_and_box()
    context = diagram.CreateDefaultContext()
    plant_context = plant.GetMyContextFromRoot(context)
    command = diagram.GetInputPort("command")
    desired = diagram.GetInputPort("desired")
    simulator = Simulator(diagram, context)

    def drive(t, z, angle, dz=0.0, dangle=0.0, gripper=1.0):
        command.FixValue(context, [gripper])
        desired.FixValue(context, [z, angle, dz, dangle])
        advance_with_grip(simulator, latch, t)

    def X_HB():
        return plant.EvalBodyPoseInWorld(plant_context, hand).InvertAndCompose(
            plant.EvalBodyPoseInWorld(plant_context, box)
        )

    drive(0.1, z0, 0.0, gripper=0.0)
    (weld,) = [w for w in welds.welds if w is not None]
    assert not plant.GetConstraintActiveStatus(plant_context, weld)
    assert latch.held(latch.GetMyContextFromRoot(context)) == -1
    drive(0.2, z0, 0.0)  # closes: grasped, welded
    assert latch.held(latch.GetMyContextFromRoot(context)) == 0
    assert plant.GetConstraintActiveStatus(plant_context, weld)
    X_HB0 = X_HB()
    # Lift 0.3 m while turning the hand 60 deg about x, in 1 s (a cosine
    # ramp), then hold still for 0.2 s.
    duration, lift, turn = 1.0, 0.3, np.radians(60.0)
    worst_mm, worst_deg = 0.0, 0.0
    for t in np.arange(0.21, 1.41, 0.01):
        s = min(max((t - 0.2) / duration, 0.0), 1.0)
        ramp = 0.5 - 0.5 * np.cos(np.pi * s)
        rate = 0.5 * np.pi * np.sin(np.pi * s) / duration if s < 1 else 0.0
        drive(t, z0 + lift * ramp, turn * ramp, lift * rate, turn * rate)
        error = X_HB0.InvertAndCompose(X_HB())
        worst_mm = max(worst_mm, 1e3 * np.linalg.norm(error.translation()))
        worst_deg = max(
            worst_deg, np.degrees(error.rotation().ToAngleAxis().angle())
        )
    assert worst_mm < 0.1 and worst_deg < 0.1, (worst_mm, worst_deg)
    X_WB = plant.EvalBodyPoseInWorld(plant_context, box)
    assert X_WB.translation()[2] - (TABLE_TOP + BOX_SIZE / 2) > 0.29
    # It turned with the hand: its z axis is 60 deg from the world's.
    tilt = np.degrees(np.arccos(X_WB.rotation().matrix()[2, 2]))
    assert tilt == pytest.approx(60.0, abs=0.5)
    # Opening releases it (the weld off) and it falls onto the table.
    drive(1.5, z0 + lift, turn, gripper=0.0)
    assert latch.held(latch.GetMyContextFromRoot(context)) == -1
    assert not plant.GetConstraintActiveStatus(plant_context, weld)
    drive(2.0, z0 + lift, turn, gripper=0.0)
    z = plant.EvalBodyPoseInWorld(plant_context, box).translation()[2]
    assert z < TABLE_TOP + BOX_SIZE  # back on the table, 0.3 m below
    latch_context = latch.GetMyContextFromRoot(context)
    assert latch.grasps(latch_context) == 1 and latch.drops(latch_context) == 0


# ------------------------------------------------------ object positions


def test_object_positions_stack_free_and_welded_bodies():
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlantSceneGraph(builder, time_step=0.001)
    parser = make_parser(plant)
    (cup_instance,) = parser.AddModels(str(MODELS_DIR / "cup.sdf"))
    (pad_instance,) = parser.AddModels(str(MODELS_DIR / "target_pad.sdf"))
    cup = plant.GetBodyByName("cup", cup_instance)
    pad = plant.GetBodyByName("target_pad", pad_instance)
    pad_position = np.array([0.3, 0.2, 0.72])
    plant.WeldFrames(
        plant.world_frame(), pad.body_frame(), RigidTransform(pad_position)
    )
    plant.Finalize()
    # Output order is the order given, welded body first here.
    port = add_object_positions(
        builder, plant, [pad, cup], [pad_position, None]
    )
    builder.ExportOutput(port, "positions")
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    plant_context = plant.GetMyMutableContextFromRoot(context)
    X_WC = RigidTransform(RollPitchYaw(0.4, -0.3, 1.2), [0.41, -0.13, 0.9])
    plant.SetFreeBodyPose(plant_context, cup, X_WC)
    positions = diagram.GetOutputPort("positions").Eval(context)
    np.testing.assert_allclose(
        positions,
        np.concatenate([pad_position, X_WC.translation()]),
        rtol=0,
        atol=1e-12,
    )
    # The same as the plant's own body poses.
    poses = plant.get_body_poses_output_port().Eval(plant_context)
    np.testing.assert_allclose(
        positions[3:], poses[int(cup.index())].translation(), atol=1e-12
    )
    np.testing.assert_allclose(
        positions[:3], poses[int(pad.index())].translation(), atol=1e-12
    )


# -------------------------------------------------- SimulatedDemonstrator

DEMO_TIME = np.array([0.0, 1.0, 2.5, 4.0])
DEMO_GRIPPER = np.array([0.0, 1.0, 1.0, 0.0])


def demo_joints():
    return np.random.default_rng(5).uniform(-1.0, 1.0, size=(4, 7))


def demonstrator_outputs(system, context, t):
    context.SetTime(t)
    return (
        system.GetOutputPort("desired_state").Eval(context),
        system.GetOutputPort("gripper_command").Eval(context)[0],
    )


def test_demonstrator_passes_through_the_samples():
    joints = demo_joints()
    system = SimulatedDemonstrator(DEMO_TIME, joints, DEMO_GRIPPER)
    context = system.CreateDefaultContext()
    for t, q in zip(DEMO_TIME, joints, strict=True):
        state, _ = demonstrator_outputs(system, context, t)
        assert state.shape == (14,)
        np.testing.assert_allclose(state[:7], q, rtol=0, atol=1e-12)
    for t in (DEMO_TIME[0], DEMO_TIME[-1]):
        state, _ = demonstrator_outputs(system, context, t)
        np.testing.assert_allclose(state[7:], np.zeros(7), atol=1e-12)


def test_demonstrator_velocity_is_the_derivative():
    joints = demo_joints()
    system = SimulatedDemonstrator(DEMO_TIME, joints, DEMO_GRIPPER)
    context = system.CreateDefaultContext()
    h = 1e-6
    for t in (0.5, 1.7, 3.2):
        state, _ = demonstrator_outputs(system, context, t)
        plus, _ = demonstrator_outputs(system, context, t + h)
        minus, _ = demonstrator_outputs(system, context, t - h)
        np.testing.assert_allclose(
            state[7:], (plus[:7] - minus[:7]) / (2 * h), atol=1e-5
        )


def test_demonstrator_gripper_is_piecewise_constant():
    system = SimulatedDemonstrator(DEMO_TIME, demo_joints(), DEMO_GRIPPER)
    context = system.CreateDefaultContext()
    for t, expected in [
        (0.0, 0.0),
        (0.5, 0.0),
        (0.999, 0.0),
        (1.0, 1.0),
        (2.0, 1.0),
        (2.5, 1.0),
        (3.9, 1.0),
    ]:
        _, grip = demonstrator_outputs(system, context, t)
        assert grip == expected, (t, grip)


def test_demonstrator_gripper_at_last_sample_is_last_value():
    system = SimulatedDemonstrator(DEMO_TIME, demo_joints(), DEMO_GRIPPER)
    context = system.CreateDefaultContext()
    for t, expected in zip(DEMO_TIME, DEMO_GRIPPER, strict=True):
        _, grip = demonstrator_outputs(system, context, t)
        assert grip == expected, (t, grip)


# -------------------------------------------------- DemonstrationRecorder


def test_recorder_samples_at_its_rate(kinematics):
    recorder = DemonstrationRecorder(kinematics, ["cup", "target"], 5.0)
    context = recorder.CreateDefaultContext()
    objects = np.array([0.4, -0.1, 0.77, 0.3, 0.2, 0.72])
    recorder.GetInputPort("arm_positions").FixValue(context, Q0)
    recorder.GetInputPort("object_positions").FixValue(context, objects)
    recorder.GetInputPort("gripper_command").FixValue(context, [0.7])
    Simulator(recorder, context).AdvanceTo(1.0)
    demo = recorder.demonstration(context)
    np.testing.assert_allclose(
        demo.time, [0.0, 0.2, 0.4, 0.6, 0.8, 1.0], atol=1e-12
    )
    expected_ee = arm_kinematics().position(Q0)
    np.testing.assert_allclose(
        demo.end_effector, np.tile(expected_ee, (6, 1)), atol=1e-12
    )
    np.testing.assert_array_equal(demo.joints, np.tile(Q0, (6, 1)))
    np.testing.assert_array_equal(
        demo.objects["cup"], np.tile(objects[:3], (6, 1))
    )
    np.testing.assert_array_equal(
        demo.objects["target"], np.tile(objects[3:], (6, 1))
    )
    np.testing.assert_array_equal(demo.gripper, np.full(6, 0.7))


def test_recorder_clips_the_gripper_command(kinematics):
    recorder = DemonstrationRecorder(kinematics, ["cup"], 10.0)
    context = recorder.CreateDefaultContext()
    recorder.GetInputPort("arm_positions").FixValue(context, Q0)
    recorder.GetInputPort("object_positions").FixValue(context, [0, 0, 1.0])
    recorder.GetInputPort("gripper_command").FixValue(context, [1.3])
    Simulator(recorder, context).AdvanceTo(0.35)
    demo = recorder.demonstration(context)
    assert demo.num_samples == 4
    np.testing.assert_array_equal(demo.gripper, np.ones(4))


# ---------------------------------------------------- FramePoseRecorder


def test_frame_pose_recorder_samples_frames_and_what_is_held():
    from drake_imitation.systems.recorder import FramePoseRecorder

    X_BF = RigidTransform(RollPitchYaw(0.0, 0.0, 0.5), [0.0, 0.0, 0.1])
    recorder = FramePoseRecorder(
        [("tool", HAND, X_BF), ("cup", CUP, RigidTransform())], 3, rate=10.0
    )
    context = recorder.CreateDefaultContext()
    t, poses, held_flags = recorder.samples(context)
    assert t.shape == (0,) and poses["tool"].shape == (0, 4, 4)
    assert held_flags.shape == (0, 3)
    X_WC = RigidTransform(CUP_TILT, [0.1, 0.2, 0.3])
    body_poses = [RigidTransform(), X_WH, X_WC, RigidTransform()]
    recorder.GetInputPort("body_poses").FixValue(
        context, AbstractValue.Make(body_poses)
    )
    recorder.GetInputPort("held_objects").FixValue(context, [1.0, 0.0, 0.0])
    Simulator(recorder, context).AdvanceTo(0.25)
    t, poses, held_flags = recorder.samples(context)
    np.testing.assert_allclose(t, [0.0, 0.1, 0.2], atol=1e-12)
    for k in range(3):
        np.testing.assert_allclose(
            poses["tool"][k], (X_WH @ X_BF).GetAsMatrix4(), atol=1e-15
        )
        np.testing.assert_allclose(
            poses["cup"][k], X_WC.GetAsMatrix4(), atol=1e-15
        )
    np.testing.assert_array_equal(held_flags, [[1, 0, 0]] * 3)


def test_held_tilt_is_the_largest_tilt_while_held_on_a_station():
    from drake_imitation.experiments.metrics import held_tilt_deg
    from drake_imitation.station.loading import load_scenario
    from drake_imitation.station.station import build_station

    root = Path(__file__).resolve().parent.parent
    scenario = load_scenario(root / "scenarios" / "pick_and_place.yaml")
    station = build_station(
        scenario,
        scenario.imitator,
        scenario.reproduction.placements,
        field="imitator",
        record_rate=5.0,
    )
    diagram, plant = station.diagram, station.plant
    context = diagram.CreateDefaultContext()
    plant_context = plant.GetMyMutableContextFromRoot(context)
    latch_context = station.grasp.GetMyMutableContextFromRoot(context)
    cup = station.object_names.index("cup")
    run = {"station": station, "context": context}
    assert held_tilt_deg(run, "cup") is None  # nothing recorded
    # Samples: held at 20 deg, held at 5 deg about another axis, then
    # released and at 50 deg (not counted).
    for held_index, rpy in (
        (cup, (np.radians(20.0), 0.0, 0.0)),
        (cup, (0.0, np.radians(5.0), 1.0)),
        (-1, (0.0, np.radians(50.0), 0.0)),
    ):
        plant.SetFreeBodyPose(
            plant_context,
            station.object_bodies[cup],
            RigidTransform(RollPitchYaw(*rpy), [0.4, 0.0, 0.9]),
        )
        station.grasp.set_held(latch_context, held_index)
        station.poses.ForcedPublish(station.poses.GetMyContextFromRoot(context))
    assert held_tilt_deg(run, "cup") == pytest.approx(20.0, abs=1e-9)
    _, poses, held_flags = station.poses.samples(context)
    assert held_flags[:, cup].tolist() == [1.0, 1.0, 0.0]
    assert poses["end_effector"].shape == (3, 4, 4)
    # The grip's proxy: 1 g, no geometry, no gravity, outside the arm's
    # model instance; the controller plant is the arm alone.
    proxies = plant.GetModelInstanceByName("grasp_proxies")
    (proxy,) = [plant.get_body(b) for b in plant.GetBodyIndices(proxies)]
    assert proxy.default_mass() == pytest.approx(0.001)
    assert not plant.GetCollisionGeometriesForBody(proxy)
    assert not plant.is_gravity_enabled(proxies)
    kinematics_plant = station.kinematics.plant
    assert kinematics_plant.num_positions() == plant.num_positions(station.arm)
    assert not kinematics_plant.HasModelInstanceNamed("grasp_proxies")


def test_sponge_angle_is_measured_in_contact_only_on_a_station():
    from drake_imitation.core.tasks.inverse_kinematics import solve_path
    from drake_imitation.core.tasks.whiteboard import NORMAL
    from drake_imitation.experiments.experiment import reproduction_placements
    from drake_imitation.experiments.metrics import sponge_angle_deg
    from drake_imitation.station.loading import load_scenario
    from drake_imitation.station.station import build_station

    root = Path(__file__).resolve().parent.parent
    scenario = load_scenario(root / "scenarios" / "whiteboard.yaml")
    board, placements = reproduction_placements(scenario)
    task = scenario.whiteboard
    station = build_station(
        scenario,
        scenario.imitator,
        placements,
        field="imitator",
        record_rate=5.0,
        board=board,
    )
    plant, arm = station.plant, station.arm
    context = station.diagram.CreateDefaultContext()
    plant_context = plant.GetMyMutableContextFromRoot(context)
    run = {"station": station, "context": context}
    q0 = plant.GetPositions(plant_context, arm)
    # Away from the board (the start): no contact, no angle.
    station.poses.ForcedPublish(station.poses.GetMyContextFromRoot(context))
    assert sponge_angle_deg(run, board, task) is None
    # The sponge on the board's centre, then 2 cm out of it (not counted).
    touching = board.point(0.5, 0.5, task.sponge_radius)
    (q_touch, q_out) = solve_path(
        station.kinematics,
        np.array([touching, touching + 0.02 * NORMAL]),
        q0,
        posture=q0,
    )
    from drake_imitation.station.models import end_effector_frame

    tool = end_effector_frame(plant, arm)  # the hand (end_effector_rpy_deg)
    angles = []
    for q in (q_touch, q_out):
        plant.SetPositions(plant_context, arm, q)
        station.poses.ForcedPublish(station.poses.GetMyContextFromRoot(context))
        z = tool.CalcPoseInWorld(plant_context).rotation().col(2)
        angles.append(np.degrees(np.arccos(np.clip(z @ -NORMAL, -1, 1))))
    assert sponge_angle_deg(run, board, task) == pytest.approx(
        angles[0], abs=1e-6
    )


# ---------------------------------------------- state lives in the Context


def test_a_station_simulated_twice_from_fresh_contexts_records_the_same():
    """Everything a run records (the recorder's samples, the clearance
    monitor's minima, the controller's update count) is in the Context:
    one diagram, two fresh contexts, identical logs (timings aside)."""
    from drake_imitation.experiments.experiment import (
        make_policy,
        reproduction_placements,
    )
    from drake_imitation.station.loading import load_scenario
    from drake_imitation.station.station import build_station
    from drake_imitation.station.wiring import with_relation_controller

    root = Path(__file__).resolve().parent.parent
    scenario = load_scenario(
        root / "scenarios" / "pick_and_place_obstacle.yaml"
    )
    scenario.reproduction.joint_constraints = False
    track = GaussianTrack([0.0, 1.0], np.zeros((2, 3)), np.full((2, 3), 1e-3))
    model = TaskModel(duration=1.0, relations={"cup": track, "target": track})
    _, placements = reproduction_placements(scenario)
    station = build_station(
        scenario,
        scenario.imitator,
        placements,
        field="imitator",
        record_rate=50.0,
        obstacles=scenario.reproduction.obstacles,
    )
    controller = RelationController(
        make_policy(scenario, model, station.kinematics),
        station.kinematics,
        update_rate=200.0,
    )
    world = with_relation_controller(station, controller)
    runs = []
    for _ in range(2):
        simulator = Simulator(world.diagram)
        station.advance(simulator, 0.3)
        context = simulator.get_context()
        runs.append(
            (
                station.recorder.demonstration(context),
                station.clearance.per_body(context),
                len(controller.update_seconds(context)),
            )
        )
    (demo_a, clearance_a, updates_a), (demo_b, clearance_b, updates_b) = runs
    assert demo_a.num_samples == 16  # 0, 0.02, ..., 0.3 s
    np.testing.assert_array_equal(demo_a.time, demo_b.time)
    np.testing.assert_array_equal(demo_a.joints, demo_b.joints)
    np.testing.assert_array_equal(demo_a.end_effector, demo_b.end_effector)
    assert clearance_a == clearance_b and min(clearance_a.values()) < 1.0
    assert updates_a == updates_b == 60
    # A third, fresh context has recorded nothing.
    fresh = world.diagram.CreateDefaultContext()
    assert controller.update_seconds(fresh) == []
    assert set(station.clearance.per_body(fresh).values()) == {np.inf}


def test_the_station_alone_holds_a_fixed_command():
    """The station without a commander: its ports, driven by FixValue."""
    from pydrake.geometry import QueryObject

    from drake_imitation.station.loading import load_scenario
    from drake_imitation.station.station import build_station

    root = Path(__file__).resolve().parent.parent
    scenario = load_scenario(root / "scenarios" / "pick_and_place.yaml")
    placements = scenario.reproduction.placements
    station = build_station(
        scenario,
        scenario.imitator,
        placements,
        field="imitator",
        record_rate=5.0,
    )
    diagram = station.diagram
    inputs = {
        diagram.get_input_port(i).get_name()
        for i in range(diagram.num_input_ports())
    }
    outputs = {
        diagram.get_output_port(i).get_name()
        for i in range(diagram.num_output_ports())
    }
    assert inputs == {"imitator.desired_state", "gripper_command"}
    assert outputs == {
        "imitator.state",
        "imitator.positions",
        "object_quaternions",
        "object_positions",
        "held_objects",
        "obstacle_constraints",
        "body_poses",
        "query_object",
    }
    context = diagram.CreateDefaultContext()
    q0 = np.array(scenario.imitator.initial_positions)
    diagram.GetInputPort("imitator.desired_state").FixValue(
        context, np.concatenate([q0, np.zeros_like(q0)])
    )
    diagram.GetInputPort("gripper_command").FixValue(context, [0.0])
    station.advance(Simulator(diagram, context), 0.4)
    q = diagram.GetOutputPort("imitator.positions").Eval(context)
    np.testing.assert_allclose(q, q0, atol=1e-3)  # position control holds
    objects = diagram.GetOutputPort("object_positions").Eval(context)
    np.testing.assert_allclose(  # the cup rests where it was placed
        objects.reshape(-1, 3)[0], placements["cup"], atol=2e-3
    )
    held = diagram.GetOutputPort("held_objects").Eval(context)
    np.testing.assert_array_equal(held, [0.0, 0.0])
    query = diagram.GetOutputPort("query_object").Eval(context)
    assert isinstance(query, QueryObject)
    demo = station.recorder.demonstration(context)
    np.testing.assert_allclose(demo.time, [0.0, 0.2, 0.4], atol=1e-9)
    np.testing.assert_allclose(demo.gripper, [0.0, 0.0, 0.0])


def test_relation_controller_turns_the_hand_towards_the_orientation_track():
    """The controller alone: inputs fixed, one update; the world track asks
    the hand turned 0.1 rad about the vertical, the cup's track (relative
    to a cup turned with it) the same: the commanded q turns the hand that
    way, and the cup's quaternion port is what the object track reads."""
    from drake_imitation.core import rotations
    from drake_imitation.core.obstacles import ClearanceConstraints
    from drake_imitation.core.relations import RotationTrack
    from drake_imitation.station.loading import load_scenario

    root = Path(__file__).resolve().parent.parent
    scenario = load_scenario(root / "scenarios" / "pick_and_place.yaml")
    kinematics = make_arm_kinematics(scenario.imitator, "imitator")
    q0 = np.array(scenario.imitator.initial_positions)
    R0 = kinematics.rotation(q0)
    turn = rotations.exp_map([0.0, 0.0, 0.1])
    times = [0.0, 2.0]
    loose = GaussianTrack(times, np.zeros((2, 3)), np.full((2, 3), 1e3))

    def track(R):
        return RotationTrack(times, np.stack([R, R]), np.full((2, 3), 1e-3))

    cup_rotation = rotations.exp_map([0.0, 0.0, 0.4])
    model = TaskModel(
        duration=2.0,
        relations={"cup": loose},
        orientations={
            "world": track(turn @ R0),
            "cup": track(cup_rotation.T @ turn @ R0),
        },
    )
    errors = []
    for quaternion in (rotations.matrix_to_quaternion(cup_rotation), None):
        policy = IncrementalPolicy(
            model,
            7,
            joint_constraints=False,
            position_lower_limits=kinematics.position_lower_limits,
            position_upper_limits=kinematics.position_upper_limits,
        )
        controller = RelationController(policy, kinematics, update_rate=100.0)
        context = controller.CreateDefaultContext()
        controller.GetInputPort("arm_positions").FixValue(context, q0)
        controller.GetInputPort("object_positions").FixValue(
            context, kinematics.position(q0)
        )
        controller.GetInputPort("held_objects").FixValue(context, [0.0])
        controller.GetInputPort("object_quaternions").FixValue(
            context, [1.0, 0.0, 0.0, 0.0] if quaternion is None else quaternion
        )
        controller.GetInputPort("obstacle_constraints").FixValue(
            context, AbstractValue.Make(ClearanceConstraints())
        )
        context.SetTime(0.5)
        values = controller.EvalUniquePeriodicDiscreteUpdate(context)
        q_next = values.get_vector(0).get_value()[:7]
        errors.append(
            rotations.geodesic_angle(kinematics.rotation(q_next), turn @ R0)
        )
    # Both tracks agree with the cup's frame read from its port: the hand
    # turns most of the way in one step; with the cup unrotated on the port
    # the cup's track asks for another rotation and the step stops short.
    assert errors[0] < 0.02
    assert errors[1] > 2 * errors[0]
