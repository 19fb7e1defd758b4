"""The relation-model controller: the incremental reproduction as a system."""

import time

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem

from drake_imitation.core.kernels import quaternion_matrices
from drake_imitation.core.obstacles import ClearanceConstraints
from drake_imitation.systems.context_log import ContextLog


class RelationController(LeafSystem):
    """Drives an arm by the learned relations (Eq. 10-16), periodically.

    .. pydrake_system::

        name: RelationController
        input_ports:
        - arm_positions
        - object_positions
        - object_quaternions
        - held_objects
        - obstacle_constraints
        output_ports:
        - desired_state
        - gripper_command

    `arm_positions` (m) are the measured joint positions q_t;
    `object_positions` (3n) the objects' positions x_i(t) stacked in
    `policy.relation_names` order; `object_quaternions` (4n) their
    rotations as quaternions (w, x, y, z), read only for orientation tracks
    relative to an object; `held_objects` (n) 1.0 for an object the
    gripper holds; `obstacle_constraints` an `obstacles.ClearanceConstraints`
    (whole-body closest points, from the `ObstacleConstraintSource`; a list
    of `obstacles.ClearanceConstraint` also does), each fused as the
    Gaussian of Eq. 17-18 on its point's distance to the obstacle only,
    through the distance's gradient n^T J at the measured q (the points are
    where the arm is at the update). With the policy's orientation tracks
    the end effector's rotation and angular Jacobian join the step (the
    angular rows of the fusion).

    At every update (rate `update_rate`) the controller takes one
    `IncrementalPolicy` step towards the learned Gaussians at t + period
    and holds the result: `desired_state` = [q_hat, (q_hat - q_prev) /
    period] for joint-level position control, `gripper_command` 1.0 where
    the learned mean gripper command passes 0.5 (closed), else 0.0. Both
    outputs are the controller's discrete states (the first and second),
    output as they are: the plant reads them without a Python call.

    Args:
        policy: An `IncrementalPolicy`.
        kinematics: The arm's `PlantKinematics` (a controller plant).
        update_rate: Hz.
        obstacles: `Obstacle`s acting on the end effector (Eq. 17-18).
    """

    def __init__(self, policy, kinematics, *, update_rate, obstacles=()):
        LeafSystem.__init__(self)
        m, n = policy.num_positions, len(policy.relation_names)
        self._policy = policy
        self._kinematics = kinematics
        self._period = 1.0 / update_rate
        self._obstacles = tuple(obstacles)
        self._q = self.DeclareVectorInputPort("arm_positions", m)
        self._objects = self.DeclareVectorInputPort("object_positions", 3 * n)
        self._quaternions = self.DeclareVectorInputPort(
            "object_quaternions", 4 * n
        )
        # Whether any orientation track is relative to an object's frame.
        self._object_frames = any(
            name != "world" for name in policy.orientation_names
        )
        self._held = self.DeclareVectorInputPort("held_objects", n)
        self._clearances = self.DeclareAbstractInputPort(
            "obstacle_constraints", AbstractValue.Make(ClearanceConstraints())
        )
        # The outputs are the state itself (state output ports, computed
        # without a Python call): [q_hat, q_hat velocity] and the command.
        self._desired = self.DeclareDiscreteState(2 * m)
        self._grip = self.DeclareDiscreteState(1)
        self.DeclareInitializationDiscreteUpdateEvent(self._Initialize)
        self.DeclarePeriodicDiscreteUpdateEvent(self._period, 0.0, self._Update)
        self.DeclareStateOutputPort("desired_state", self._desired)
        self.DeclareStateOutputPort("gripper_command", self._grip)
        # Per Context: (time, measured q, q_hat, wall-clock seconds) of
        # every update (`commands`, and `update_seconds`: instrumentation).
        self._log = ContextLog(self, "updates")

    def _Initialize(self, context, discrete_state):
        m = self._policy.num_positions
        x = np.zeros(2 * m)
        x[:m] = self._q.Eval(context)
        discrete_state.get_mutable_vector(self._desired).SetFromVector(x)
        discrete_state.get_mutable_vector(self._grip).SetFromVector([0.0])

    def _Update(self, context, discrete_state):
        start = time.perf_counter()
        t = context.get_time()
        policy = self._policy
        q = self._q.Eval(context)  # Drake's copy: kept in the log as is
        kinematics = self._kinematics
        turning = {}
        if policy.orientation_names:
            x_E, J, R_WE, J_w = kinematics.pose_and_jacobians(q)
            turning = {"rotation": R_WE, "angular_jacobian": J_w}
            if self._object_frames:
                turning["object_rotations"] = quaternion_matrices(
                    self._quaternions.Eval(context).reshape(-1, 4)
                )
        else:
            x_E, J = kinematics.position_and_jacobian(q)
        q_next, _, grip = policy.step(
            t + self._period,
            q,
            x_E,
            J,
            self._objects.Eval(context).reshape(-1, 3),
            self._obstacles,
            dt=self._period,
            attached=self._held.Eval(context) > 0.5,
            covariance=False,
            distance_constraints=_distance_constraints(
                kinematics, q, self._clearances.Eval(context)
            ),
            **turning,
        )
        m = policy.num_positions
        x = discrete_state.get_mutable_value(self._desired)
        x[m:] = (q_next - x[:m]) / self._period
        x[:m] = q_next
        discrete_state.get_mutable_value(self._grip)[0] = (
            1.0 if grip is not None and grip >= 0.5 else 0.0
        )
        log = self._log.get(context)
        log.append((t, q, q_next, time.perf_counter() - start))

    def commands(self, context):
        """(times (N,), measured q (N, m), commanded q_hat (N, m)) of every
        update so far in `context` (the controller's or its diagram's)."""
        log = self._log.get(self.GetMyContextFromRoot(context))
        if not log:
            m = self._policy.num_positions
            return np.zeros(0), np.zeros((0, m)), np.zeros((0, m))
        times, measured, commanded, _ = zip(*log, strict=True)
        return np.array(times), np.array(measured), np.array(commanded)

    def update_seconds(self, context):
        """Wall-clock seconds of every update so far in `context` (the
        controller's or its diagram's): instrumentation, not state."""
        log = self._log.get(self.GetMyContextFromRoot(context))
        return [seconds for _, _, _, seconds in log]


def _distance_constraints(kinematics, q, clearances):
    """(gradients (k, m), wanted distance changes (k,), variances (k,)) of
    the clearance constraints (Eq. 17-18), in input order, for
    `IncrementalPolicy.step`, or None without constraints.

    A constraint acts on its point's distance to the obstacle only, as a
    potential field does: the distance's gradient is n^T J, and it asks for
    a change of (alpha - d) along n, leaving the motion across n to the task
    (the closest point is not a point of the task; an isotropic Gaussian on
    it would also hold it still across n, and on a round sponge turn the
    wrist for nothing). All at once: the gradients from the end effector's
    Jacobian (`PlantKinematics.distance_gradients`), the Gaussians
    vectorised.
    """
    if not len(clearances):
        return None
    if not isinstance(clearances, ClearanceConstraints):
        clearances = ClearanceConstraints.of(clearances)
    pushes, variances = clearances.distance_gaussians()
    gradients = kinematics.distance_gradients(
        q, clearances.bodies, clearances.points, clearances.normals
    )
    return gradients, pushes, variances
