"""When the gripper holds an object, as a Drake system.

The grasp rule: an object is grasped when the gripper command closes
(crosses 0.5 upwards) while the object's origin is within `reach` of the end
effector; it is held while the command stays closed; it is released when
the command opens, and dropped if it is ever pulled more than
`break_distance` away. A held object is pulled onto the end effector by a
stiff spring-damper, with the object's weight carried and the reaction
acting on the hand, like a firm grip of fingers that are not simulated
themselves. The grip keeps the object's orientation as it was when grasped,
as a person keeps a cup upright whatever the wrist does (the arms' wrists
are not asked to, since only positions are learned).
"""

import numpy as np
from pydrake.common.eigen_geometry import Quaternion
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.math import SpatialForce, SpatialVelocity
from pydrake.multibody.plant import ExternallyAppliedSpatialForce
from pydrake.systems.framework import BasicVector, LeafSystem

# Discrete state layout.
_HELD, _GRASPS, _DROPS, _PREVIOUS, _QUAT = 0, 1, 2, 3, slice(4, 8)


class GraspLatch(LeafSystem):
    """Holds objects in the gripper by the grasp rule above.

    .. pydrake_system::

        name: GraspLatch
        input_ports:
        - body_poses
        - body_spatial_velocities
        - gripper_command
        output_ports:
        - spatial_forces
        - held_objects

    `held_objects` has one entry per object (in the given order), 1.0 for
    the object held. The state counts grasps and drops (see `grasps`,
    `drops`).

    Args:
        hand_body: BodyIndex of the body the end-effector frame is fixed to.
        X_HT: RigidTransform of the end-effector frame in that body.
        objects: list of (BodyIndex, mass in kg, graspable bool), in the
            order of the relations.
        config: a `scenario.GraspConfig`.
        gravity: (3,) gravity vector, m/s^2 (the held object's weight is
            carried by the grip).
        update_period: seconds between evaluations of the grasp rule.
    """

    def __init__(
        self, hand_body, X_HT, objects, config, gravity, update_period=0.005
    ):
        LeafSystem.__init__(self)
        self._hand = hand_body
        self._X_HT = X_HT
        self._objects = list(objects)
        self._config = config
        self._gravity = np.asarray(gravity, dtype=float)
        self._grasped = (None, None)  # (state quaternion, its R_WC)
        self._poses = self.DeclareAbstractInputPort(
            "body_poses", AbstractValue.Make([RigidTransform()])
        )
        self._velocities = self.DeclareAbstractInputPort(
            "body_spatial_velocities", AbstractValue.Make([SpatialVelocity()])
        )
        self._command = self.DeclareVectorInputPort("gripper_command", 1)
        initial = np.zeros(8)
        initial[_HELD] = -1.0
        initial[_QUAT] = [1.0, 0.0, 0.0, 0.0]
        self._state = self.DeclareDiscreteState(initial)
        self.DeclarePeriodicDiscreteUpdateEvent(
            update_period, 0.0, self._Update
        )
        self.DeclareAbstractOutputPort(
            "spatial_forces",
            lambda: AbstractValue.Make([ExternallyAppliedSpatialForce()]),
            self._CalcForces,
        )
        self.DeclareVectorOutputPort(
            "held_objects",
            BasicVector(len(self._objects)),
            self._CalcHeld,
            {self.discrete_state_ticket(self._state)},
        )

    def _tool_pose(self, poses):
        return poses[int(self._hand)] @ self._X_HT

    def _Update(self, context, discrete_state):
        x = context.get_discrete_state(self._state).get_value().copy()
        poses = self._poses.Eval(context)
        closed = self._command.Eval(context)[0] >= 0.5
        X_WT = self._tool_pose(poses)
        held = int(x[_HELD])
        if held >= 0:
            body = self._objects[held][0]
            gap = np.linalg.norm(
                poses[int(body)].translation() - X_WT.translation()
            )
            if not closed:
                held = -1
            elif gap > self._config.break_distance:
                held = -1
                x[_DROPS] += 1
        elif closed and x[_PREVIOUS] < 0.5:
            best = None
            for i, (body, _, graspable) in enumerate(self._objects):
                gap = np.linalg.norm(
                    poses[int(body)].translation() - X_WT.translation()
                )
                if (
                    graspable
                    and gap <= self._config.reach
                    and (best is None or gap < best[1])
                ):
                    best = (i, gap)
            if best is not None:
                held = best[0]
                x[_GRASPS] += 1
                x[_QUAT] = (
                    poses[int(self._objects[held][0])]
                    .rotation()
                    .ToQuaternion()
                    .wxyz()
                )
        x[_HELD] = held
        x[_PREVIOUS] = 1.0 if closed else 0.0
        discrete_state.get_mutable_vector(self._state).SetFromVector(x)

    def _CalcHeld(self, context, output):
        flags = np.zeros(len(self._objects))
        held = int(context.get_discrete_state(self._state).get_value()[_HELD])
        if held >= 0:
            flags[held] = 1.0
        output.SetFromVector(flags)

    def _CalcForces(self, context, output):
        x = context.get_discrete_state(self._state).get_value()
        held = int(x[_HELD])
        if held < 0:
            output.set_value([])
            return
        body, mass, _ = self._objects[held]
        c = self._config
        poses = self._poses.Eval(context)
        velocities = self._velocities.Eval(context)
        X_WH = poses[int(self._hand)]
        X_WT = X_WH @ self._X_HT
        X_WC = poses[int(body)]
        V_WH, V_WC = velocities[int(self._hand)], velocities[int(body)]
        p_WT, p_WC = X_WT.translation(), X_WC.translation()
        # The tool point's velocity: the hand's, shifted to it (this runs at
        # every plant step while holding; np.cross costs ~30 us here).
        v_WT = V_WH.Shift(p_WT - X_WH.translation()).translational()
        force = (
            c.stiffness * (p_WT - p_WC)
            + c.damping * (v_WT - V_WC.translational())
            - mass * self._gravity
        )
        error = self._grasped_rotation(x[_QUAT]) @ X_WC.rotation().inverse()
        angle_axis = error.ToAngleAxis()
        torque = (
            c.rotational_stiffness * angle_axis.angle() * angle_axis.axis()
            - c.rotational_damping * V_WC.rotational()
        )
        on_object = ExternallyAppliedSpatialForce()
        on_object.body_index = body
        on_object.p_BoBq_B = np.zeros(3)
        on_object.F_Bq_W = SpatialForce(torque, force)
        on_hand = ExternallyAppliedSpatialForce()
        on_hand.body_index = self._hand
        on_hand.p_BoBq_B = X_WH.inverse() @ p_WC
        on_hand.F_Bq_W = SpatialForce(-torque, -force)
        output.set_value([on_object, on_hand])

    def _grasped_rotation(self, wxyz):
        """R_WC the object had when grasped, from the state's quaternion
        (kept for the last one: it changes only at a grasp)."""
        key = tuple(wxyz)
        if self._grasped[0] != key:
            self._grasped = (
                key,
                RotationMatrix(Quaternion(wxyz / np.linalg.norm(wxyz))),
            )
        return self._grasped[1]

    def set_held(self, context, index):
        """Makes object `index` the held one in `context` (-1: none), as
        if it had been grasped there: to start a run, a test or a benchmark
        mid-carry. Counts no grasp.

        Raises:
            IndexError: for an index that is not an object's or -1.
        """
        if not -1 <= index < len(self._objects):
            raise IndexError(
                f"object {index} of {len(self._objects)} (or -1 for none)"
            )
        state = context.get_mutable_discrete_state(self._state)
        state.SetAtIndex(_HELD, float(index))

    def grasps(self, context):
        """Number of grasps so far in this system's `context`."""
        return int(context.get_discrete_state(self._state).get_value()[_GRASPS])

    def drops(self, context):
        """Number of times a held object was pulled out of the grip."""
        return int(context.get_discrete_state(self._state).get_value()[_DROPS])
