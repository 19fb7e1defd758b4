"""The marker recorder: a `Demonstration` from the tracker's outputs,
through the anthropomorphic arm model, with the ground truth beside it."""

import copy
import types

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.framework import LeafSystem

from drake_imitation.core.capture.compounds import (
    slerp,
)
from drake_imitation.core.capture.held_objects import (
    held_with_the_hand as _held_with_the_hand,
)
from drake_imitation.core.capture.kalman import rts_smooth
from drake_imitation.core.capture.tracking import (
    STATIC_PSD,
    STATIC_VELOCITY_STD,
)
from drake_imitation.core.demonstration import Demonstration
from drake_imitation.core.rotations import (
    geodesic_angle,
    matrix_to_quaternion,
)
from drake_imitation.errors import ImitationError
from drake_imitation.systems.camera import true_marker_poses
from drake_imitation.systems.context_log import ContextLog


class MarkerRecorder(LeafSystem):
    """Builds a `Demonstration` from the tracker, with ground truth beside.

    Samples at `rate` (like `DemonstrationRecorder`), once every arm
    compound and object has been seen: joint angles from the arm model
    (joint centres, the compounds' rotations), the end effector, the
    objects' positions, the gripper command; and the truth from the plant
    (joint positions, object positions, marker poses).

    Offline smoothing (`smooth`, the default): besides the samples, every
    camera frame's compound measurements are logged (`frame_rate`), and
    `demonstration()` replaces the tracker's causal Kalman estimates by
    Rauch-Tung-Striebel smoothed ones over the whole recording
    (`kalman.rts_smooth`, same motion model and measurements as the
    tracker's filters: `TrackedCompound.measurement`); a rotation not
    measured at a sample (compound hidden) is
    interpolated (slerp) between the frames that saw it before and after.
    The joint angles are then computed from the smoothed joint centres by
    a fresh copy of the arm model. A demonstration is recorded as a whole
    before it is learned from, so using the frames after each sample is
    fair; the online estimates stay available (`smooth=False`).

    .. pydrake_system::

        name: MarkerRecorder
        input_ports:
        - marker_poses
        - compound_poses
        - tracking_stats
        - gripper_command
        - arm_positions
        - object_positions
        - body_poses

    The last three are the ground truth (the same `arm_positions` and
    `object_positions` as `DemonstrationRecorder` takes, and the plant's
    `body_poses`); leave them unconnected if there is none (no accuracy).

    Args:
        arm_model: An `ArmModel` (shoulder position, lengths or
            calibration).
        object_names: Objects, in `object_positions` order; each must be a
            compound of the tracker's `MarkerSet`.
        rate: Samples per second.
        mounts: `add_markers_to_plant`'s result, for the true marker poses
            (or None).
        arm_compounds: Names of the upper arm, forearm and hand compounds.
        num_joints: Size of `arm_positions`.
        truth_kinematics: Something with `position(q)` giving the true end
            effector (e.g. `PlantKinematics`), or None.
        offset: Time (s) of the first sample. Drake applies the tracker's
            update due at t at the start of the step after t, after the
            publish events at t; sampling a little later (default 0.1 ms)
            lets each sample see the camera frame of the same instant
            instead of the one before (sample times that are multiples of
            the camera period; the lag of the truth is then 0.1 ms).
        frame_rate: The camera's frame rate, for the frame log (None: no
            log, no smoothing).
        smooth: Whether `demonstration()` and `accuracy()` smooth by
            default.
        acceleration_psd: q (m^2/s^3) of the smoother's motion model.
        static_compounds: Compounds that do not move (smoothed with the
            tracker's near-constant-position model).
    """

    def __init__(
        self,
        arm_model,
        object_names,
        rate,
        *,
        mounts=None,
        arm_compounds=("upper_arm", "forearm", "hand"),
        num_joints=7,
        truth_kinematics=None,
        offset=1e-4,
        frame_rate=None,
        smooth=True,
        acceleration_psd=0.5,
        static_compounds=(),
    ):
        LeafSystem.__init__(self)
        import copy

        self._arm_pristine = copy.deepcopy(arm_model)
        self._names = list(object_names)
        self._segments = tuple(arm_compounds)
        self._mounts = mounts
        self._truth_kinematics = truth_kinematics
        empty = AbstractValue.Make({})
        self._markers = self.DeclareAbstractInputPort("marker_poses", empty)
        self._compounds = self.DeclareAbstractInputPort("compound_poses", empty)
        self._stats = self.DeclareAbstractInputPort("tracking_stats", empty)
        self._grip = self.DeclareVectorInputPort("gripper_command", 1)
        self._q_true = self.DeclareVectorInputPort("arm_positions", num_joints)
        self._objects_true = self.DeclareVectorInputPort(
            "object_positions", 3 * len(self._names)
        )
        self._body_poses = self.DeclareAbstractInputPort(
            "body_poses", AbstractValue.Make([RigidTransform()])
        )
        self._offset = float(offset)
        self.DeclarePeriodicPublishEvent(1.0 / rate, self._offset, self._Sample)
        self._smooth = bool(smooth) and frame_rate is not None
        self._q = float(acceleration_psd)
        self._static = set(static_compounds)
        if frame_rate is not None:
            self.DeclarePeriodicPublishEvent(
                1.0 / frame_rate, self._offset, self._Frame
            )
        # Everything recorded, and the arm model's calibration, per Context.
        self._log = ContextLog(self, "capture log", self._empty_log)

    @property
    def mounts(self):
        """The marker mounts it takes the true marker poses from (or
        None)."""
        return self._mounts

    def _empty_log(self):
        return types.SimpleNamespace(
            samples=[],
            sample_rotations=[],
            frames=[],
            truth=[],
            marker_errors=[],
            single_marker_errors=[],
            last_stats={},
            arm=copy.deepcopy(self._arm_pristine),
        )

    def _log_of(self, context):
        """The log in `context` (the recorder's or its diagram's)."""
        return self._log.get(self.GetMyContextFromRoot(context))

    def _fresh_frame(self, context, stats):
        t = context.get_time()
        return (
            stats.get("frame_time") is not None
            and abs(stats["frame_time"] - t) <= self._offset + 1e-9
        )

    def _Frame(self, context):
        log = self._log.get(context)
        stats = self._stats.Eval(context)
        if not self._fresh_frame(context, stats):
            return
        t = float(stats["frame_time"])
        if log.frames and log.frames[-1][0] >= t:
            return
        entry = {}
        for n, c in self._compounds.Eval(context).items():
            m = c.measurement
            if m is not None and abs(m[0] - t) <= 1e-9:
                entry[n] = (
                    np.array(m[1]),
                    c.X_WS[:3, :3].copy() if c.seen else None,
                    np.array(m[2]),
                )
        log.frames.append((t, entry))

    def _Sample(self, context):
        log = self._log.get(context)
        compounds = self._compounds.Eval(context)
        stats = self._stats.Eval(context)
        log.last_stats = dict(stats)
        needed = list(self._segments) + self._names
        missing = [n for n in needed if n not in compounds]
        if missing:
            raise ImitationError(
                f"MarkerRecorder: the tracker has no compound {missing} "
                f"(it has {sorted(compounds)})"
            )
        if not all(compounds[n].initialized for n in needed):
            return
        upper, fore, hand = (compounds[n] for n in self._segments)
        q = log.arm.joint_angles(
            fore.position, hand.position, hand.X_WS[:3, :3], upper.X_WS[:3, :3]
        )
        ee = log.arm.end_effector(hand.position, hand.X_WS[:3, :3])
        rotation = log.arm.end_effector_rotation(hand.X_WS[:3, :3])
        objects = np.array([compounds[n].position for n in self._names])
        grip = (
            float(self._grip.Eval(context)[0])
            if self._grip.HasValue(context)
            else 0.0
        )
        t = context.get_time()
        log.samples.append((t, q, ee, objects, grip, rotation))
        log.sample_rotations.append(
            (
                stats.get("frame_time"),
                upper.X_WS[:3, :3].copy(),
                hand.X_WS[:3, :3].copy(),
            )
        )
        if self._q_true.HasValue(context):
            q_true = self._q_true.Eval(context).copy()
            ee_true = R_true = None
            if self._truth_kinematics is not None:
                ee_true = self._truth_kinematics.position(q_true).copy()
                R_true = self._truth_kinematics.rotation(q_true).copy()
            objects_true = (
                self._objects_true.Eval(context).reshape(-1, 3).copy()
                if self._objects_true.HasValue(context)
                else None
            )
            log.truth.append((t, q_true, ee_true, objects_true, R_true))
        if (
            self._mounts is not None
            and self._body_poses.HasValue(context)
            and self._fresh_frame(context, stats)
        ):
            truth = true_marker_poses(
                self._body_poses.Eval(context), self._mounts
            )
            for i, m in self._markers.Eval(context).items():
                if i in truth and getattr(m, "used", True):
                    log.marker_errors.append(
                        np.linalg.norm(m.X_WM[:3, 3] - truth[i][:3, 3])
                    )
                    single = m.X_WM if m.X_WM_single is None else m.X_WM_single
                    log.single_marker_errors.append(
                        np.linalg.norm(single[:3, 3] - truth[i][:3, 3])
                    )

    def num_samples(self, context):
        """Samples taken so far in `context`."""
        return len(self._log_of(context).samples)

    def _smoothed_samples(self, log):
        """The samples with smoothed positions (class docstring)."""
        times = np.array([f[0] for f in log.frames])
        index = {round(t * 1e6): k for k, t in enumerate(times)}
        smoothed = {}
        for n in list(self._segments) + self._names:
            z = np.full((len(times), 3), np.nan)
            R = np.tile(np.eye(3), (len(times), 1, 1))
            for k, (_, entry) in enumerate(log.frames):
                if n in entry:
                    z[k], R[k] = entry[n][0], entry[n][2]
            static = n in self._static
            smoothed[n], _ = rts_smooth(
                times,
                z,
                R,
                acceleration_psd=STATIC_PSD if static else self._q,
                initial_velocity_std=STATIC_VELOCITY_STD if static else 0.5,
            )
        upper_name, fore_name, hand_name = self._segments
        arm = copy.deepcopy(self._arm_pristine)
        out = []
        for sample, (frame_t, R_up, R_hand) in zip(
            log.samples, log.sample_rotations, strict=True
        ):
            t, grip = sample[0], sample[4]
            k = None if frame_t is None else index.get(round(frame_t * 1e6))
            if k is None or not all(
                np.isfinite(smoothed[n][k]).all() for n in smoothed
            ):
                out.append(sample)
                continue
            R_up = self._rotation_at(log, upper_name, k, R_up)
            R_hand = self._rotation_at(log, hand_name, k, R_hand)
            wrist = smoothed[hand_name][k]
            q = arm.joint_angles(smoothed[fore_name][k], wrist, R_hand, R_up)
            ee = arm.end_effector(wrist, R_hand)
            objects = np.array([smoothed[n][k] for n in self._names])
            rotation = arm.end_effector_rotation(R_hand)
            out.append((t, q, ee, objects, grip, rotation))
        return out

    def _rotation_at(self, log, name, k, fallback):
        """The compound's rotation at frame k: measured there, else slerped
        between the nearest frames before and after that saw it."""

        def measured(j):
            entry = log.frames[j][1]
            return name in entry and entry[name][1] is not None

        if measured(k):
            return log.frames[k][1][name][1]
        before = next((j for j in range(k - 1, -1, -1) if measured(j)), None)
        after = next(
            (j for j in range(k + 1, len(log.frames)) if measured(j)), None
        )
        if before is None or after is None:
            return fallback
        t0, t1, t = (log.frames[j][0] for j in (before, after, k))
        return slerp(
            log.frames[before][1][name][1],
            log.frames[after][1][name][1],
            (t - t0) / (t1 - t0),
        )

    def _estimates(self, log, smooth):
        smooth = self._smooth if smooth is None else bool(smooth)
        if smooth and log.frames:
            return _held_with_the_hand(self._smoothed_samples(log))
        return _held_with_the_hand(log.samples)

    def demonstration(self, context, smooth=None):
        """The estimated samples as a `Demonstration` (time from 0).

        Args:
            context: The recorder's Context or its diagram's.
            smooth: Smoothed (True) or the tracker's causal estimates
                (False); None: the recorder's `smooth` setting.
        """
        log = self._log_of(context)
        if len(log.samples) < 2:
            raise ImitationError(
                f"MarkerRecorder: {len(log.samples)} samples; the arm "
                "compounds or an object were never seen together"
            )
        t, q, ee, objects, grip, rotation = zip(
            *self._estimates(log, smooth), strict=True
        )
        objects = np.array(objects)
        return Demonstration(
            time=np.asarray(t) - t[0],
            end_effector=np.array(ee),
            objects={n: objects[:, i] for i, n in enumerate(self._names)},
            joints=np.array(q),
            gripper=np.clip(grip, 0.0, 1.0),
            orientation=matrix_to_quaternion(np.array(rotation)),
        )

    def accuracy(self, context, smooth=None):
        """Estimate vs ground truth so far.

        Args:
            context: The recorder's Context or its diagram's.
            smooth: As for `demonstration`.

        Returns:
            dict: marker_position_rmse_m (the tracker's estimate of every
            marker it used, X_WS X_SM of its compound's fit, in frames that
            coincided with a sample), single_marker_position_rmse_m (the
            same markers, each from its own corners alone),
            joint_angle_rmse_rad, end_effector_rmse_m,
            end_effector_rotation_rmse_deg (the tool frame's angle to the
            truth),
            object_position_rmse_m (of the demonstration's samples; each
            NaN without truth), compound_lost_fraction (name -> fraction of
            processed frames in which it was not seen, dropped frames
            included), frames, frames_dropped, unknown_markers,
            tracker_fps, smoothed.
        """
        log = self._log_of(context)
        out = {
            "marker_position_rmse_m": _rmse(log.marker_errors),
            "single_marker_position_rmse_m": _rmse(log.single_marker_errors),
        }
        truth = {s[0]: s for s in log.truth}
        dq, de, do, dr = [], [], [], []
        for t, q, ee, objects, _, R in self._estimates(log, smooth):
            if t not in truth:
                continue
            _, q_true, ee_true, objects_true, R_true = truth[t]
            dq.append(q - q_true)
            if ee_true is not None:
                de.append(np.linalg.norm(ee - ee_true))
                dr.append(np.degrees(geodesic_angle(R, R_true)))
            if objects_true is not None:
                do.extend(np.linalg.norm(objects - objects_true, axis=1))
        out["joint_angle_rmse_rad"] = (
            float(np.sqrt(np.mean(np.square(dq)))) if dq else float("nan")
        )
        out["end_effector_rmse_m"] = _rmse(de)
        out["end_effector_rotation_rmse_deg"] = _rmse(dr)
        out["object_position_rmse_m"] = _rmse(do)
        s = log.last_stats
        frames = max(1, s.get("frames", 0))
        out["compound_lost_fraction"] = {
            n: s.get("lost_" + n, 0) / frames
            for n in list(self._segments) + self._names
        }
        out["frames"] = s.get("frames", 0)
        out["frames_dropped"] = s.get("frames_dropped", 0)
        out["unknown_markers"] = s.get("unknown_markers", 0)
        busy = s.get("processing_s", 0.0)
        out["tracker_fps"] = s.get("frames", 0) / busy if busy else float("nan")
        out["smoothed"] = bool(
            (self._smooth if smooth is None else smooth) and log.frames
        )
        return out


def _rmse(errors):
    return (
        float(np.sqrt(np.mean(np.square(errors))))
        if len(errors)
        else float("nan")
    )
