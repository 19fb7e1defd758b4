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
        self._X_BG = {}  # robot geometry -> (R, p) of its pose in its body
        self._names = {}  # obstacle geometry -> its SceneGraph name

    def _Calc(self, context, output):
        t = context.get_time()
        active = {gid: c for gid, c in self._obstacles.items()
                  if t >= c.appear_time}
        if not active:
            output.set_value([])
            return
        query = self._query.Eval(context)
        held = None  # evaluated only if a held geometry comes near
        closest = {}  # (body name, obstacle id) -> (d, pair, robot is A)
        for pair in query.ComputeSignedDistancePairwiseClosestPoints(
                self._reach):
            id_A, id_B = pair.id_A, pair.id_B
            config = active.get(id_B)
            if config is not None:
                robot_id, obstacle_id, robot_is_A = id_A, id_B, True
            else:
                config = active.get(id_A)
                if config is None:
                    continue  # neither geometry is a seen obstacle
                robot_id, obstacle_id, robot_is_A = id_B, id_A, False
            body = self._robot.get(robot_id)
            if body is None:
                index = self._held_geometry.get(robot_id)
                if index is None:
                    continue  # not the robot (another obstacle, the table)
                if held is None:
                    held = self._held.Eval(context) > 0.5
                if not held[index]:
                    continue
                body = self._hand
            d = pair.distance
            if d > config.alpha:
                continue
            key = (body[0], obstacle_id)
            best = closest.get(key)
            if best is None or d < best[0]:
                closest[key] = (d, pair, robot_is_A, robot_id)
        constraints = []
        for (body, obstacle_id), (d, pair, robot_is_A, robot_id) in sorted(
                closest.items(), key=lambda item: (item[0][0], item[1][0])):
            if robot_is_A:
                p_GC, n = pair.p_ACa, pair.nhat_BA_W
            else:
                p_GC, n = pair.p_BCb, -pair.nhat_BA_W
            config = active[obstacle_id]
            constraints.append(ClearanceConstraint(
                body=body, point_in_body=self._in_body(query, robot_id, p_GC),
                distance=float(d), normal=n,
                obstacle=self._name(query, obstacle_id),
                alpha=config.alpha, beta=config.beta,
                length_scale=config.length_scale,
            ))
        output.set_value(constraints)

    def _in_body(self, query, geometry, p_GC):
        """A point of a robot geometry (in its frame G) in the frame of the
        body it counts for: the geometry's fixed pose in its own body
        (cached), or, for a held object's geometry, through the world poses
        of the geometry and the hand."""
        X_BG = self._X_BG.get(geometry)
        if X_BG is None and geometry in self._robot:
            X = query.inspector().GetPoseInFrame(geometry)
            X_BG = self._X_BG[geometry] = (X.rotation().matrix(),
                                           X.translation())
        if X_BG is not None:
            return X_BG[0] @ p_GC + X_BG[1]
        X_WG = query.GetPoseInWorld(geometry)
        X_WH = query.GetPoseInWorld(self._hand[1])
        R_WH = X_WH.rotation().matrix()
        p_WC = X_WG.rotation().matrix() @ p_GC + X_WG.translation()
        return R_WH.T @ (p_WC - X_WH.translation())

    def _name(self, query, obstacle):
        name = self._names.get(obstacle)
        if name is None:
            name = self._names[obstacle] = query.inspector().GetName(obstacle)
        return name
