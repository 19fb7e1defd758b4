"""Capture of demonstrations from the simulated world (ground truth), and
of the frames' orientations the metrics need."""

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.framework import LeafSystem

from drake_imitation.core.demonstration import Demonstration
from drake_imitation.core.rotations import matrix_to_quaternion
from drake_imitation.systems.context_log import ContextLog


class DemonstrationRecorder(LeafSystem):
    """Samples the arm, its end effector's position and rotation, the
    objects' positions and rotations, and the gripper.

    The capture part of the pipeline, ground truth here: what the simulated
    plant knows, sampled at `rate` (the paper: 5 Hz). A marker-based capture
    replaces it by estimates from camera images.

    .. pydrake_system::

        name: DemonstrationRecorder
        input_ports:
        - arm_positions
        - object_positions
        - object_quaternions
        - gripper_command

    `object_quaternions` (4n, (w, x, y, z) per object) is optional: left
    unconnected, the demonstration records no object orientations.

    Args:
        kinematics: The arm's `PlantKinematics` (end-effector pose).
        object_names: names of the objects, in `object_positions` order.
        rate: samples per second.
    """

    def __init__(self, kinematics, object_names, rate):
        LeafSystem.__init__(self)
        self._kinematics = kinematics
        self._names = list(object_names)
        m = kinematics.num_positions
        self._q = self.DeclareVectorInputPort("arm_positions", m)
        self._objects = self.DeclareVectorInputPort(
            "object_positions", 3 * len(self._names)
        )
        self._quaternions = self.DeclareVectorInputPort(
            "object_quaternions", 4 * len(self._names)
        )
        self._grip = self.DeclareVectorInputPort("gripper_command", 1)
        self.DeclarePeriodicPublishEvent(1.0 / rate, 0.0, self._Sample)
        self._samples = ContextLog(self, "samples")  # per Context

    def _Sample(self, context):
        q = self._q.Eval(context)  # Eval's results are copies
        p_WE, R_WE = self._kinematics.pose(q)  # no Jacobian
        self._samples.get(context).append(
            (
                context.get_time(),
                q,
                p_WE,
                self._objects.Eval(context).reshape(-1, 3),
                float(self._grip.Eval(context)[0]),
                matrix_to_quaternion(R_WE),
                self._quaternions.Eval(context).reshape(-1, 4)
                if self._quaternions.HasValue(context)
                else None,
            )
        )

    def demonstration(self, context):
        """The samples so far in `context` (the recorder's or its
        diagram's) as a `Demonstration` (time from 0)."""
        samples = self._samples.get(self.GetMyContextFromRoot(context))
        t, q, ee, objects, grip, rotation, rotations = zip(
            *samples, strict=True
        )
        objects = np.array(objects)
        object_orientations = {}
        if all(r is not None for r in rotations):
            # A free body's state quaternion drifts off unit norm in a long
            # simulation (by about 1e-3 over seconds of contact).
            rotations = np.array(rotations)
            rotations /= np.linalg.norm(rotations, axis=2, keepdims=True)
            object_orientations = {
                n: rotations[:, i] for i, n in enumerate(self._names)
            }
        return Demonstration(
            time=np.asarray(t) - t[0],
            end_effector=np.array(ee),
            objects={n: objects[:, i] for i, n in enumerate(self._names)},
            joints=np.array(q),
            gripper=np.clip(grip, 0.0, 1.0),
            orientation=np.array(rotation),
            object_orientations=object_orientations,
        )


class FramePoseRecorder(LeafSystem):
    """Samples the world poses of named frames and what the gripper holds.

    The orientations the `DemonstrationRecorder`'s positions leave out: of
    the end effector (the tool's approach direction) and the objects (a
    carried cup's tilt), for the metrics.

    .. pydrake_system::

        name: FramePoseRecorder
        input_ports:
        - body_poses
        - held_objects

    Args:
        frames: list of (name, BodyIndex, X_BF: the frame's RigidTransform
            in that body).
        num_objects: Size of `held_objects`.
        rate: samples per second (and one at each `ForcedPublish`).
    """

    def __init__(self, frames, num_objects, rate):
        LeafSystem.__init__(self)
        self._frames = [(n, int(b), X) for n, b, X in frames]
        self._poses = self.DeclareAbstractInputPort(
            "body_poses", AbstractValue.Make([RigidTransform()])
        )
        self._held = self.DeclareVectorInputPort("held_objects", num_objects)
        self.DeclarePeriodicPublishEvent(1.0 / rate, 0.0, self._Sample)
        self.DeclareForcedPublishEvent(self._Sample)  # a sample on demand
        self._samples = ContextLog(self, "frame poses")  # per Context

    def _Sample(self, context):
        poses = self._poses.Eval(context)
        self._samples.get(context).append(
            (
                context.get_time(),
                [(poses[b] @ X).GetAsMatrix4() for _, b, X in self._frames],
                self._held.Eval(context).copy(),
            )
        )

    def samples(self, context):
        """(time (T,), mapping name -> (T, 4, 4) world poses, held (T, n))
        of the samples so far in `context` (the recorder's or its
        diagram's)."""
        samples = self._samples.get(self.GetMyContextFromRoot(context))
        if not samples:
            n = self._held.size()
            return (
                np.zeros(0),
                {name: np.zeros((0, 4, 4)) for name, _, _ in self._frames},
                np.zeros((0, n)),
            )
        t, poses, held = zip(*samples, strict=True)
        poses = np.array(poses)
        return (
            np.asarray(t),
            {name: poses[:, i] for i, (name, _, _) in enumerate(self._frames)},
            np.array(held),
        )
