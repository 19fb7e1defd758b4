"""Obstacles (Sec. V-B, Eq. 17-18) as systems and end to end.

- `ObstacleConstraintSource` and `ClearanceMonitor` on a small scene of
  primitive shapes whose closest points are known in closed form.
- `RelationController` fusing a `ClearanceConstraint` with its point's
  Jacobian.
- pick_and_place_obstacle.yaml end to end: the arm passes over the ball
  without touching it, and collides with the constraints switched off.
- Bad obstacle input: clear errors naming the field, never a NaN.
"""

import copy
import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest
from pydrake.common.value import AbstractValue
from pydrake.geometry import Box, Sphere
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.plant import (
    AddMultibodyPlant,
    CoulombFriction,
    MultibodyPlantConfig,
)
from pydrake.multibody.tree import SpatialInertia
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from test_systems import body_point_in_world as point_in_world

from drake_imitation.core.demonstration import Demonstration
from drake_imitation.core.fusion import distance_information, task_information
from drake_imitation.core.obstacles import (
    ClearanceConstraint,
    ClearanceConstraints,
    Obstacle,
    clearance_constraint,
    distance_gaussians,
)
from drake_imitation.core.relations import GaussianTrack, TaskModel
from drake_imitation.core.reproduction import IncrementalPolicy
from drake_imitation.errors import ScenarioError
from drake_imitation.experiments.experiment import run_reproduction, simulate
from drake_imitation.experiments.failure import failure_reason
from drake_imitation.experiments.metrics import measure
from drake_imitation.station.loading import load_scenario
from drake_imitation.station.models import add_obstacle, make_arm_kinematics
from drake_imitation.station.scenario import ArmConfig, ObstacleConfig
from drake_imitation.systems.clearance import ClearanceMonitor
from drake_imitation.systems.obstacle_source import ObstacleConstraintSource
from drake_imitation.systems.relation_controller import RelationController

pytestmark = pytest.mark.drake  # needs pydrake (see conftest.py)

ROOT = Path(__file__).resolve().parent.parent
OBSTACLE_PATH = ROOT / "scenarios" / "pick_and_place_obstacle.yaml"
OBSTACLE_TEXT = OBSTACLE_PATH.read_text()
HUMAN_ARM = str(ROOT / "models" / "human_arm.sdf")
Q0 = np.array([0.2, 0.15, 0.0, 1.9, 0.0, 0.0, 0.0])
ATOL = 1e-9


def unit(v):
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v)


# ------------------------------------------------------ the small scene
#
# Two obstacles made by `station.add_obstacle`: a ball (sphere, r = 0.1,
# alpha 0.1, seen from t = 0) and a crate (box 0.2 x 0.3 x 0.4, alpha 0.05,
# seen from t = 1). The "robot" is three free bodies (free, so that no weld
# to the world filters them against the welded obstacles): link_a with a
# sphere (r = 0.05, off the body origin), link_b (the hand) with a box
# (0.1 x 0.2 x 0.3, off the body origin) and a cup with a sphere
# (r = 0.04) that link_b can hold. The ball is registered before the robot
# and the crate after it, so SceneGraph reports the robot as geometry B of
# one pair and as geometry A of the other (both branches of the source).
# Gravity is off: nothing moves while the monitor samples.

BALL = ObstacleConfig(
    name="ball",
    shape="sphere",
    size=[0.1],
    position=[0.5, 0.0, 1.0],
    appear_time=0.0,
    alpha=0.1,
    beta=1e-3,
    length_scale=0.5,
)
CRATE = ObstacleConfig(
    name="crate",
    shape="box",
    size=[0.2, 0.3, 0.4],
    position=[-0.5, 0.0, 1.0],
    appear_time=1.0,
    alpha=0.05,
    beta=2e-3,
)
R_A, P_AG = 0.05, np.array([0.0, 0.02, -0.01])  # link_a sphere in body
BOX_B, P_BG = np.array([0.1, 0.2, 0.3]), np.array([0.01, 0.0, 0.0])
R_CUP = 0.04
FAR = {
    "link_a": [5.0, 5.0, 5.0],
    "link_b": [10.0, 5.0, 5.0],
    "cup": [15.0, 5.0, 5.0],
}


class Scene:
    """The small scene as a Diagram; `source_obstacles` are the names the
    source is told about (all of them by default)."""

    def __init__(self, source_obstacles=("ball", "crate")):
        builder = DiagramBuilder()
        plant, scene_graph = AddMultibodyPlant(
            MultibodyPlantConfig(time_step=0.0), builder
        )
        ids = {"ball": add_obstacle(plant, BALL)}
        robot = plant.AddModelInstance("robot")
        inertia = SpatialInertia.SolidSphereWithMass(0.1, 0.05)
        self.bodies = {}
        for name, shape, X_BG in (
            ("link_a", Sphere(R_A), RigidTransform(P_AG)),
            ("link_b", Box(*BOX_B), RigidTransform(P_BG)),
            ("cup", Sphere(R_CUP), RigidTransform()),
        ):
            body = plant.AddRigidBody(name, robot, inertia)
            plant.RegisterCollisionGeometry(
                body,
                X_BG,
                shape,
                f"{name}_collision",
                CoulombFriction(0.5, 0.5),
            )
            self.bodies[name] = body
        ids["crate"] = add_obstacle(plant, CRATE)
        plant.mutable_gravity_field().set_gravity_vector(np.zeros(3))
        plant.Finalize()
        configs = {"ball": BALL, "crate": CRATE}
        b = self.bodies
        self.source = builder.AddSystem(
            ObstacleConstraintSource(
                plant,
                [b["link_a"], b["link_b"]],
                b["link_b"],
                [b["cup"]],
                [(ids[n], configs[n]) for n in source_obstacles],
            )
        )
        self.monitor = builder.AddSystem(
            ClearanceMonitor(
                plant,
                [b["link_a"], b["link_b"], b["cup"]],
                [ids["ball"], ids["crate"]],
                rate=10.0,
            )
        )
        for system in (self.source, self.monitor):
            builder.Connect(
                scene_graph.get_query_output_port(),
                system.GetInputPort("geometry_query"),
            )
        self.plant = plant
        self.diagram = builder.Build()
        self.context = self.diagram.CreateDefaultContext()
        self.poses = {}
        for name, p in FAR.items():
            self.place(name, RigidTransform(p))
        self.hold(0.0)

    def place(self, name, X_WB):
        self.poses[name] = X_WB
        self.plant.SetFreeBodyPose(
            self.plant.GetMyMutableContextFromRoot(self.context),
            self.bodies[name],
            X_WB,
        )

    def hold(self, held):
        self.source.GetInputPort("held_objects").FixValue(
            self.source.GetMyMutableContextFromRoot(self.context), [held]
        )

    def constraints(self, t=0.0):
        self.context.SetTime(t)
        return self.source.GetOutputPort("obstacle_constraints").Eval(
            self.source.GetMyContextFromRoot(self.context)
        )


# Closed-form placements. Each returns (body pose, distance, normal from
# the obstacle to the robot, witness point on the robot in world).

U = np.array([2.0, 1.0, 2.0]) / 3.0  # a unit vector, not along an axis
R_WA = RollPitchYaw(0.3, -0.2, 1.1)


def link_a_near_ball(gap, direction=U):
    """link_a's sphere centre at |c1 - c2| = r1 + r2 + gap along
    `direction` from the ball's centre: d = |c1 - c2| - r1 - r2 = gap, the
    closest point c1 - r1 n."""
    c2, n = np.asarray(BALL.position), unit(direction)
    c1 = c2 + (R_A + BALL.size[0] + gap) * n
    X_WA = RigidTransform(R_WA, np.zeros(3))
    X_WA.set_translation(c1 - X_WA.rotation().matrix() @ P_AG)
    return X_WA, gap, n, c1 - R_A * n


def link_a_near_crate_face(gap):
    """link_a's sphere centre gap + r1 beyond the crate's +y face, inside
    the face's extent: d = gap, n = +y."""
    c = np.asarray(CRATE.position) + [
        0.02,
        CRATE.size[1] / 2 + R_A + gap,
        -0.03,
    ]
    X_WA = RigidTransform(R_WA, np.zeros(3))
    X_WA.set_translation(c - X_WA.rotation().matrix() @ P_AG)
    n = np.array([0.0, 1.0, 0.0])
    return X_WA, gap, n, c - R_A * n


def link_b_beside_ball(gap):
    """link_b's box turned 90 deg about z (its 0.2 edge along world x),
    its +x world face `gap` from the ball's -x pole and the ball's centre
    projecting inside that face: d = gap, n = -x, closest point on the
    face straight below the ball's centre."""
    X_WB = RigidTransform(RollPitchYaw(0.0, 0.0, np.pi / 2), np.zeros(3))
    c2 = np.asarray(BALL.position)
    half_x_world = BOX_B[1] / 2  # the box's y edge lies along world x
    centre = c2 + [-(BALL.size[0] + gap + half_x_world), 0.01, 0.02]
    X_WB.set_translation(centre - X_WB.rotation().matrix() @ P_BG)
    face = c2 - [BALL.size[0] + gap, 0.0, 0.0]
    return X_WB, gap, np.array([-1.0, 0.0, 0.0]), face


def cup_above_crate(gap):
    """The cup's sphere `gap` beyond the crate's +y face: n = +y."""
    c = np.asarray(CRATE.position) + [
        0.03,
        CRATE.size[1] / 2 + R_CUP + gap,
        -0.05,
    ]
    n = np.array([0.0, 1.0, 0.0])
    return RigidTransform(c), gap, n, c - R_CUP * n


def check_constraint(scene, c, body, obstacle, distance, normal, witness_W):
    assert isinstance(c, ClearanceConstraint)
    assert c.body == body
    assert obstacle.name in c.obstacle, c.obstacle
    assert (c.alpha, c.beta, c.length_scale) == (
        obstacle.alpha,
        obstacle.beta,
        obstacle.length_scale,
    )
    assert c.distance == pytest.approx(distance, abs=ATOL)
    assert np.linalg.norm(c.normal) == pytest.approx(1.0, abs=1e-12)
    np.testing.assert_allclose(c.normal, normal, atol=ATOL)
    np.testing.assert_allclose(c.point, witness_W, atol=ATOL)


@pytest.fixture(scope="module")
def scene_factory():
    # One scene per test: the monitor keeps its minimum in the system.
    return Scene


# -------------------------------------------------- ObstacleConstraintSource


def test_far_robot_gets_no_constraints(scene_factory):
    scene = scene_factory()
    assert len(scene.constraints(t=0.0)) == 0
    assert len(scene.constraints(t=2.0)) == 0


@pytest.mark.parametrize("gap", [0.06, 0.0999])
def test_sphere_sphere_closest_point(scene_factory, gap):
    scene = scene_factory()
    X_WA, d, n, witness = link_a_near_ball(gap)
    scene.place("link_a", X_WA)
    (c,) = scene.constraints()
    check_constraint(scene, c, "link_a", BALL, d, n, witness)
    # The witness is on link_a's sphere, which sits off the turned body's
    # origin.
    centre = X_WA.multiply(P_AG)
    assert np.linalg.norm(c.point - centre) == pytest.approx(R_A)


def test_sphere_box_face_closest_point(scene_factory):
    scene = scene_factory()
    X_WB, d, n, witness = link_b_beside_ball(0.03)
    scene.place("link_b", X_WB)
    (c,) = scene.constraints()
    check_constraint(scene, c, "link_b", BALL, d, n, witness)


def test_box_obstacle_closest_point(scene_factory):
    scene = scene_factory()
    X_WA, d, n, witness = link_a_near_crate_face(0.03)
    scene.place("link_a", X_WA)
    (c,) = scene.constraints(t=1.5)
    check_constraint(scene, c, "link_a", CRATE, d, n, witness)


@pytest.mark.parametrize("depth", [0.02, 0.12])
def test_penetration_gives_negative_distance_and_outward_normal(
    scene_factory, depth
):
    scene = scene_factory()
    X_WA, d, n, witness = link_a_near_ball(-depth)
    scene.place("link_a", X_WA)
    (c,) = scene.constraints()
    # d < 0; the normal still points from the obstacle to the robot and the
    # witness is the robot's point deepest inside the ball.
    check_constraint(scene, c, "link_a", BALL, -depth, n, witness)
    displacement, variance = c.gaussian()
    np.testing.assert_allclose(
        displacement, (BALL.alpha + depth) * n, atol=ATOL
    )
    assert np.isfinite(variance) and variance > 0


@pytest.mark.parametrize(
    ("gap", "seen"), [(0.099, True), (0.101, False), (0.3, False)]
)
def test_only_bodies_within_alpha_get_a_constraint(scene_factory, gap, seen):
    scene = scene_factory()
    X_WA, *_ = link_a_near_ball(gap)
    scene.place("link_a", X_WA)
    assert len(scene.constraints()) == int(seen)


@pytest.mark.parametrize(("gap", "seen"), [(0.049, True), (0.051, False)])
def test_only_within_alpha_of_a_lone_box_obstacle(scene_factory, gap, seen):
    scene = scene_factory(source_obstacles=("crate",))
    X_WA, *_ = link_a_near_crate_face(gap)
    scene.place("link_a", X_WA)
    assert len(scene.constraints(t=1.5)) == int(seen)


def test_each_obstacle_reaches_only_its_own_alpha(scene_factory):
    scene = scene_factory()
    X_WA, *_ = link_a_near_crate_face(0.08)
    scene.place("link_a", X_WA)
    assert len(scene.constraints(t=1.5)) == 0


def test_obstacle_is_ignored_before_its_appear_time(scene_factory):
    scene = scene_factory()
    X_WA, d, n, witness = link_a_near_crate_face(0.02)
    scene.place("link_a", X_WA)
    for t in (0.0, 0.5, 0.999):
        assert len(scene.constraints(t)) == 0, t
    for t in (1.0, 1.001, 7.0):
        (c,) = scene.constraints(t)
        check_constraint(scene, c, "link_a", CRATE, d, n, witness)


def test_held_object_counts_for_the_hand(scene_factory):
    scene = scene_factory()
    X_WC, d, n, witness = cup_above_crate(0.02)
    scene.place("cup", X_WC)
    # link_b (the hand) sits far away; only the cup it holds is near.
    scene.hold(0.0)
    assert len(scene.constraints(t=2.0)) == 0
    scene.hold(1.0)
    (c,) = scene.constraints(t=2.0)
    check_constraint(scene, c, "link_b", CRATE, d, n, witness)
    # The point is on the cup, 10 m from link_b, and counts for link_b.
    assert np.linalg.norm(c.point - scene.poses["link_b"].translation()) > 5.0
    # Held, but before the crate appears: nothing.
    assert len(scene.constraints(t=0.5)) == 0


def test_hand_takes_the_closer_of_its_own_and_its_held_geometry(scene_factory):
    scene = scene_factory()
    X_WB, d_box, n_box, witness_box = link_b_beside_ball(0.06)
    scene.place("link_b", X_WB)
    # The held cup 0.02 m below the ball: closer than the hand's box.
    n_cup = np.array([0.0, 0.0, -1.0])
    cup = np.asarray(BALL.position) + (BALL.size[0] + R_CUP + 0.02) * n_cup
    scene.place("cup", RigidTransform(cup))
    scene.hold(0.0)
    (c,) = scene.constraints()
    check_constraint(scene, c, "link_b", BALL, d_box, n_box, witness_box)
    scene.hold(1.0)
    (c,) = scene.constraints()
    check_constraint(scene, c, "link_b", BALL, 0.02, n_cup, cup - R_CUP * n_cup)


def test_every_body_and_obstacle_at_once(scene_factory):
    scene = scene_factory()
    X_WA, d_a, n_a, w_a = link_a_near_ball(0.06)
    X_WB, d_b, n_b, w_b = link_b_beside_ball(0.03)
    X_WC, d_c, n_c, w_c = cup_above_crate(0.02)
    scene.place("link_a", X_WA)
    scene.place("link_b", X_WB)
    scene.place("cup", X_WC)
    scene.hold(1.0)
    a, b_ball, b_crate = scene.constraints(t=1.0)
    # One per (body, obstacle), in the order of the robot bodies, then of
    # the obstacles.
    check_constraint(scene, a, "link_a", BALL, d_a, n_a, w_a)
    check_constraint(scene, b_ball, "link_b", BALL, d_b, n_b, w_b)
    check_constraint(scene, b_crate, "link_b", CRATE, d_c, n_c, w_c)


def test_an_obstacle_not_welded_is_followed_where_it_moves():
    # A ball on a free body (say, one a person moves): the source reads its
    # pose at every update, not once as for the welded ones.
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlant(
        MultibodyPlantConfig(time_step=0.0), builder
    )
    inertia = SpatialInertia.SolidSphereWithMass(0.1, 0.05)
    bodies = {}
    for name, radius in (("link_a", R_A), ("drifter", BALL.size[0])):
        bodies[name] = plant.AddRigidBody(name, inertia)
        gid = plant.RegisterCollisionGeometry(
            bodies[name],
            RigidTransform(),
            Sphere(radius),
            f"{name}_collision",
            CoulombFriction(0.5, 0.5),
        )
    welded_ball = add_obstacle(plant, BALL)  # and one welded, far away
    plant.Finalize()
    drifter = dataclasses.replace(BALL, name="drifter", position=[0, 0, 0])
    source = builder.AddSystem(
        ObstacleConstraintSource(
            plant,
            [bodies["link_a"]],
            bodies["link_a"],
            [],
            [(welded_ball, BALL), (gid, drifter)],
        )
    )
    builder.Connect(
        scene_graph.get_query_output_port(),
        source.GetInputPort("geometry_query"),
    )
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    plant_context = plant.GetMyMutableContextFromRoot(context)
    plant.SetFreeBodyPose(
        plant_context, bodies["link_a"], RigidTransform([0.0, 0.0, 3.0])
    )
    for p_drifter in ([0.0, 0.0, 2.8], [0.03, 0.0, 2.78]):
        plant.SetFreeBodyPose(
            plant_context, bodies["drifter"], RigidTransform(p_drifter)
        )
        (c,) = source.GetOutputPort("obstacle_constraints").Eval(
            source.GetMyContextFromRoot(context)
        )
        offset = np.array([0.0, 0.0, 3.0]) - p_drifter
        d = np.linalg.norm(offset)
        n = offset / d
        assert c.obstacle == "drifter"
        assert c.distance == pytest.approx(d - R_A - BALL.size[0], abs=ATOL)
        np.testing.assert_allclose(c.normal, n, atol=ATOL)
        np.testing.assert_allclose(
            c.point, [0.0, 0.0, 3.0] - R_A * n, atol=ATOL
        )


# ------------------------------------------------------- ClearanceMonitor


def test_monitor_measures_signed_distances(scene_factory):
    scene = scene_factory()
    X_WA, d_a, *_ = link_a_near_ball(-0.02)  # penetrating
    X_WB, d_b, *_ = link_b_beside_ball(0.03)
    X_WC, d_c, *_ = cup_above_crate(0.015)
    scene.place("link_a", X_WA)
    scene.place("link_b", X_WB)
    scene.place("cup", X_WC)
    assert (
        scene.monitor.min_clearance(scene.context) == np.inf
    )  # nothing sampled yet
    simulator = Simulator(scene.diagram, scene.context)
    simulator.Initialize()  # the publish at t = 0
    # Every obstacle is measured from the start (appear_time is when the
    # robot sees it, not when it is there), whatever the grasp.
    expected = {"link_a": d_a, "link_b": d_b, "cup": d_c}
    assert set(scene.monitor.per_body(scene.context)) == set(expected)
    for name, d in expected.items():
        assert scene.monitor.per_body(scene.context)[name] == pytest.approx(
            d, abs=ATOL
        )
    assert scene.monitor.min_clearance(scene.context) == pytest.approx(
        -0.02, abs=ATOL
    )
    # Moving everything away keeps the smallest clearance seen.
    for name, p in FAR.items():
        scene.place(name, RigidTransform(p))
    simulator.AdvanceTo(0.35)
    for name, d in expected.items():
        assert scene.monitor.per_body(scene.context)[name] == pytest.approx(
            d, abs=ATOL
        )


def test_monitor_with_everything_far(scene_factory):
    scene = scene_factory()
    Simulator(scene.diagram, scene.context).Initialize()
    assert min(scene.monitor.per_body(scene.context).values()) > 4.0
    assert scene.monitor.min_clearance(scene.context) == min(
        scene.monitor.per_body(scene.context).values()
    )


# --------------------------------------------- RelationController fusion

PERIOD = 0.01
POINT_IN_HAND = np.array([0.0, 0.01, -0.04])
PUSH = unit([0.3, -0.5, 0.8])


@pytest.fixture(scope="module")
def kinematics():
    return make_arm_kinematics(
        ArmConfig(file=HUMAN_ARM, base_position=[0.0, 0.0, 1.12]), "imitator"
    )


CUP_MEAN = np.array([0.0, 0.0, -0.02])


def controller_model(relation_variance=1e-3):
    times = [0.0, 1.0, 2.0, 3.0]
    relation = GaussianTrack(
        times, np.tile(CUP_MEAN, (4, 1)), np.full((4, 3), relation_variance)
    )
    gripper = GaussianTrack(times, [0.0, 0.0, 1.0, 1.0], [1e-2] * 4)
    return TaskModel(duration=3.0, relations={"cup": relation}, gripper=gripper)


def controller_policy(kin, relation_variance=1e-3, limit_velocity=True):
    return IncrementalPolicy(
        controller_model(relation_variance),
        7,
        joint_constraints=False,
        position_lower_limits=kin.position_lower_limits,
        position_upper_limits=kin.position_upper_limits,
        velocity_limits=kin.velocity_limits if limit_velocity else None,
    )


def controller_step(
    kin,
    constraints,
    q=Q0,
    cup=(0.4, -0.1, 0.8),
    t=0.7,
    obstacles=(),
    relation_variance=1e-3,
    limit_velocity=True,
):
    """desired_state after one update of a RelationController at t."""
    controller = RelationController(
        controller_policy(kin, relation_variance, limit_velocity),
        kin,
        update_rate=1.0 / PERIOD,
        obstacles=obstacles,
    )
    context = controller.CreateDefaultContext()
    controller.GetInputPort("arm_positions").FixValue(context, q)
    controller.GetInputPort("object_positions").FixValue(context, cup)
    controller.GetInputPort("held_objects").FixValue(context, [0.0])
    controller.GetInputPort("obstacle_constraints").FixValue(
        context, AbstractValue.Make(constraints)
    )
    Simulator(controller, context).Initialize()
    context.SetTime(t)
    values = controller.EvalUniquePeriodicDiscreteUpdate(context)
    context.get_mutable_discrete_state().SetFrom(values)
    return controller.GetOutputPort("desired_state").Eval(context).copy()


def hand_constraint(
    distance,
    alpha=0.05,
    beta=1e-5,
    body="hand",
    normal=PUSH,
    point_in_body=POINT_IN_HAND,
):
    """A constraint on a point fixed to `body`, in world at Q0 (where the
    controller steps from)."""
    kin = make_arm_kinematics(
        ArmConfig(file=HUMAN_ARM, base_position=[0.0, 0.0, 1.12]), "imitator"
    )
    return ClearanceConstraint(
        body=body,
        point=point_in_world(kin, Q0, body, point_in_body),
        distance=distance,
        normal=np.asarray(normal, dtype=float),
        obstacle="ball",
        alpha=alpha,
        beta=beta,
    )


def test_controller_fuses_a_clearance_constraint(kinematics):
    constraint = hand_constraint(0.045)
    free = controller_step(kinematics, [])
    pushed = controller_step(kinematics, [constraint])
    assert np.linalg.norm(pushed[:7] - free[:7]) > 1e-4

    # The same step outside the system, with the point's own Jacobian
    # projected on the normal (the constraint acts on the distance only).
    kin = make_arm_kinematics(
        ArmConfig(file=HUMAN_ARM, base_position=[0.0, 0.0, 1.12]), "imitator"
    )
    x_E, J = kin.position_and_jacobian(Q0)
    J_point = kin.point_jacobian("hand", POINT_IN_HAND)
    n = constraint.normal
    q_next, _, _ = controller_policy(kin).step(
        0.7 + PERIOD,
        Q0,
        x_E,
        J,
        [[0.4, -0.1, 0.8]],
        dt=PERIOD,
        attached=[False],
        covariance=False,
        point_constraints=[(np.outer(n, n @ J_point), *constraint.gaussian())],
    )
    # Equal to rounding, which the projected Jacobian's two null directions
    # amplify by the damping's 1e4 (lambda^2 / floor^2): ~5e-7 rad here,
    # against the constraint's own effect of > 1e-4.
    np.testing.assert_allclose(pushed[:7], q_next, rtol=0, atol=2e-6)
    np.testing.assert_allclose(
        pushed[7:], (q_next - Q0) / PERIOD, rtol=0, atol=2e-6 / PERIOD
    )


def test_controller_batches_many_constraints_like_one_at_a_time(kinematics):
    # Several bodies, several points on one body: the controller's batched
    # Jacobians (one call per body) and vectorised Gaussians give the same
    # step as each constraint mapped on its own.
    rng = np.random.default_rng(3)
    in_body = [POINT_IN_HAND + rng.normal(scale=0.02, size=3) for _ in range(5)]
    constraints = [
        hand_constraint(
            d,
            alpha=a,
            beta=b,
            body=body,
            normal=unit(rng.normal(size=3)),
            point_in_body=p_B,
        )
        for (d, a, b, body), p_B in zip(
            (
                (0.045, 0.05, 1e-5, "hand"),
                (0.01, 0.05, 2e-5, "forearm"),
                (-0.02, 0.08, 1e-5, "hand"),
                (0.03, 0.05, 3e-5, "upper_arm"),
                (0.07, 0.05, 1e-5, "forearm"),
            ),
            in_body,
            strict=True,
        )
    ]
    pushed = controller_step(kinematics, constraints)
    # The batch the source outputs gives the same step as the list.
    np.testing.assert_array_equal(
        controller_step(kinematics, ClearanceConstraints.of(constraints)),
        pushed,
    )
    x_E, J = kinematics.position_and_jacobian(Q0)
    points = [
        (
            np.outer(
                c.normal, c.normal @ kinematics.point_jacobian(c.body, p_B)
            ),
            *c.gaussian(),
        )
        for c, p_B in zip(constraints, in_body, strict=True)
    ]
    q_next, _, _ = controller_policy(kinematics).step(
        0.7 + PERIOD,
        Q0,
        x_E,
        J,
        [[0.4, -0.1, 0.8]],
        dt=PERIOD,
        attached=[False],
        covariance=False,
        point_constraints=points,
    )
    np.testing.assert_allclose(pushed[:7], q_next, rtol=0, atol=2e-6)
    assert (
        np.linalg.norm(pushed[:7] - controller_step(kinematics, [])[:7]) > 1e-3
    )


def test_distance_gaussians_vectorised_equal_one_at_a_time():
    # What the controller fuses (the wanted change of each distance and its
    # variance) is clearance_constraint's Gaussian along n, point by point;
    # also through the batch the source outputs.
    rng = np.random.default_rng(4)
    k = 7
    d = np.array([-1.0, -0.02, 0.0, 0.01, 0.05, 0.2, 40.0])
    n = rng.normal(size=(k, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    alpha = rng.uniform(0.02, 0.1, k)
    beta = rng.uniform(1e-6, 1e-3, k)
    scale = rng.uniform(0.03, 1.0, k)
    pushes, variances = distance_gaussians(d, alpha, beta, scale)
    batch = ClearanceConstraints.of(
        ClearanceConstraint(
            body="hand",
            point=np.zeros(3),
            distance=d[i],
            normal=n[i],
            obstacle="ball",
            alpha=alpha[i],
            beta=beta[i],
            length_scale=scale[i],
        )
        for i in range(k)
    )
    assert len(batch) == k
    for got in (batch.distance_gaussians(), (pushes, variances)):
        np.testing.assert_array_equal(got[0], pushes)
        np.testing.assert_array_equal(got[1], variances)
    for i in range(k):
        displacement, variance = clearance_constraint(
            d[i], n[i], alpha[i], beta[i], scale[i]
        )
        np.testing.assert_allclose(
            pushes[i] * n[i], displacement, rtol=0, atol=1e-15
        )
        assert variances[i] == variance
        assert batch[i].gaussian()[1] == variance
    assert np.all(np.isfinite(variances))  # exp capped far away
    assert np.all(pushes >= 0) and pushes[-1] == 0  # pushes, never pulls


def test_distance_information_equals_projected_task_information(kinematics):
    # fusion.distance_information (all distance constraints at once, in
    # closed form) equals task_information of each point's Jacobian
    # projected on its normal, summed; also for singular Jacobians (a point
    # on the base: g = 0, on the first link: rank 1).
    rng = np.random.default_rng(5)
    kinematics.position(Q0 + 0.1)
    gradients, wanted, variances = [], [], []
    Lambda_sum, eta_sum = np.zeros((7, 7)), np.zeros(7)
    for body in (
        "base",
        "shoulder_link1",
        "upper_arm",
        "forearm",
        "hand",
        "hand",
    ):
        J = kinematics.point_jacobian(body, rng.normal(scale=0.05, size=3))
        n = unit(rng.normal(size=3))
        push, variance = rng.uniform(0.0, 0.05), rng.uniform(1e-6, 1e-3)
        L, e = task_information(
            np.outer(n, n @ J),
            np.full(3, 1 / variance),
            push * n / variance,
            0.1,
        )
        Lambda_sum += L
        eta_sum += e
        gradients.append(J.T @ n)
        wanted.append(push)
        variances.append(variance)
    Lambda, eta = distance_information(gradients, wanted, variances, 0.1)
    # To rounding, which the projected Jacobian's null directions amplify
    # in task_information by the damping's 1e4 (lambda^2 / floor^2).
    scale = np.abs(Lambda_sum).max()
    np.testing.assert_allclose(Lambda, Lambda_sum, rtol=0, atol=1e-9 * scale)
    np.testing.assert_allclose(
        eta, eta_sum, rtol=0, atol=1e-9 * np.abs(eta_sum).max()
    )
    np.testing.assert_allclose(Lambda, Lambda.T, rtol=0, atol=1e-12 * scale)
    assert np.all(np.linalg.eigvalsh(Lambda) > -1e-9 * scale)


def test_constrained_point_moves_along_the_normal(kinematics):
    # The relation is met at Q0 (cup = x_E + its mean): without the
    # constraint the arm stays; with it the hand's point moves (to first
    # order J_point dq) by about (alpha - d) n, although the tool on the
    # same body is asked to stay (variance 1e-3 against 1e-5).
    # Without the velocity limit: it would scale the whole step down (by
    # about 0.6 here), the push with it.
    cup = kinematics.position(Q0) + CUP_MEAN
    constraint = hand_constraint(0.045)
    free = controller_step(kinematics, [], cup=cup, limit_velocity=False)
    pushed = controller_step(
        kinematics, [constraint], cup=cup, limit_velocity=False
    )
    np.testing.assert_allclose(free[:7], Q0, atol=1e-9)
    kinematics.position(Q0)
    J_point = kinematics.point_jacobian("hand", POINT_IN_HAND)
    wanted = constraint.alpha - constraint.distance
    moved = J_point @ (pushed[:7] - Q0)
    along = moved @ PUSH
    # Observed: 0.91 (alpha - d) along n. Across n the constraint asks
    # nothing (it acts on the distance only): the point moves there as the
    # tool's relation and the rest prior let it (observed 0.48 of along).
    assert 0.85 * wanted < along < 1.02 * wanted, (moved, wanted)
    # The first-order motion is the motion of that point of the hand.
    actual = point_in_world(
        kinematics, pushed[:7], "hand", POINT_IN_HAND
    ) - point_in_world(kinematics, Q0, "hand", POINT_IN_HAND)
    np.testing.assert_allclose(actual, moved, atol=0.05 * along)


@pytest.mark.parametrize("normal", [PUSH, [0, 0, 1], [1, 0, 0], [0, -1, 0]])
def test_constrained_point_alone_follows_damped_least_squares(
    kinematics, normal
):
    # A relation so loose (variance 1 m^2) that the constraint alone acts,
    # on the distance only: with g = J_point^T n (the distance's gradient
    # in q) the damped least squares of Eq. 12-13 (lambda = 0.1) moves the
    # point by (alpha - d) s^2 / (s^2 + lambda^2) along n, s = |g|, with
    # the smallest joint motion dq = t g, so the point by t J_point g.
    n = unit(normal)
    cup = kinematics.position(Q0) + CUP_MEAN
    constraint = hand_constraint(0.045, normal=n)
    pushed = controller_step(
        kinematics, [constraint], cup=cup, relation_variance=1.0
    )
    dq = pushed[:7] - Q0
    assert np.max(np.abs(dq)) < 0.9 * 3.0 * PERIOD  # not velocity-clipped
    kinematics.position(Q0)
    J_point = kinematics.point_jacobian("hand", POINT_IN_HAND)
    g = J_point.T @ n
    wanted = constraint.alpha - constraint.distance
    along = (J_point @ dq) @ n
    assert along == pytest.approx(wanted * (g @ g) / (g @ g + 0.1**2), rel=1e-3)
    expected = wanted * J_point @ g / (g @ g + 0.1**2)
    np.testing.assert_allclose(
        J_point @ dq, expected, atol=0.03 * np.linalg.norm(expected)
    )


@pytest.mark.parametrize("distance", [0.0, -0.02, -1.0])
@pytest.mark.parametrize("body", ["hand", "forearm", "base"])
def test_controller_finite_at_contact_and_inside(kinematics, distance, body):
    desired = controller_step(
        kinematics, [hand_constraint(distance, body=body)]
    )
    assert np.all(np.isfinite(desired)), desired
    assert np.all(np.abs(desired[7:]) <= kinematics.velocity_limits + 1e-9)


@pytest.mark.slow
def test_a_blind_run_says_it_collided(obstacle_run):
    reason, _ = obstacle_run.blind_failure
    assert reason.startswith("collision: ") and "mm deep" in reason
    body = min(
        obstacle_run.blind_clearance, key=obstacle_run.blind_clearance.get
    )
    assert body in reason


def test_controller_finite_with_obstacle_exactly_at_end_effector(kinematics):
    x_E = kinematics.position(Q0)
    obstacle = Obstacle(position=tuple(x_E), alpha=0.05, beta=1e-5)
    desired = controller_step(
        kinematics, [hand_constraint(-0.03)], obstacles=[obstacle], cup=x_E
    )
    assert np.all(np.isfinite(desired)), desired


# ------------------------------------------- pick-and-place with obstacle

BALL_IN_SCENARIO = {"position": [0.33, 0.02, 0.815], "radius": 0.06}


class ObstacleRun:
    def __init__(self, out):
        self.scenario = load_scenario(OBSTACLE_PATH)
        self.returned = simulate(self.scenario, out)
        self.metrics = json.loads((out / "metrics.json").read_text())
        self.log = Demonstration.load(out / "reproduction.npz")
        self.free_log = Demonstration.load(
            out / "reproduction_without_obstacles.npz"
        )
        self.model = TaskModel.load(out / "task_model.npz")
        blind = copy.deepcopy(self.scenario)
        blind.reproduction.obstacle_constraints = False
        run = run_reproduction(blind, self.model)
        self.blind_clearance = run["station"].clearance.per_body(run["context"])
        self.blind_min = run["station"].clearance.min_clearance(run["context"])
        self.blind_failure = failure_reason(
            blind, run, measure(blind, run), self.model
        )


@pytest.fixture(scope="module")
def obstacle_run(tmp_path_factory):
    return ObstacleRun(tmp_path_factory.mktemp("obstacle") / "out")


def test_scenario_is_the_shipped_one(obstacle_run):
    (ball,) = obstacle_run.scenario.reproduction.obstacles
    assert ball.shape == "sphere"
    assert list(ball.position) == BALL_IN_SCENARIO["position"]
    assert list(ball.size) == [BALL_IN_SCENARIO["radius"]]
    assert obstacle_run.scenario.reproduction.obstacle_constraints is True


def test_obstacle_run_places_the_cup(obstacle_run):
    m = obstacle_run.metrics
    assert m == obstacle_run.returned
    assert m["success"] is True, m
    assert m["placement_error_m"] < 0.02, m
    assert m["grasps"] == 1 and m["drops"] == 0


def test_obstacle_run_never_touches_the_ball(obstacle_run):
    m = obstacle_run.metrics
    per_link = m["clearance_per_link_m"]
    arm = {
        "base",
        "shoulder_link1",
        "shoulder_link2",
        "upper_arm",
        "forearm",
        "wrist_link1",
        "wrist_link2",
        "hand",
    }
    assert set(per_link) == arm | {"cup"}
    assert all(v > 0 for v in per_link.values()), per_link
    assert m["min_clearance_m"] > 0
    assert m["min_clearance_m"] == pytest.approx(min(per_link.values()))


def test_without_the_constraints_the_arm_collides(obstacle_run):
    assert obstacle_run.blind_min < 0, obstacle_run.blind_clearance
    assert min(obstacle_run.blind_clearance.values()) < 0
    # The same bodies are measured; with constraints all stayed clear.
    assert set(obstacle_run.blind_clearance) == set(
        obstacle_run.metrics["clearance_per_link_m"]
    )


def carry_height_over_ball(log):
    """Highest end-effector z while the gripper is closed and the hand's y
    is within the ball's y extent +- 5 cm."""
    y0, r = BALL_IN_SCENARIO["position"][1], BALL_IN_SCENARIO["radius"]
    y, z = log.end_effector[:, 1], log.end_effector[:, 2]
    over = (np.abs(y - y0) <= r + 0.05) & (log.gripper > 0.5)
    assert over.sum() >= 3, "the carry never passes the ball"
    return float(z[over].max())


def test_the_arm_rises_over_the_ball(obstacle_run):
    with_ball = carry_height_over_ball(obstacle_run.log)
    without = carry_height_over_ball(obstacle_run.free_log)
    # Observed: 0.965 m with the ball, 0.886 m without.
    assert with_ball > without + 0.04, (with_ball, without)
    top = BALL_IN_SCENARIO["position"][2] + BALL_IN_SCENARIO["radius"]
    assert with_ball > top + 0.05
    assert without < top + 0.05  # the demonstrated carry would hit it


# --------------------------------------------------------------- bad input


def edit(text, *replacements):
    for old, new in replacements:
        assert text.count(old) == 1, old
        text = text.replace(old, new)
    return text


BAD_OBSTACLES = {
    "overlaps_target": (
        [("position: [0.33, 0.02, 0.815]", "position: [0.29, 0.21, 0.74]")],
        ["reproduction.obstacles[0]", "overlaps the target", "'target'"],
    ),
    "overlaps_placed_cup": (
        [
            ("position: [0.33, 0.02, 0.815]", "position: [0.29, 0.21, 0.81]"),
            ("size: [0.06]", "size: [0.03]"),
        ],
        ["reproduction.obstacles[0]", "'target'"],
    ),
    "touches_the_placed_cups_side": (
        # A 4 cm box 5 cm beside the placed cup's axis: 3 cm from it, inside
        # the cup's 3.5 cm radius, though neither the target nor the cup's
        # centre is in the box.
        [
            ("shape: sphere", "shape: box"),
            ("position: [0.33, 0.02, 0.815]", "position: [0.34, 0.21, 0.77]"),
            ("size: [0.06]", "size: [0.04, 0.04, 0.04]"),
        ],
        ["reproduction.obstacles[0]", "overlaps the target"],
    ),
    "alpha_zero": (
        [("alpha: 0.05", "alpha: 0.0")],
        ["reproduction.obstacles[0].alpha", "outside its range (0, 1]"],
    ),
    "alpha_negative": (
        [("alpha: 0.05", "alpha: -0.05")],
        ["reproduction.obstacles[0].alpha", "outside its range (0, 1]"],
    ),
    "alpha_nan": (
        [("alpha: 0.05", "alpha: .nan")],
        ["reproduction.obstacles[0].alpha"],
    ),
    "beta_zero": (
        [("beta: 1.0e-5", "beta: 0.0")],
        ["reproduction.obstacles[0].beta", "outside its range (0, 1]"],
    ),
    "beta_negative": (
        [("beta: 1.0e-5", "beta: -1.0e-5")],
        ["reproduction.obstacles[0].beta", "outside its range (0, 1]"],
    ),
    "unknown_shape": (
        [("shape: sphere", "shape: cylinder")],
        ["reproduction.obstacles[0].shape", "cylinder"],
    ),
    "sphere_with_three_sizes": (
        [("size: [0.06]", "size: [0.06, 0.06, 0.06]")],
        ["reproduction.obstacles[0].size", "1 finite"],
    ),
    "box_with_one_size": (
        [("shape: sphere", "shape: box")],
        ["reproduction.obstacles[0].size", "3 finite"],
    ),
    "size_not_positive": (
        [("size: [0.06]", "size: [0.0]")],
        ["reproduction.obstacles[0].size[0]", "outside its range (0, 5]"],
    ),
    "alpha_not_a_number": (
        [("alpha: 0.05", "alpha: near")],
        ["reproduction.obstacles[0].alpha", "float"],
    ),
}


@pytest.mark.parametrize("case", sorted(BAD_OBSTACLES))
def test_bad_obstacle_is_a_scenario_error(case):
    replacements, needles = BAD_OBSTACLES[case]
    with pytest.raises(ScenarioError) as info:
        load_scenario(data=edit(OBSTACLE_TEXT, *replacements))
    message = str(info.value)
    for needle in needles:
        assert needle in message, (needle, message)


def test_shipped_obstacle_scenario_loads():
    assert load_scenario(data=OBSTACLE_TEXT).reproduction.obstacles


def test_obstacle_just_clear_of_the_placed_cup_is_fine():
    # The same box 2 cm further out: 5 cm from the cup's axis.
    load_scenario(
        data=edit(
            OBSTACLE_TEXT,
            ("shape: sphere", "shape: box"),
            ("position: [0.33, 0.02, 0.815]", "position: [0.36, 0.21, 0.77]"),
            ("size: [0.06]", "size: [0.04, 0.04, 0.04]"),
        )
    )


def tiny_model():
    times = [0.0, 1.0]
    track = GaussianTrack(times, np.zeros((2, 3)), np.full((2, 3), 1e-3))
    return TaskModel(duration=1.0, relations={"cup": track, "target": track})


def test_obstacle_inside_the_base_is_a_scenario_error():
    # The torso box of human_arm.sdf hangs from the shoulder (0, 0, 1.12)
    # towards +y and -z: its centre is at (0, 0.175, 0.87).
    scenario = load_scenario(
        data=edit(
            OBSTACLE_TEXT,
            ("position: [0.33, 0.02, 0.815]", "position: [0.0, 0.17, 0.9]"),
        )
    )
    scenario.reproduction.joint_constraints = False
    with pytest.raises(ScenarioError) as info:
        run_reproduction(scenario, tiny_model(), duration=0.01)
    message = str(info.value)
    for needle in ("reproduction.obstacles", "'ball'", "base", "robot"):
        assert needle in message, (needle, message)


def test_obstacle_beside_the_base_is_fine():
    # 2 cm outside the torso's -x face (x = -0.095): no error.
    scenario = load_scenario(
        data=edit(
            OBSTACLE_TEXT,
            ("position: [0.33, 0.02, 0.815]", "position: [-0.175, 0.17, 0.9]"),
        )
    )
    scenario.reproduction.joint_constraints = False
    run = run_reproduction(scenario, tiny_model(), duration=0.05)
    assert run["station"].clearance.min_clearance(run["context"]) > 0


def test_station_obstacle_on_the_end_effector_gives_no_nan(kinematics):
    # A ball centred exactly on the tool point at the start: the hand is
    # deep inside it. The source's constraints and the controller's
    # commands stay finite for the whole (short) run.
    scenario = load_scenario(OBSTACLE_PATH)
    scenario.reproduction.joint_constraints = False
    (ball,) = scenario.reproduction.obstacles
    ball.position = list(kinematics.position(Q0))
    run = run_reproduction(scenario, tiny_model(), duration=0.1)
    station, context = run["station"], run["context"]
    source = station.obstacle_source
    constraints = source.GetOutputPort("obstacle_constraints").Eval(
        source.GetMyContextFromRoot(context)
    )
    assert any(c.body == "hand" for c in constraints), constraints
    for c in constraints:
        assert np.isfinite(c.distance)
        assert np.all(np.isfinite(c.point))
        assert np.linalg.norm(c.normal) == pytest.approx(1.0)
        displacement, variance = c.gaussian()
        assert np.all(np.isfinite(displacement)) and np.isfinite(variance)
    controller = run["controller"]
    desired = controller.GetOutputPort("desired_state").Eval(
        controller.GetMyContextFromRoot(context)
    )
    assert np.all(np.isfinite(desired)), desired
    log = run["log"]
    assert np.all(np.isfinite(log.joints))
    assert np.all(np.isfinite(log.end_effector))
    assert station.clearance.min_clearance(context) < 0
