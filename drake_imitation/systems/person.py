"""The simulated person: a planned arm motion played as a Drake system."""

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem
from pydrake.trajectories import PiecewisePolynomial


class SimulatedDemonstrator(LeafSystem):
    """Plays a demonstrator's planned joint motion and hand command.

    .. pydrake_system::

        name: SimulatedDemonstrator
        output_ports:
        - desired_state
        - gripper_command

    Args:
        time: (N,) seconds.
        joints: (N, m) joint positions (e.g. from `inverse_kinematics`).
        gripper: (N,) hand command, 1 closed; held piecewise constant.
    """

    def __init__(self, time, joints, gripper):
        LeafSystem.__init__(self)
        time = np.asarray(time, dtype=float)
        joints = np.asarray(joints, dtype=float)
        self._q = PiecewisePolynomial.CubicShapePreserving(
            time, joints.T, zero_end_point_derivatives=True
        )
        self._v = self._q.derivative(1)
        # A zero-order hold holds sample i on [t_i, t_i+1): repeat the last
        # sample one second on so that it is held from its own time on.
        gripper = np.asarray(gripper, dtype=float)
        self._grip = PiecewisePolynomial.ZeroOrderHold(
            np.append(time, time[-1] + 1.0),
            np.append(gripper, gripper[-1])[None, :],
        )
        m = joints.shape[1]
        self.DeclareVectorOutputPort(
            "desired_state", BasicVector(2 * m), self._CalcState
        )
        self.DeclareVectorOutputPort(
            "gripper_command",
            BasicVector(1),
            lambda c, o: o.SetFromVector(self._grip.value(c.get_time())[0]),
        )

    def _CalcState(self, context, output):
        t = context.get_time()
        output.SetFromVector(
            np.concatenate([self._q.value(t)[:, 0], self._v.value(t)[:, 0]])
        )
