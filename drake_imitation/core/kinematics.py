"""Kinematics an imitator offers to the reproduction: where its end effector
is and how it moves with the joints. Pure numpy; the Drake one lives in
`plant_kinematics.py`.
"""

import numpy as np


class PointKinematics:
    """A free point: q is the end-effector position itself, J = identity.

    The imitator of the paper's equations stripped of an arm: useful to
    study the relations alone and to test the reproduction without Drake.

    Args:
        dim: Dimension of the point (3 for positions in space).
    """

    def __init__(self, dim=3):
        self.dim = int(dim)
        self.position_lower_limits = np.full(self.dim, -np.inf)
        self.position_upper_limits = np.full(self.dim, np.inf)
        self.velocity_limits = np.full(self.dim, np.inf)

    @property
    def num_positions(self):
        return self.dim

    def position(self, q):
        """End-effector position (dim,) at configuration q."""
        return np.array(q, dtype=float)

    def jacobian(self, q):
        """(dim, dim) identity."""
        return np.eye(self.dim)
