"""Kinematics of a frame on a Drake MultibodyPlant (the robot arm)."""

import numpy as np
from pydrake.multibody.tree import JacobianWrtVariable


class PlantKinematics:
    """End-effector position and translational Jacobian of a plant frame.

    The plant holds only the imitating arm (a controller plant, the usual
    Drake pattern), so q is exactly the arm's joint positions.

    Args:
        plant: A finalized MultibodyPlant.
        frame: A Frame of `plant` (the end effector, e.g. the tool frame).
        context: Optional plant context to work in; a new one by default.
    """

    def __init__(self, plant, frame, context=None):
        self.plant = plant
        self.frame = frame
        self._context = context or plant.CreateDefaultContext()
        self.position_lower_limits = plant.GetPositionLowerLimits()
        self.position_upper_limits = plant.GetPositionUpperLimits()
        self.velocity_limits = plant.GetVelocityUpperLimits()
        self._world = plant.world_frame()
        self._origin = np.zeros(3)
        self._body_frames = {}

    @property
    def num_positions(self):
        return self.plant.num_positions()

    def _set(self, q):
        self.plant.SetPositions(self._context, q)

    def position(self, q):
        """World position (3,) of the frame's origin at configuration q."""
        self._set(q)
        return self.frame.CalcPoseInWorld(self._context).translation()

    def jacobian(self, q):
        """(3, m) translational Jacobian of the frame origin w.r.t. q."""
        self._set(q)
        return self._jacobian()

    def position_and_jacobian(self, q):
        """Both at once, setting q once (what a controller update needs)."""
        self._set(q)
        return (self.frame.CalcPoseInWorld(self._context).translation(),
                self._jacobian())

    def point_jacobian(self, body, point_in_body):
        """(3, m) translational Jacobian of a point fixed to a body, at the
        q of the last `position`/`jacobian`/`position_and_jacobian` call.

        Args:
            body: Name of a body of the arm.
            point_in_body: (3,) the point in that body's frame.
        """
        frame = self._body_frames.get(body)
        if frame is None:
            frame = self.plant.GetBodyByName(body).body_frame()
            self._body_frames[body] = frame
        return self.plant.CalcJacobianTranslationalVelocity(
            self._context, JacobianWrtVariable.kQDot, frame,
            np.asarray(point_in_body, dtype=float), self._world, self._world,
        )

    def _jacobian(self):
        return self.plant.CalcJacobianTranslationalVelocity(
            self._context, JacobianWrtVariable.kQDot, self.frame,
            self._origin, self._world, self._world,
        )
