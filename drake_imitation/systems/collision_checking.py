"""Collision checks of the imitating arm among the obstacles, for planning.

The global planner (`core.planning.roadmap.plan_global`) asks whether a
configuration, or the straight joint-space motion between two, is free of
the obstacles, and how far the robot is from each obstacle. This module
answers with Drake's `SceneGraphCollisionChecker` on a planning world of its
own: the arm (welded as in the scenario), the obstacles, and for the phases
where the arm carries an object, a sphere around that object fixed to the
end-effector body where the grasp holds it. The arm's own links are not
checked against each other (the demonstrated motions of a human-like arm
bring the hand near the upper arm; self-collision is not the obstacles'
business), and the table is not in the planning world (the task touches
it).
"""

import numpy as np
from pydrake.geometry import Sphere
from pydrake.math import RigidTransform
from pydrake.multibody.plant import CoulombFriction
from pydrake.multibody.tree import SpatialInertia
from pydrake.planning import RobotDiagramBuilder, SceneGraphCollisionChecker


class ArmCollisionChecker:
    """Collision checks for one arm among obstacles, with or without a load.

    The planning world is built by the caller's functions, so that this
    adapter knows nothing of scenarios (the station's
    `arm_collision_checker` builds one from a scenario's arm and
    obstacles).

    Args:
        add_arm: `add_arm(plant)` adds the arm, welded, to a
            MultibodyPlant; returns (its model instance, its end-effector
            frame).
        add_obstacles: `add_obstacles(plant)` adds the obstacles; returns
            their bodies, in the order `obstacle_distances` reports them.
        carried_radius: Radius of the sphere standing for a carried object,
            metres (0: no load is modelled).
        carried_offset: (3,) the load's centre in the end-effector frame,
            metres.
        padding: Extra distance counted as collision, metres.
        edge_step_size: Joint-space step of the edge checks, rad.

    Attributes:
        config_checks: Configurations checked so far (edges included).
        edge_checks: Edges checked so far.
    """

    def __init__(
        self,
        add_arm,
        add_obstacles,
        *,
        carried_radius=0.0,
        carried_offset=(0.0, 0.0, 0.0),
        padding=0.01,
        edge_step_size=0.02,
    ):
        self._edge_step = float(edge_step_size)
        build = (add_arm, add_obstacles, padding)
        self._checkers = {
            False: self._make(*build, 0.0, None),
            True: self._make(*build, carried_radius, carried_offset)
            if carried_radius > 0
            else None,
        }
        self._checkers[True] = self._checkers[True] or self._checkers[False]
        self.config_checks = 0
        self.edge_checks = 0

    def _make(self, add_arm, add_obstacles, padding, radius, offset):
        builder = RobotDiagramBuilder(time_step=0.0)
        plant = builder.plant()
        arm, tool = add_arm(plant)
        obstacle_bodies = list(add_obstacles(plant))
        if radius > 0:
            # The load is a body of the arm's own instance, welded to the
            # end effector, so the checker counts it as part of the robot.
            load = plant.AddRigidBody(
                "carried_object",
                arm,
                SpatialInertia.SolidSphereWithMass(0.1, radius),
            )
            plant.WeldFrames(
                tool,
                load.body_frame(),
                RigidTransform(np.asarray(offset, float)),
            )
            plant.RegisterCollisionGeometry(
                load,
                RigidTransform(),
                Sphere(radius),
                "carried_object",
                CoulombFriction(0.5, 0.5),
            )
        plant.Finalize()
        checker = SceneGraphCollisionChecker(
            model=builder.Build(),
            robot_model_instances=[arm],
            edge_step_size=self._edge_step,
            env_collision_padding=padding,
            self_collision_padding=0.0,
        )
        bodies = [plant.get_body(b) for b in plant.GetBodyIndices(arm)]
        for i, a in enumerate(bodies):
            for b in bodies[i + 1 :]:
                checker.SetCollisionFilteredBetween(a, b, True)
        index = {int(b.index()): i for i, b in enumerate(obstacle_bodies)}
        return checker, index

    def config_free(self, q, carrying=False):
        checker, _ = self._checkers[bool(carrying)]
        self.config_checks += 1
        return bool(checker.CheckConfigCollisionFree(np.asarray(q, float)))

    def edge_free(self, q1, q2, carrying=False):
        checker, _ = self._checkers[bool(carrying)]
        q1, q2 = np.asarray(q1, float), np.asarray(q2, float)
        self.edge_checks += 1
        self.config_checks += 1 + int(
            np.ceil(np.linalg.norm(q2 - q1) / self._edge_step)
        )
        return bool(checker.CheckEdgeCollisionFree(q1, q2))

    def obstacle_distances(self, q, carrying=False, influence=0.5):
        """(num obstacles,) least distance from the robot to each obstacle
        (padding not subtracted; `influence` where farther), metres."""
        checker, index = self._checkers[bool(carrying)]
        clearance = checker.CalcRobotClearance(np.asarray(q, float), influence)
        out = np.full(len(index), float(influence))
        for other, distance in zip(
            clearance.other_indices(), clearance.distances(), strict=True
        ):
            i = index.get(int(other))
            if i is not None:
                out[i] = min(out[i], distance)
        return out


__all__ = ["ArmCollisionChecker"]
