"""Object positions read off the plant, as one vector."""

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.framework import BasicVector, LeafSystem


class BodyPositions(LeafSystem):
    """Stacks the world positions of some bodies' origins.

    .. pydrake_system::

        name: BodyPositions
        input_ports:
        - body_poses
        output_ports:
        - positions

    Args:
        bodies: BodyIndex of each body, in output order.
    """

    def __init__(self, bodies):
        LeafSystem.__init__(self)
        self._bodies = [int(b) for b in bodies]
        self._poses = self.DeclareAbstractInputPort(
            "body_poses", AbstractValue.Make([RigidTransform()]))
        self.DeclareVectorOutputPort(
            "positions", BasicVector(3 * len(self._bodies)), self._Calc)

    def _Calc(self, context, output):
        poses = self._poses.Eval(context)
        output.SetFromVector(np.concatenate(
            [poses[b].translation() for b in self._bodies]))
