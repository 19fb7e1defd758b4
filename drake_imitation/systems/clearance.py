"""Measuring how close the robot came to the obstacles."""

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.geometry import QueryObject
from pydrake.systems.framework import LeafSystem


class ClearanceMonitor(LeafSystem):
    """Logs the smallest signed distance of each robot body to any obstacle.

    .. pydrake_system::

        name: ClearanceMonitor
        input_ports:
        - geometry_query

    Every collision geometry of the robot (and of the objects it can carry)
    against every obstacle geometry, exact per pair (SceneGraph's signed
    distance), sampled at `rate`; negative is penetration. Independent of
    the controller, so the metric is measured, not planned.

    Args:
        plant: The world's MultibodyPlant (finalized).
        robot_bodies: Bodies of the arm and the objects it can carry.
        obstacle_geometries: GeometryIds of the obstacles.
        rate: Samples per second.
    """

    def __init__(self, plant, robot_bodies, obstacle_geometries, rate):
        LeafSystem.__init__(self)
        self._query = self.DeclareAbstractInputPort(
            "geometry_query", AbstractValue.Make(QueryObject())
        )
        self._pairs = [
            (body.name(), gid, obstacle)
            for body in robot_bodies
            for gid in plant.GetCollisionGeometriesForBody(body)
            for obstacle in obstacle_geometries
        ]
        self.per_body = {body.name(): np.inf for body in robot_bodies}
        """Smallest clearance seen per robot body, metres."""
        self.DeclarePeriodicPublishEvent(1.0 / rate, 0.0, self._Sample)

    def _Sample(self, context):
        if not self._pairs:
            return
        query = self._query.Eval(context)
        for body, gid, obstacle in self._pairs:
            d = query.ComputeSignedDistancePairClosestPoints(
                gid, obstacle
            ).distance
            if d < self.per_body[body]:
                self.per_body[body] = d

    def min_clearance(self):
        """Smallest clearance of any monitored body over the run (inf if
        there are no obstacles), metres."""
        return min(self.per_body.values(), default=np.inf)
