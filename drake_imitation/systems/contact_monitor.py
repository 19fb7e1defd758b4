"""Logging where the arm touched what it should not: the static scene (the
table) or itself.

For a failed run's `failure_reason`: an arm whose hand drives into the
table, or whose links meet, fails for that reason, and the metrics should
say so. Independent of the controller and of the obstacles' clearance
(`ClearanceMonitor`), it samples SceneGraph's penetrations at `rate` and
keeps, per pair of bodies, the deepest (and when), in the Context.
"""

from pydrake.common.value import AbstractValue
from pydrake.geometry import QueryObject
from pydrake.systems.framework import LeafSystem

from drake_imitation.systems.context_log import ContextLog


class ContactMonitor(LeafSystem):
    """The deepest contact of each pair (arm body, static body) and (arm
    body, arm body) that SceneGraph's collision filters let through.

    .. pydrake_system::

        name: ContactMonitor
        input_ports:
        - geometry_query

    Args:
        plant: The world's MultibodyPlant (finalized).
        arm: The arm's model instance.
        rate: Samples per second.
    """

    def __init__(self, plant, arm, rate):
        LeafSystem.__init__(self)
        self._query = self.DeclareAbstractInputPort(
            "geometry_query", AbstractValue.Make(QueryObject())
        )
        self._plant = plant
        self._arm = {int(b) for b in plant.GetBodyIndices(arm)}
        self._deepest = ContextLog(self, "contacts", dict)  # per Context
        # Geometry -> (body name, on the arm, anchored), read once per
        # geometry: the geometries do not change during a simulation.
        self._bodies = {}
        self.DeclarePeriodicPublishEvent(1.0 / rate, 0.0, self._Sample)

    def _body(self, inspector, geometry):
        body = self._bodies.get(geometry)
        if body is None:
            b = self._plant.GetBodyFromFrameId(inspector.GetFrameId(geometry))
            body = self._bodies[geometry] = (
                b.name(),
                int(b.index()) in self._arm,
                self._plant.IsAnchored(b),
            )
        return body

    def _Sample(self, context):
        query = self._query.Eval(context)
        inspector = query.inspector()
        deepest = self._deepest.get(context)
        for pair in query.ComputePointPairPenetration():
            a, ours_a, anchored_a = self._body(inspector, pair.id_A)
            b, ours_b, anchored_b = self._body(inspector, pair.id_B)
            if not (ours_a or ours_b):
                continue
            if not (ours_a and ours_b) and not (anchored_a or anchored_b):
                continue  # a free object (the cup) is the task's to touch
            key = tuple(sorted((a, b)))
            depth = float(pair.depth)
            if depth > deepest.get(key, (0.0, 0.0))[0]:
                deepest[key] = (depth, context.get_time())

    def contacts(self, context):
        """{(body, body): (depth m, time s)} of the deepest contact of each
        pair so far, from `context` (the monitor's or its diagram's)."""
        return dict(self._deepest.get(self.GetMyContextFromRoot(context)))

    def worst(self, context):
        """((body, body), depth m, time s) of the deepest contact so far,
        or None."""
        contacts = self.contacts(context)
        if not contacts:
            return None
        pair = max(contacts, key=lambda k: contacts[k][0])
        return pair, *contacts[pair]


__all__ = ["ContactMonitor"]
