"""Whole-body obstacle constraints (Eq. 17-18) from SceneGraph distances."""

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.geometry import QueryObject
from pydrake.systems.framework import LeafSystem

from drake_imitation.obstacles import ClearanceConstraints

_NONE = ClearanceConstraints()  # immutable: one for every empty output


class ObstacleConstraintSource(LeafSystem):
    """Finds, for every robot body, its closest point to every obstacle.

    .. pydrake_system::

        name: ObstacleConstraintSource
        input_ports:
        - geometry_query
        - held_objects
        output_ports:
        - obstacle_constraints

    The paper applies Eq. 17-18 at the end effector; here every link of the
    arm gets one constraint per obstacle within reach (signed distance at
    most the obstacle's alpha), at its closest point, so that the elbow does not
    sweep through what the hand avoids. An object the gripper holds counts
    as part of the body that holds it. An obstacle is seen only from its
    `appear_time` on: it never was in a demonstration.

    `obstacle_constraints` is an `obstacles.ClearanceConstraints` (per
    constraint: robot body name, closest point in world, signed distance,
    normal, the obstacle's name, alpha, beta and length scale), sorted by
    body, then distance, which the `RelationController` fuses with the
    learned relations. While an object is held, its geometry and the
    hand's count as one body: the closer of the two is constrained.

    What does not change during a simulation is read from the first
    context that needs it and kept: which robot-obstacle pairs SceneGraph
    filters, and the poses of obstacles welded to the world.

    The distances are asked pair by pair, robot geometry against obstacle:
    SceneGraph's all-pairs query would also return everything else near
    the robot (a cup's rim on the table, a dozen pairs), and reading those
    in Python costs more than the pairs we need. Bodies welded to the world
    are left out: no joint can move them off an obstacle.

    Args:
        plant: The world's MultibodyPlant (finalized).
        robot_bodies: Bodies of the arm.
        hand_body: The body that holds grasped objects.
        held_bodies: Body of each related object, in `held_objects` order
            (only the graspable ones matter).
        obstacles: list of (GeometryId, `scenario.ObstacleConfig`).
    """

    def __init__(self, plant, robot_bodies, hand_body, held_bodies,
                 obstacles):
        LeafSystem.__init__(self)
        self._query = self.DeclareAbstractInputPort(
            "geometry_query", AbstractValue.Make(QueryObject()))
        self._held = self.DeclareVectorInputPort(
            "held_objects", len(held_bodies))
        self.DeclareAbstractOutputPort(
            "obstacle_constraints",
            lambda: AbstractValue.Make(ClearanceConstraints()), self._Calc)
        self._obstacles = list(obstacles)
        # (geometry, body name it counts for) of the arm's moving bodies
        # and, by index into held_objects, of the objects it may hold.
        self._robot = [(gid, body.name()) for body in robot_bodies
                       if not plant.IsAnchored(body)
                       for gid in plant.GetCollisionGeometriesForBody(body)]
        self._held_geometry = [
            (gid, i) for i, body in enumerate(held_bodies)
            for gid in plant.GetCollisionGeometriesForBody(body)]
        self._hand = hand_body.name()
        self._plant = plant
        self._pairs = None  # per obstacle what to measure (read once)

    def _Calc(self, context, output):
        t = context.get_time()
        if not any(t >= c.appear_time for _, c in self._obstacles):
            output.set_value(_NONE)
            return
        query = self._query.Eval(context)
        if self._pairs is None:
            self._read_scene(query)
        held = self._held.Eval(context) if self._held_geometry else ()
        distance = query.ComputeSignedDistancePairClosestPoints
        found = []  # (body, d, pair, robot is A, config, R_WO, p_WO)
        for obstacle, config, robot, held_geometry, pose in self._pairs:
            if t < config.appear_time:
                continue
            closest = {}  # body -> (d, pair, robot is A)
            for geometry, body, robot_is_A in robot + [
                    (gid, self._hand, robot_is_A)
                    for gid, i, robot_is_A in held_geometry if held[i] > 0.5]:
                pair = distance(geometry, obstacle)
                d = pair.distance
                if d <= config.alpha:
                    best = closest.get(body)
                    if best is None or d < best[0]:
                        closest[body] = (d, pair, robot_is_A)
            if closest:
                R_WO, p_WO = pose or _pose_in_world(query, obstacle)
                found.extend((body, *best, config, R_WO, p_WO)
                             for body, best in closest.items())
        if not found:
            output.set_value(_NONE)
            return
        found.sort(key=lambda item: (item[0], item[1]))
        bodies, distances, pairs, robot_is_A, configs, R_WO, p_WO = zip(
            *found, strict=True)
        distances = np.array(distances)
        sides = list(zip(pairs, robot_is_A, strict=True))
        normals = np.array([pair.nhat_BA_W if a else -pair.nhat_BA_W
                            for pair, a in sides])
        # The robot's witness point: the obstacle's, in world, plus d along
        # the normal (SceneGraph's p_WCa - p_WCb = d nhat_BA_W).
        on_obstacle = np.array([pair.p_BCb if a else pair.p_ACa
                                for pair, a in sides])
        points = (np.einsum("kij,kj->ki", np.array(R_WO), on_obstacle)
                  + np.array(p_WO) + distances[:, None] * normals)
        output.set_value(ClearanceConstraints(
            bodies=bodies, points=points, distances=distances,
            normals=normals, obstacles=tuple(c.name for c in configs),
            alphas=np.array([c.alpha for c in configs]),
            betas=np.array([c.beta for c in configs]),
            length_scales=np.array([c.length_scale for c in configs]),
        ))

    def _read_scene(self, query):
        """What does not change during a simulation: per obstacle, the
        robot and held geometries SceneGraph measures against it (it will
        not measure a filtered pair), which of the two SceneGraph reports
        as geometry A (it orders a pair by id, not by the order asked), and
        the pose of an obstacle welded to the world."""
        inspector = query.inspector()

        def measured(geometries, obstacle):
            return [(g, tag, query.ComputeSignedDistancePairClosestPoints(
                        g, obstacle).id_A == g)
                    for g, tag in geometries
                    if not inspector.CollisionFiltered(g, obstacle)]

        self._pairs = []
        for obstacle, config in self._obstacles:
            body = self._plant.GetBodyFromFrameId(
                inspector.GetFrameId(obstacle))
            welded = body is not None and self._plant.IsAnchored(body)
            self._pairs.append((
                obstacle, config, measured(self._robot, obstacle),
                measured(self._held_geometry, obstacle),
                _pose_in_world(query, obstacle) if welded else None))


def _pose_in_world(query, geometry):
    """(R_WG, p_WG) of a geometry."""
    X = query.GetPoseInWorld(geometry)
    return X.rotation().matrix(), X.translation()
