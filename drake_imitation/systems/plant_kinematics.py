"""Kinematics of a frame on a Drake MultibodyPlant (the robot arm)."""

import numpy as np
from numpy.typing import ArrayLike
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import (
    BodyIndex,
    Frame,
    JacobianWrtVariable,
)
from pydrake.systems.framework import Context

from drake_imitation.core.kernels import gradients_along_normals


class PlantKinematics:
    """End-effector position and translational Jacobian of a plant frame.

    The plant holds only the imitating arm (a controller plant, the usual
    Drake pattern), so q is exactly the arm's joint positions.

    Args:
        plant: A finalized MultibodyPlant.
        frame: A Frame of `plant` (the end effector, e.g. the tool frame).
        context: Optional plant context to work in; a new one by default.

    With its own Context (the default), the calls at one q share their
    work: the positions are set once, and the pose and each Jacobian are
    computed once (the inverse kinematics asks for the position, the
    rotation and both Jacobians at every iterate). A Context given here
    may be changed by others, so every call sets q in it again.
    """

    def __init__(
        self,
        plant: MultibodyPlant,
        frame: Frame,
        context: Context | None = None,
    ) -> None:
        self.plant = plant
        self.frame = frame
        self._own_context = context is None
        self._context = context or plant.CreateDefaultContext()
        self._q = None  # the q set in the Context, with its own Context
        self._pose = None  # X_WE at that q, once computed
        self._translational = None  # J_v of `jacobian` at that q
        self.position_lower_limits = plant.GetPositionLowerLimits()
        self.position_upper_limits = plant.GetPositionUpperLimits()
        self.velocity_limits = plant.GetVelocityUpperLimits()
        self._world = plant.world_frame()
        self._origin = np.zeros(3)
        self._body_frames = {}
        # Body name -> its joint mask (1.0 where a position moves it), for
        # the bodies on the end effector's chain; the others by name.
        moved_by = _joints_moving_each_body(plant)
        on_chain = moved_by[frame.body().name()]
        self._masks = {
            name: mask
            for name, mask in moved_by.items()
            if np.all(mask <= on_chain)
        }
        self._branches = set(moved_by) - set(self._masks)
        self._mask_rows = ((), np.zeros((0, plant.num_positions())))
        self._end_effector = None  # `_end_effector_at`'s, at the last q

    @property
    def num_positions(self) -> int:
        return self.plant.num_positions()

    def _set(self, q):
        if self._own_context:
            q = np.array(q, dtype=float)
            kept = self._q
            if (
                kept is not None
                and kept.shape == q.shape
                and kept.tobytes() == q.tobytes()
            ):
                return  # the same q: what was computed at it holds
            self._q = q
        self.plant.SetPositions(self._context, q)
        self._end_effector = None
        self._pose = None
        self._translational = None

    def _X_WE(self):
        """The frame's world pose at the q set, as one (3, 4) [R p] array
        (one call to Drake)."""
        if self._pose is None:
            self._pose = self.frame.CalcPoseInWorld(
                self._context
            ).GetAsMatrix34()
        return self._pose

    def position(self, q: ArrayLike) -> np.ndarray:
        """World position (3,) of the frame's origin at configuration q."""
        self._set(q)
        return self._X_WE()[:, 3].copy()

    def pose(self, q: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """(p_WE (3,), R_WE (3, 3)): the frame's world position and
        rotation at configuration q, without the Jacobians."""
        self._set(q)
        X_WE = self._X_WE()
        return X_WE[:, 3].copy(), X_WE[:, :3].copy()

    def jacobian(self, q: ArrayLike) -> np.ndarray:
        """(3, m) translational Jacobian of the frame origin w.r.t. q."""
        self._set(q)
        if self._translational is None:
            self._translational = self._jacobian()
        return self._translational.copy()

    def position_and_jacobian(self, q):
        """Both at once, setting q once (what a controller update needs).
        Also keeps the frame's spatial Jacobian at this q, which
        `distance_gradients` at the same q reuses."""
        q = np.array(q, dtype=float)
        self._set(q)
        spatial = self.plant.CalcJacobianSpatialVelocity(
            self._context,
            JacobianWrtVariable.kQDot,
            self.frame,
            self._origin,
            self._world,
            self._world,
        )
        # Writable C-ordered copies (Drake's are read-only, column-major):
        # the compiled functions have one signature. The angular part is
        # copied only when `distance_gradients` needs it, the rotation
        # only when asked.
        X_WE = self._X_WE()
        p_WE = X_WE[:, 3].copy()
        J_v = np.ascontiguousarray(spatial[3:])
        self._end_effector = (q, p_WE, J_v, spatial, X_WE)
        return p_WE, J_v

    def pose_and_jacobians(self, q):
        """(p_WE (3,), J_v (3, m), R_WE (3, 3), J_w (3, m)): the frame's
        world position, translational Jacobian, rotation and angular
        Jacobian at q, setting q once (what a controller update with
        orientation tracks needs). Keeps the spatial Jacobian, like
        `position_and_jacobian`."""
        p_WE, J_v = self.position_and_jacobian(q)
        _, _, _, spatial, X_WE = self._end_effector
        return (
            p_WE,
            J_v,
            np.ascontiguousarray(X_WE[:, :3]),
            np.ascontiguousarray(spatial[:3]),
        )

    def _end_effector_at(self, q):
        """The kept (q, p_WE, J_v, spatial J, X_WE as a (3, 4) [R p]),
        computed at q unless
        the last call was at exactly this q."""
        q = np.asarray(q, dtype=float)
        cached = self._end_effector
        if (
            cached is None
            or cached[0].shape != q.shape
            or cached[0].tobytes() != q.tobytes()
        ):
            self.position_and_jacobian(q)
        return self._end_effector

    def rotation_and_angular_jacobian(self, q):
        """(R_WE (3, 3), J_w (3, m)): the frame's world rotation and its
        angular velocity per q-dot, at q. After `position_and_jacobian(q)`
        at the same q (a controller update) it reuses that call's work."""
        _, _, _, spatial, X_WE = self._end_effector_at(q)
        return (
            np.ascontiguousarray(X_WE[:, :3]),
            np.ascontiguousarray(spatial[:3]),
        )

    def rotation(self, q: ArrayLike) -> np.ndarray:
        """(3, 3) world rotation R_WE of the frame at configuration q."""
        return self.rotation_and_angular_jacobian(q)[0]

    def angular_jacobian(self, q: ArrayLike) -> np.ndarray:
        """(3, m) angular Jacobian J_w of the frame w.r.t. q-dot, at q."""
        return self.rotation_and_angular_jacobian(q)[1]

    def distance_gradients(self, q, bodies, points, normals):
        """(k, m) gradients n_i^T J_i(q) of k points' distances along their
        normals, at configuration q.

        Point i is fixed to body `bodies[i]` and at `points[i]` in world at
        q. A controller update calls `position_and_jacobian(q)` first, and
        this reuses that call's spatial Jacobian; at another q it computes
        one. All k come from the end-effector frame's spatial Jacobian,
        without a Jacobian call per body: joint j moves every body after it
        by one twist, so its column for point P is the end effector's
        v_j + w_j x (p_P - p_E), in the columns of the joints that move P's
        body, and zero in the others. That needs a serial chain: every joint
        that moves a body also moves the end effector.

        Args:
            q: (m,) the configuration.
            bodies: k names of bodies of the arm.
            points: (k, 3) world positions, metres.
            normals: (k, 3) unit directions in world.

        Raises:
            ValueError: for a body that a joint moves which does not move
                the end effector (a branch off the chain).
        """
        _, p_WE, J_v, spatial, _ = self._end_effector_at(q)
        bodies = tuple(bodies)
        if bodies != self._mask_rows[0]:  # else the last call's masks
            self._mask_rows = (
                bodies,
                np.array([self._joint_mask(body) for body in bodies]),
            )
        points = np.ascontiguousarray(points, dtype=float)
        normals = np.ascontiguousarray(normals, dtype=float)
        if points.shape != (len(bodies), 3) or normals.shape != points.shape:
            raise ValueError(
                f"distance_gradients: {len(bodies)} bodies need points and "
                f"normals of shape ({len(bodies)}, 3), got {points.shape} "
                f"and {normals.shape}"
            )
        return gradients_along_normals(
            p_WE,
            J_v,
            np.ascontiguousarray(spatial[:3]),
            points,
            normals,
            self._mask_rows[1],
        )

    def _joint_mask(self, body):
        mask = self._masks.get(body)
        if mask is not None:
            return mask
        if body in self._branches:
            raise ValueError(
                f"{body!r} is moved by joints that do not move the end "
                f"effector {self.frame.name()!r}: distance_gradients needs "
                "a serial chain"
            )
        raise ValueError(f"{body!r} is not a body of the arm")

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
            self._context,
            JacobianWrtVariable.kQDot,
            frame,
            np.asarray(point_in_body, dtype=float),
            self._world,
            self._world,
        )

    def _jacobian(self):
        return self.plant.CalcJacobianTranslationalVelocity(
            self._context,
            JacobianWrtVariable.kQDot,
            self.frame,
            self._origin,
            self._world,
            self._world,
        )


def _joints_moving_each_body(plant):
    """Body name -> (num_positions,) 1.0 where a position moves that body
    (its joint or a joint between it and the world), else 0.0."""
    parent_joint = {}
    for index in plant.GetJointIndices():  # removed joints have none
        joint = plant.get_joint(index)
        parent_joint[joint.child_body().index()] = joint
    masks = {}
    for index in range(plant.num_bodies()):
        body = plant.get_body(BodyIndex(index))
        mask = np.zeros(plant.num_positions())
        joint = parent_joint.get(body.index())
        while joint is not None:
            start = joint.position_start()
            mask[start : start + joint.num_positions()] = 1.0
            joint = parent_joint.get(joint.parent_body().index())
        masks[body.name()] = mask
    return masks
