"""Kinematics an imitator offers to the reproduction: where its end effector
is and how it moves with the joints (the `Kinematics` protocol). Pure
numpy; the Drake one is `systems.plant_kinematics.PlantKinematics`.
"""

from typing import Protocol

import numpy as np
from numpy.typing import ArrayLike


class Kinematics(Protocol):
    """What `reproduce` and `IncrementalPolicy` need of an imitator.

    Optionally also `position_lower_limits`, `position_upper_limits` and
    `velocity_limits`, each (m,).
    """

    @property
    def num_positions(self) -> int:
        """m, the number of joints."""

    def position(self, q: ArrayLike) -> np.ndarray:
        """(3,) end-effector position at configuration q."""

    def jacobian(self, q: ArrayLike) -> np.ndarray:
        """(3, m) translational Jacobian of the end effector at q."""


class PointKinematics:
    """A free point: q is the end-effector position itself, J = identity.

    The imitator of the paper's equations stripped of an arm: useful to
    study the relations alone and to test the reproduction without Drake.

    Args:
        dim: Dimension of the point (3 for positions in space).
    """

    def __init__(self, dim: int = 3) -> None:
        self.dim = int(dim)
        self.position_lower_limits = np.full(self.dim, -np.inf)
        self.position_upper_limits = np.full(self.dim, np.inf)
        self.velocity_limits = np.full(self.dim, np.inf)

    @property
    def num_positions(self) -> int:
        return self.dim

    def position(self, q: ArrayLike) -> np.ndarray:
        """End-effector position (dim,) at configuration q."""
        return np.array(q, dtype=float)

    def jacobian(self, q: ArrayLike) -> np.ndarray:
        """(dim, dim) identity."""
        return np.eye(self.dim)
