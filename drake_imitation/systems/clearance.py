"""Measuring how close the robot came to the obstacles."""

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.geometry import QueryObject
from pydrake.systems.framework import LeafSystem

from drake_imitation.systems.context_log import ContextLog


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
        names = [body.name() for body in robot_bodies]
        # The smallest clearance seen per robot body, per Context.
        self._least = ContextLog(
            self, "least clearance", lambda: dict.fromkeys(names, np.inf)
        )
        self.DeclarePeriodicPublishEvent(1.0 / rate, 0.0, self._Sample)

    def _Sample(self, context):
        if not self._pairs:
            return
        query = self._query.Eval(context)
        least = self._least.get(context)
        for body, gid, obstacle in self._pairs:
            d = query.ComputeSignedDistancePairClosestPoints(
                gid, obstacle
            ).distance
            if d < least[body]:
                least[body] = d

    def per_body(self, context):
        """Smallest clearance seen per robot body so far in `context` (the
        monitor's or its diagram's; inf before any sample), metres."""
        return dict(self._least.get(self.GetMyContextFromRoot(context)))

    def min_clearance(self, context):
        """Smallest clearance of any monitored body so far (inf if there
        are no obstacles), metres."""
        return min(self.per_body(context).values(), default=np.inf)
