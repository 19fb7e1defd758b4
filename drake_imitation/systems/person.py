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
        self._q, self._grip = person_trajectories(time, joints, gripper)
        self._v = self._q.derivative(1)
        m = self._q.rows()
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


def person_trajectories(time, joints, gripper):
    """The person's motion as trajectories of time: the joint positions
    (a shape-preserving cubic through the planned samples, at rest at both
    ends) and the hand command (each sample held from its own time on).

    Args: as `SimulatedDemonstrator`.

    Returns:
        (joints, gripper) `PiecewisePolynomial`s, (m, 1) and (1, 1) valued.
    """
    time = np.asarray(time, dtype=float)
    joints = np.asarray(joints, dtype=float)
    q = PiecewisePolynomial.CubicShapePreserving(
        time, joints.T, zero_end_point_derivatives=True
    )
    # A zero-order hold holds sample i on [t_i, t_i+1): repeat the last
    # sample one second on so that it is held from its own time on.
    gripper = np.asarray(gripper, dtype=float)
    grip = PiecewisePolynomial.ZeroOrderHold(
        np.append(time, time[-1] + 1.0),
        np.append(gripper, gripper[-1])[None, :],
    )
    return q, grip
