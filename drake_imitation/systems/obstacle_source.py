"""Whole-body obstacle constraints (Eq. 17-18) from SceneGraph distances."""

import dataclasses

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.geometry import QueryObject
from pydrake.systems.framework import LeafSystem

from drake_imitation.core.kernels import closest_in_reach, constraint_arrays
from drake_imitation.core.obstacles import ClearanceConstraints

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
    normal, the obstacle's name, alpha, beta and length scale), in the
    order of `robot_bodies`, then of `obstacles`, which the
    `RelationController` fuses with the learned relations. While an object
    is held, its geometry and the hand's count as one body: the closer of
    the two is constrained.

    What does not change during a simulation is read from the first
    context that needs it and kept: which robot-obstacle pairs SceneGraph
    filters, and the poses of obstacles welded to the world; so is the list
    of pairs to ask for each combination of seen obstacles and held
    objects. Without obstacles the output depends on nothing: it is
    computed once per Context, not at every evaluation.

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

    def __init__(self, plant, robot_bodies, hand_body, held_bodies, obstacles):
        LeafSystem.__init__(self)
        self._query = self.DeclareAbstractInputPort(
            "geometry_query", AbstractValue.Make(QueryObject())
        )
        self._held = self.DeclareVectorInputPort(
            "held_objects", len(held_bodies)
        )
        self._obstacles = list(obstacles)
        self.DeclareAbstractOutputPort(
            "obstacle_constraints",
            lambda: AbstractValue.Make(ClearanceConstraints()),
            self._Calc,
            # Without obstacles the output never changes: computed once
            # per Context, not at every controller update.
            {
                self.all_sources_ticket()
                if self._obstacles
                else self.nothing_ticket()
            },
        )
        self._first_appearance = min(
            (c.appear_time for _, c in self._obstacles), default=np.inf
        )
        self._last_appearance = max(
            (c.appear_time for _, c in self._obstacles), default=np.inf
        )
        self._names = [c.name for _, c in self._obstacles]
        self._parameters = (
            np.array(  # alpha, beta, l; a column each
                [[c.alpha, c.beta, c.length_scale] for _, c in self._obstacles],
                dtype=float,
            )
            .reshape(-1, 3)
            .T.copy()
        )
        # (geometry, body name it counts for, index into held_objects or
        # -1) of the arm's moving bodies and of the objects it may hold.
        self._geometries = [
            (gid, body.name(), -1)
            for body in robot_bodies
            if not plant.IsAnchored(body)
            for gid in plant.GetCollisionGeometriesForBody(body)
        ] + [
            (gid, hand_body.name(), i)
            for i, body in enumerate(held_bodies)
            for gid in plant.GetCollisionGeometriesForBody(body)
        ]
        self._num_held = len(held_bodies)
        self._plant = plant
        self._candidates = None  # what to measure (read once)
        self._welded = None  # poses of the obstacles when first read
        self._free = None  # indices of the obstacles not welded
        self._plans = {}  # (obstacles seen, objects held) -> _Plan

    def _Calc(self, context, output):
        t = context.get_time()
        if t < self._first_appearance:
            output.set_value(_NONE)
            return
        query = self._query.Eval(context)
        if self._candidates is None:
            self._read_scene(query)
        plan = self._plan(t, self._held.Eval(context) if self._num_held else ())
        distance = query.ComputeSignedDistancePairClosestPoints
        pairs = [
            distance(geometry, obstacle) for geometry, obstacle in plan.asked
        ]
        distances = np.array([pair.distance for pair in pairs])
        chosen = closest_in_reach(distances, plan.slots, plan.alphas)
        if not len(chosen):
            output.set_value(_NONE)
            return
        pairs = [pairs[i] for i in chosen]
        robot_is_A = plan.robot_is_A[chosen]
        R_WO, p_WO = self._obstacle_poses(query)
        points, normals, distances, alphas, betas, length_scales = (
            constraint_arrays(
                chosen,
                distances,
                robot_is_A,
                np.array([pair.nhat_BA_W for pair in pairs]),
                np.array(
                    [
                        pair.p_BCb if a else pair.p_ACa
                        for pair, a in zip(pairs, robot_is_A, strict=True)
                    ]
                ),
                plan.obstacles,
                R_WO,
                p_WO,
                self._parameters,
            )
        )
        output.set_value(
            ClearanceConstraints(
                bodies=tuple(plan.bodies[i] for i in chosen),
                points=points,
                distances=distances,
                normals=normals,
                obstacles=tuple(plan.names[i] for i in chosen),
                alphas=alphas,
                betas=betas,
                length_scales=length_scales,
            )
        )

    def _plan(self, t, held):
        """The pairs to ask at time t with these objects held (kept: there
        are few combinations)."""
        seen = t >= self._last_appearance or tuple(
            t >= c.appear_time for _, c in self._obstacles
        )
        holding = np.asarray(held) > 0.5
        key = (seen, holding.tobytes())
        plan = self._plans.get(key)
        if plan is None:
            plan = self._plans[key] = _Plan.of(
                [
                    c
                    for c in self._candidates
                    if (seen is True or seen[c.obstacle])
                    and (c.held < 0 or holding[c.held])
                ],
                self._names,
                self._parameters[0],
            )
        return plan

    def _read_scene(self, query):
        """What does not change during a simulation: the robot and held
        geometries SceneGraph measures against each obstacle (it will not
        measure a filtered pair), and which of the two it reports as
        geometry A (it orders a pair by id, not by the order asked); the
        obstacles' poses as first read, and which obstacles are not welded
        to the world (their poses are read again at every update)."""
        inspector = query.inspector()
        order = list(dict.fromkeys(body for _, body, _ in self._geometries))
        self._candidates = [
            _Candidate(
                geometry,
                obstacle,
                body,
                k,
                i,
                query.ComputeSignedDistancePairClosestPoints(
                    geometry, obstacle
                ).id_A
                == geometry,
                slot=order.index(body) * len(self._obstacles) + k,
            )
            for k, (obstacle, config) in enumerate(self._obstacles)
            for geometry, body, i in self._geometries
            if not inspector.CollisionFiltered(geometry, obstacle)
        ]
        self._welded = _poses_in_world(
            query, [obstacle for obstacle, _ in self._obstacles]
        )
        self._free = [
            k
            for k, (obstacle, _) in enumerate(self._obstacles)
            if not self._is_welded(inspector, obstacle)
        ]

    def _is_welded(self, inspector, geometry):
        body = self._plant.GetBodyFromFrameId(inspector.GetFrameId(geometry))
        return body is not None and self._plant.IsAnchored(body)

    def _obstacle_poses(self, query):
        """(R_WO (k, 3, 3), p_WO (k, 3)) of the obstacles: those welded to
        the world as read once, the others now."""
        if not self._free:
            return self._welded
        R_WO, p_WO = (a.copy() for a in self._welded)
        R_WO[self._free], p_WO[self._free] = _poses_in_world(
            query, [self._obstacles[k][0] for k in self._free]
        )
        return R_WO, p_WO


@dataclasses.dataclass(frozen=True)
class _Candidate:
    """A robot or held geometry to measure against an obstacle; `slot`
    orders the (body, obstacle) constraint it may give."""

    geometry: object
    obstacle_geometry: object
    body: str
    obstacle: int
    held: int  # index into held_objects, -1 for the robot's own
    robot_is_A: bool
    slot: int


@dataclasses.dataclass(frozen=True)
class _Plan:
    """Candidates as arrays, sorted by slot: what one `_Calc` asks."""

    asked: list
    bodies: list
    names: list  # of the obstacles
    slots: np.ndarray
    obstacles: np.ndarray
    alphas: np.ndarray  # of the obstacles
    robot_is_A: np.ndarray

    @classmethod
    def of(cls, candidates, names, alphas):
        candidates = sorted(candidates, key=lambda c: c.slot)
        return cls(
            asked=[(c.geometry, c.obstacle_geometry) for c in candidates],
            bodies=[c.body for c in candidates],
            names=[names[c.obstacle] for c in candidates],
            slots=np.array([c.slot for c in candidates], dtype=np.int64),
            obstacles=np.array(
                [c.obstacle for c in candidates], dtype=np.int64
            ),
            alphas=alphas[[c.obstacle for c in candidates]],
            robot_is_A=np.array([c.robot_is_A for c in candidates], dtype=bool),
        )


def _poses_in_world(query, geometries):
    """(R_WG (k, 3, 3), p_WG (k, 3)) of geometries."""
    poses = [query.GetPoseInWorld(g) for g in geometries]
    return (
        np.array([X.rotation().matrix() for X in poses]).reshape(-1, 3, 3),
        np.array([X.translation() for X in poses]).reshape(-1, 3),
    )
