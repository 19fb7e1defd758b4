"""`PlanFollower`: plays a globally planned motion to the arm.

The global method (Sec. V-C) decides the whole sequence q_1..T before the
robot moves; during the run the arm follows it under the same joint-level
position control as the incremental controller, and the gripper closes
where the learned mean gripper command passes 0.5, as there.
"""

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem
from pydrake.trajectories import PiecewisePolynomial

from drake_imitation.errors import ImitationError


class PlanFollower(LeafSystem):
    """Desired joint state and gripper command along a planned motion.

    Outputs `desired_state` = [q(t), q'(t)] of a shape-preserving cubic
    through the plan's configurations (no overshoot between samples), held
    at the last configuration after the plan's end, and `gripper_command`
    1.0 where the planned gripper command is above 0.5, else 0.0.

    Args:
        times: (N,) increasing seconds.
        q: (N, m) planned configurations.
        gripper: (N,) planned gripper commands in [0, 1] (NaN: open).
    """

    def __init__(self, times, q, gripper):
        LeafSystem.__init__(self)
        times = np.asarray(times, dtype=float)
        q = np.asarray(q, dtype=float)
        if (
            times.ndim != 1
            or len(times) < 2
            or q.shape[0] != len(times)
            or np.any(np.diff(times) <= 0)
        ):
            raise ImitationError(
                "a plan needs >= 2 increasing times and one configuration "
                "per time"
            )
        m = q.shape[1]
        self._end = times[-1]
        self._q = PiecewisePolynomial.CubicShapePreserving(
            times, q.T, zero_end_point_derivatives=True
        )
        self._v = self._q.derivative(1)
        self._times = times
        self._closed = (
            np.nan_to_num(np.asarray(gripper, dtype=float)) > 0.5
        ).astype(float)
        self.DeclareVectorOutputPort(
            "desired_state", BasicVector(2 * m), self._CalcState
        )
        self.DeclareVectorOutputPort(
            "gripper_command", BasicVector(1), self._CalcGripper
        )

    def _CalcState(self, context, output):
        t = min(context.get_time(), self._end)
        v = (
            self._v.value(t).ravel()
            if t < self._end
            else (np.zeros(self._v.rows()))
        )
        output.SetFromVector(np.concatenate([self._q.value(t).ravel(), v]))

    def _CalcGripper(self, context, output):
        # Each planned command holds until the next time step.
        i = np.searchsorted(self._times, context.get_time(), side="right")
        output.SetAtIndex(0, self._closed[max(i - 1, 0)])


__all__ = ["PlanFollower"]
