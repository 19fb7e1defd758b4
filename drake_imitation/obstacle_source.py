"""Whole-body obstacle constraints (Eq. 17-18) from SceneGraph distances."""

from pydrake.common.value import AbstractValue
from pydrake.geometry import QueryObject
from pydrake.systems.framework import LeafSystem

from drake_imitation.obstacles import ClearanceConstraint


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
    arm gets one constraint per obstacle within reach (signed distance below
    the obstacle's alpha), at its closest point, so that the elbow does not
    sweep through what the hand avoids. An object the gripper holds counts
    as part of the body that holds it. An obstacle is seen only from its
    `appear_time` on: it never was in a demonstration.

    `obstacle_constraints` is a list of `obstacles.ClearanceConstraint`
    (robot body name, point in that body, signed distance, normal, the
    obstacle's alpha and beta), which the `RelationController` fuses with the
    learned relations.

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
            "obstacle_constraints", lambda: AbstractValue.Make([]),
            self._Calc)
        self._obstacles = {gid: config for gid, config in obstacles}
        self._reach = max(
            (c.alpha for c in self._obstacles.values()), default=0.0)
        frame = plant.GetBodyFrameIdOrThrow
        # Robot geometry -> (body name, frame id of that body).
        self._robot = {}
        for body in robot_bodies:
            for gid in plant.GetCollisionGeometriesForBody(body):
                self._robot[gid] = (body.name(), frame(body.index()))
        self._hand = (hand_body.name(), frame(hand_body.index()))
        # Held-object geometry -> index into held_objects.
        self._held_geometry = {
            gid: i for i, body in enumerate(held_bodies)
            for gid in plant.GetCollisionGeometriesForBody(body)
        }

    def _Calc(self, context, output):
        t = context.get_time()
        active = {gid: c for gid, c in self._obstacles.items()
                  if t >= c.appear_time}
        if not active:
            output.set_value([])
            return
        query = self._query.Eval(context)
        held = self._held.Eval(context) > 0.5
        closest = {}
        pairs = query.ComputeSignedDistancePairwiseClosestPoints(self._reach)
        for pair in pairs:
            for robot_id, obstacle_id, p_GC, sign in (
                    (pair.id_A, pair.id_B, pair.p_ACa, 1.0),
                    (pair.id_B, pair.id_A, pair.p_BCb, -1.0)):
                if obstacle_id not in active or (
                        pair.distance > active[obstacle_id].alpha):
                    continue
                owner = self._owner(robot_id, held)
                if owner is None:
                    continue
                key = (owner[0], obstacle_id)
                if key in closest and closest[key][0] <= pair.distance:
                    continue
                closest[key] = (pair.distance, robot_id, owner, p_GC,
                                sign * pair.nhat_BA_W)
        inspector = query.inspector()
        constraints = []
        for (body, obstacle_id), (d, robot_id, owner, p_GC, n) in sorted(
                closest.items(), key=lambda item: (item[0][0], item[1][0])):
            X_WG = query.GetPoseInWorld(robot_id)
            X_WB = query.GetPoseInWorld(owner[1])
            config = active[obstacle_id]
            constraints.append(ClearanceConstraint(
                body=body, point_in_body=X_WB.inverse() @ (X_WG @ p_GC),
                distance=float(d), normal=n.copy(),
                obstacle=inspector.GetName(obstacle_id),
                alpha=config.alpha, beta=config.beta,
                length_scale=config.length_scale,
            ))
        output.set_value(constraints)

    def _owner(self, geometry, held):
        if geometry in self._robot:
            return self._robot[geometry]
        index = self._held_geometry.get(geometry)
        if index is not None and held[index]:
            return self._hand
        return None
