"""Demonstrations from a video of a person wearing the marker rig
(Sec. IV-A with a real camera): `capture_video`.

The camera stands still. Its pose comes from the world markers on the
table (`world_camera_pose`: each world marker's corners, the median over
the first frames that show it, fitted together to the markers' known
world poses); then the tracker of the simulated capture
(`tracking.CompoundTracker`, unchanged) runs on every frame, the
compounds' position measurements are smoothed over each segment
(`kalman.rts_smooth`, Rauch-Tung-Striebel, as `MarkerRecorder` does), the
rotations interpolated where a compound was hidden, and the arm model
(`arm_model.ArmModel`) turns the segments' poses into joint angles, the
end effector and its rotation, sampled at `rate`.

Segments: the whole video, the spans given as (start, end) times, or the
spans between the pauses where the hand rests (`find_pauses`: the
smoothed hand slower than `pause_speed` for at least `pause_s`). Each
segment is tracked afresh (objects may be moved during a pause).

The gripper (`gripper_from_annotations`, `derived_gripper`): from a file
of grasp and release times, or from the objects' own motion: an object
that moves away from where it rested was grasped when it started to move
with the hand near it, and released when it came to rest again.
"""

import dataclasses
import time
from pathlib import Path

import numpy as np

from drake_imitation.core.capture.arm_model import ArmModel
from drake_imitation.core.capture.compounds import invert, slerp
from drake_imitation.core.capture.held_objects import (
    held_with_the_hand,
)
from drake_imitation.core.capture.kalman import rts_smooth
from drake_imitation.core.capture.markers import MarkerDetector
from drake_imitation.core.capture.rig_file import ARM_SEGMENTS
from drake_imitation.core.capture.tracking import (
    STATIC_PSD,
    STATIC_VELOCITY_STD,
    CompoundTracker,
)
from drake_imitation.core.capture.video_frames import csv_rows
from drake_imitation.core.demonstration import Demonstration
from drake_imitation.core.rotations import matrix_to_quaternion
from drake_imitation.errors import CaptureError

#: The arm's joint chain for the tracker (child -> parent compound).
ARM_CHAIN = {"forearm": "upper_arm", "hand": "forearm"}
GRIPPER_MODES = ("derived", "annotations", "none")


@dataclasses.dataclass
class CaptureSettings:
    """How a video becomes demonstrations.

    Attributes:
        rate: Samples per second of the demonstrations (the paper: 5 Hz).
        segments: (start, end) video times (s) of the demonstrations; None:
            cut at pauses (`pauses` True) or the whole video.
        pauses: Cut the video where the hand rests.
        pause_speed: The hand rests below this speed, m/s.
        pause_s: ... for at least this long, s.
        min_segment_s: Spans between pauses shorter than this, or in which
            the hand moves less than `min_travel_m`, are no demonstration.
        min_travel_m: See `min_segment_s`.
        margin_s: Rest kept at each end of a segment cut at pauses, s.
        gripper: "derived" (from the objects' motion), "annotations"
            (`grasps`), or "none" (always open).
        grasps: The annotation CSV (`gripper_from_annotations`).
        world_frames: Frames (that show a world marker) whose corners give
            the camera's pose.
        acceleration_psd: q of the tracker's and the smoother's motion
            model, m^2/s^3.
    """

    rate: float = 5.0
    segments: list = None
    pauses: bool = True
    pause_speed: float = 0.03
    pause_s: float = 0.8
    min_segment_s: float = 1.5
    min_travel_m: float = 0.10
    margin_s: float = 0.3
    gripper: str = "derived"
    grasps: str = None
    world_frames: int = 30
    acceleration_psd: float = 0.5

    def __post_init__(self):
        if not self.rate > 0:
            raise CaptureError(f"rate must be > 0 Hz, got {self.rate}")
        for name in ("pause_speed", "pause_s", "min_segment_s"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise CaptureError(f"{name} must be > 0, got {value}")
        if self.gripper not in GRIPPER_MODES:
            raise CaptureError(
                f"gripper must be one of {GRIPPER_MODES}, got {self.gripper!r}"
            )
        if self.gripper == "annotations" and not self.grasps:
            raise CaptureError("gripper 'annotations' needs a grasps file")


@dataclasses.dataclass
class CaptureResult:
    """What `capture_video` found.

    Attributes:
        demonstrations: One `Demonstration` per segment, time from 0.
        segments: (start, end) video times (s) of each.
        report: JSON-ready dict: the camera pose, per segment its frames,
            lost frames and compounds' lost fractions, the processing speed.
    """

    demonstrations: list
    segments: list
    report: dict


def check_camera_fits(camera, video):
    """Raises unless the camera file's image size is the video's (naming
    both files)."""
    camera.check_image_size(
        video.width, video.height, f"the frames of {video.path}"
    )


def world_camera_pose(video, rig, K, D, *, max_frames=30, progress=None):
    """X_WC (4, 4) of the still camera from the rig's world markers.

    Each world marker's corners are the median over the first `max_frames`
    frames that show any world marker; all seen world markers' corners are
    then fitted together (`fit_compound_pose`) to their world poses.

    Returns:
        (X_WC, dict with marker_ids, frames, rms_px).

    Raises:
        CaptureError: No world marker in the video (naming the rig, the
            markers and the frames searched).
    """
    from drake_imitation.core.capture.compounds import fit_compound_pose

    world = rig.world
    detector = MarkerDetector(rig.marker_set.dictionary)
    corners, poses, used, last = {}, {}, 0, -1
    for k, _, pixels in video.frames():
        last = k
        if pixels is None:
            continue
        found = detector.detect(pixels, K, D, dict(world.lengths))
        if not found:
            continue
        for d in found:
            corners.setdefault(d.id, []).append(d.corners)
            poses.setdefault(d.id, []).append(d)
        used += 1
        if progress is not None:
            progress("camera pose", used, max_frames)
        if used >= max_frames:
            break
    if not corners:
        raise CaptureError(
            f"{rig.source}: world: markers {world.ids} never appear in "
            f"{video.path} (frames 0..{last}); the camera's pose needs one"
        )
    median = {i: np.median(np.array(c), axis=0) for i, c in corners.items()}
    starts = [
        d.X_CM @ invert(world.X_SM[i])
        for i, ds in poses.items()
        for d in ds[:1]
    ]
    starts += [
        d.X_CM_alternative @ invert(world.X_SM[i])
        for i, ds in poses.items()
        for d in ds[:1]
        if d.X_CM_alternative is not None
    ]
    fits = fit_compound_pose(world, median, K, D, starts)
    if not fits:
        raise CaptureError(
            f"{rig.source}: world: no camera pose fits markers "
            f"{sorted(median)} in {video.path} (frames 0..{last})"
        )
    X_CW = fits[0].X_CS
    return invert(X_CW), {
        "marker_ids": sorted(median),
        "frames": used,
        "rms_px": fits[0].rms_px,
    }


@dataclasses.dataclass
class FrameLog:
    """What the tracker measured in each frame of a span.

    Attributes:
        index: (n,) frame indices. times: (n,) s.
        z: name -> (n, 3) position measurements (NaN rows: none).
        R: name -> (n, 3, 3) their covariances.
        rotation: name -> (n, 3, 3) the compound's measured rotation (NaN
            where not seen).
        sightings: marker id -> (number of frames, first frame index).
        stats: The tracker's last stats dict.
        processing_s: Wall-clock seconds of tracking.
    """

    index: np.ndarray
    times: np.ndarray
    z: dict
    R: dict
    rotation: dict
    sightings: dict
    stats: dict
    processing_s: float


def track_frames(
    video, tracker, start=0, stop=None, *, progress=None, stage="tracking"
):
    """Runs a fresh `CompoundTracker` state over frames start..stop-1
    (`progress(stage, frames done, frames)` after each).

    Returns:
        A `FrameLog`.
    """
    state = tracker.initial_state()
    names = tracker.names
    index, times, sightings = [], [], {}
    z = {n: [] for n in names}
    R = {n: [] for n in names}
    rotation = {n: [] for n in names}
    nan3, nan33 = np.full(3, np.nan), np.full((3, 3), np.nan)
    stop = video.num_frames if stop is None else stop
    busy = 0.0
    for k, t, pixels in video.frames(start, stop):
        begin = time.perf_counter()
        tracker.process(
            state, np.zeros(0, np.uint8) if pixels is None else pixels, t
        )
        busy += time.perf_counter() - begin
        index.append(k)
        times.append(t)
        for i in state.markers:
            n, first = sightings.get(i, (0, k))
            sightings[i] = (n + 1, first)
        for n, c in tracker.compounds(state).items():
            m = c.measurement
            if m is not None and abs(m[0] - t) <= 1e-9:
                z[n].append(np.asarray(m[1], dtype=float))
                R[n].append(np.asarray(m[2], dtype=float))
            else:
                z[n].append(nan3)
                R[n].append(np.eye(3))
            rotation[n].append(
                c.X_WS[:3, :3].copy()
                if c.seen and m is not None and abs(m[0] - t) <= 1e-9
                else nan33
            )
        if progress is not None:
            progress(stage, k + 1 - start, stop - start)
    return FrameLog(
        index=np.array(index),
        times=np.array(times),
        z={n: np.array(v).reshape(-1, 3) for n, v in z.items()},
        R={n: np.array(v).reshape(-1, 3, 3) for n, v in R.items()},
        rotation={
            n: np.array(v).reshape(-1, 3, 3) for n, v in rotation.items()
        },
        sightings=sightings,
        stats=dict(state.stats),
        processing_s=busy,
    )


def smoothed_positions(log, static=(), acceleration_psd=0.5):
    """name -> (n, 3) RTS-smoothed positions of a `FrameLog` (NaN where a
    compound was never measured)."""
    out = {}
    for n, z in log.z.items():
        if not np.isfinite(z).any():
            out[n] = np.full_like(z, np.nan)
            continue
        s = n in static
        out[n], _ = rts_smooth(
            log.times,
            z,
            log.R[n],
            acceleration_psd=STATIC_PSD if s else acceleration_psd,
            initial_velocity_std=STATIC_VELOCITY_STD if s else 0.5,
        )
    return out


def rotation_at(times, rotations, t):
    """(3, 3) rotation at time t: slerped between the nearest measured
    frames before and after (held at the ends), or None if none was."""
    ok = np.isfinite(rotations[:, 0, 0])
    if not ok.any():
        return None
    k = np.flatnonzero(ok)
    j = int(np.searchsorted(times[k], t))
    if j == 0:
        return rotations[k[0]]
    if j >= len(k):
        return rotations[k[-1]]
    a, b = k[j - 1], k[j]
    return slerp(
        rotations[a], rotations[b], (t - times[a]) / (times[b] - times[a])
    )


def find_pauses(times, hand, *, speed=0.03, duration=0.8):
    """The (start, end) times where the hand rests: its speed (over 0.2 s)
    below `speed` m/s for at least `duration` s."""
    times = np.asarray(times, dtype=float)
    ok = np.isfinite(hand).all(axis=1)
    if ok.sum() < 2:
        return []
    t, p = times[ok], hand[ok]
    window = 0.2
    j = np.searchsorted(t, t + window)
    j = np.minimum(j, len(t) - 1)
    i = np.arange(len(t))
    span = np.maximum(t[j] - t[i], 1e-9)
    v = np.linalg.norm(p[j] - p[i], axis=1) / span
    still = v < speed
    pauses, k = [], 0
    while k < len(t):
        if not still[k]:
            k += 1
            continue
        e = k
        while e + 1 < len(t) and still[e + 1]:
            e += 1
        end = min(t[e] + window, t[-1])
        if end - t[k] >= duration:
            pauses.append((float(t[k]), float(end)))
        k = e + 1
    return pauses


def segments_between(pauses, t0, t1, *, margin=0.3):
    """The spans between pauses (and the video's ends), each reaching
    `margin` s (at most half the pause) into the pauses around it."""
    edges = [(t0, t0)] + list(pauses) + [(t1, t1)]
    out = []
    for (_, a), (b, _) in zip(edges[:-1], edges[1:], strict=True):
        if b <= a:
            continue
        out.append((a, b))
    widened = []
    for a, b in out:
        before = next((p for p in pauses if abs(p[1] - a) < 1e-9), None)
        after = next((p for p in pauses if abs(p[0] - b) < 1e-9), None)
        if before is not None:
            a = max(before[0], a - min(margin, 0.5 * (before[1] - before[0])))
        if after is not None:
            b = min(after[1], b + min(margin, 0.5 * (after[1] - after[0])))
        widened.append((float(a), float(b)))
    return widened


def read_grasp_annotations(path):
    """[(time s, "grasp" or "release")] of an annotation CSV with header
    `time_s,event` (video times), in time order.

    Raises:
        CaptureError: naming the file and the row.
    """
    path = Path(path)
    out = []
    for k, row in csv_rows(path, ("time_s", "event")):
        try:
            t, event = float(row[0]), row[1].strip()
        except (ValueError, IndexError):
            raise CaptureError(
                f"{path}: row {k}: expected 'time_s,event', got "
                f"{','.join(row)!r}"
            ) from None
        if event not in ("grasp", "release") or not np.isfinite(t):
            raise CaptureError(
                f"{path}: row {k}: event must be grasp or release at a "
                f"finite time, got {','.join(row)!r}"
            )
        if out and t <= out[-1][0]:
            raise CaptureError(f"{path}: row {k}: times must increase")
        out.append((t, event))
    return out


def gripper_from_annotations(events, times):
    """(n,) gripper (1 closed) at `times` from (time, event) pairs."""
    g = np.zeros(len(times))
    closed = 0.0
    k = 0
    for j, t in enumerate(times):
        while k < len(events) and events[k][0] <= t:
            closed = 1.0 if events[k][1] == "grasp" else 0.0
            k += 1
        g[j] = closed
    return g


#: `derived_gripper`: an object has moved when this far from where it
#: rested (m); it is moving above this speed (m/s); the hand must be this
#: near it when it starts to move (m); the hand carries it to its new place
#: while the cup it would hold is within this of there (m).
MOVED_M = 0.03
MOVING_SPEED = 0.04
NEAR_HAND_M = 0.10
PLACED_M = 0.02


def derived_gripper(times, hand, rotations, objects, movable):
    """(n,) gripper from the objects' own motion (module docstring).

    For each movable object: where it rests at the start and at the end
    (medians of the first and last 0.3 s). If it ends more than `MOVED_M`
    from where it began, it was grasped at the last sample before it left
    its start that it was slower than `MOVING_SPEED` (the hand within
    `NEAR_HAND_M` of it). From there it is where the hand would hold it
    (its offset at the grasp, in the hand's frame: `held_objects`); it was
    released at the last sample at which that held position is within
    `PLACED_M` of where it ends and the hand was slower than
    `MOVING_SPEED` (the hand rests while it lets go, then leaves). The
    object's own estimate decides the grasp (it is seen until the hand
    closes on it); the hand decides the release (the object's markers,
    hidden by the hand, lag behind).

    Args:
        times: (n,) s. hand: (n, 3) end effector (m). rotations: (n, 3, 3)
            its rotation. objects: name -> (n, 3) smoothed positions.
            movable: names that can be carried.
    """
    times = np.asarray(times, dtype=float)
    hand = np.asarray(hand, dtype=float)
    g = np.zeros(len(times))
    if len(times) < 3:
        return g
    hand_speed = np.zeros(len(times))
    hand_speed[1:-1] = np.linalg.norm(hand[2:] - hand[:-2], axis=1) / (
        times[2:] - times[:-2]
    )
    for name in movable:
        p = objects[name]
        if not np.isfinite(p).all():
            continue
        head = times <= times[0] + 0.3
        tail = times >= times[-1] - 0.3
        start, end = np.median(p[head], axis=0), np.median(p[tail], axis=0)
        if np.linalg.norm(end - start) < MOVED_M:
            continue
        speed = np.zeros(len(times))
        speed[1:-1] = np.linalg.norm(p[2:] - p[:-2], axis=1) / (
            times[2:] - times[:-2]
        )
        left = np.flatnonzero(np.linalg.norm(p - start, axis=1) > MOVED_M)
        k0 = int(left[0])
        while k0 > 0 and speed[k0] > MOVING_SPEED:
            k0 -= 1
        if np.linalg.norm(hand[k0] - p[k0]) > NEAR_HAND_M:
            continue  # moved, but not by this hand
        offset = rotations[k0].T @ (p[k0] - hand[k0])
        held = hand + np.einsum("nij,j->ni", rotations, offset)
        placed = np.flatnonzero(np.linalg.norm(held - end, axis=1) <= PLACED_M)
        placed = placed[placed > k0]
        still = placed[hand_speed[placed] < MOVING_SPEED]
        if still.size:
            placed = still  # the hand rests while it lets go
        k1 = int(placed[-1]) if placed.size else len(times) - 1
        g[k0 : k1 + 1] = 1.0
    return g


def at_rest(times, hand, gripper, objects, movable):
    """Places each carried object, before it is grasped and after it is
    let go, where it rests (in place, `objects` (n, 3) arrays edited).

    An object does not move unless it is carried: before the hand closes
    on it, it is where it rested at the segment's start (the median of its
    first 0.3 s, seen whole), after the hand opens, where it rests at the
    end (its last 0.3 s). Its own estimate in between the rest and the
    grasp is of a cup the closing hand hides (measured: 7-11 mm off at the
    grasp, where the relation to the hand matters most). An object that
    ends where it began, or that the hand is not near when it closes, is
    left as measured.
    """
    times = np.asarray(times, dtype=float)
    closed = np.flatnonzero(np.asarray(gripper) >= 0.5)
    if not closed.size:
        return
    first, last = int(closed[0]), int(closed[-1])
    head = times <= times[0] + 0.3
    tail = times >= times[-1] - 0.3
    for name in movable:
        p = objects[name]
        start, end = np.median(p[head], axis=0), np.median(p[tail], axis=0)
        if (
            np.linalg.norm(end - start) < MOVED_M
            or np.linalg.norm(hand[first] - start) > NEAR_HAND_M
        ):
            continue
        p[: first + 1] = start
        p[last + 1 :] = end


def demonstration_from_log(log, rig, settings, *, events=None):
    """One `Demonstration` (time from 0) from a segment's `FrameLog`.

    Raises:
        CaptureError: An arm compound or object was never seen in it.
    """
    static = set(rig.static_objects)
    smooth = smoothed_positions(log, static, settings.acceleration_psd)
    t0, t1 = float(log.times[0]), float(log.times[-1])
    for n in (*ARM_SEGMENTS, *rig.object_names):
        if not np.isfinite(smooth[n]).all():
            raise CaptureError(
                f"segment {t0:.2f}-{t1:.2f} s (frames {log.index[0]}.."
                f"{log.index[-1]}): {n} was never seen in it"
            )
    sample_t = np.arange(t0, t1 + 1e-9, 1.0 / settings.rate)

    def at(name, t):
        return np.array(
            [np.interp(t, log.times, smooth[name][:, j]) for j in range(3)]
        ).T

    shoulder = rig.shoulder
    if shoulder is None:
        shoulder = np.median(smooth["upper_arm"], axis=0)
    arm = ArmModel(
        shoulder,
        hand_length=rig.hand_length,
        calibration_frames=rig.calibration_frames,
        R_WB=rig.R_WB,
    )
    elbow, wrist = at("forearm", sample_t), at("hand", sample_t)
    objects = {n: at(n, sample_t) for n in rig.object_names}
    q, ee, rot = [], [], []
    for k, t in enumerate(sample_t):
        R_hand = rotation_at(log.times, log.rotation["hand"], t)
        R_up = rotation_at(log.times, log.rotation["upper_arm"], t)
        if R_hand is None:
            raise CaptureError(
                f"segment {t0:.2f}-{t1:.2f} s: the hand's rotation was "
                "never measured"
            )
        q.append(arm.joint_angles(elbow[k], wrist[k], R_hand, R_up))
        ee.append(arm.end_effector(wrist[k], R_hand))
        rot.append(arm.end_effector_rotation(R_hand))
    ee = np.array(ee)
    if settings.gripper == "annotations":
        grip = gripper_from_annotations(events or [], sample_t)
    elif settings.gripper == "derived":
        grip = derived_gripper(
            sample_t,
            ee,
            np.array(rot),
            objects,
            [n for n in rig.object_names if n not in static],
        )
    else:
        grip = np.zeros(len(sample_t))
    names = list(rig.object_names)
    at_rest(sample_t, ee, grip, objects, [n for n in names if n not in static])
    samples = [
        (
            t,
            q[k],
            ee[k],
            np.array([objects[n][k] for n in names]).reshape(-1, 3),
            grip[k],
            rot[k],
        )
        for k, t in enumerate(sample_t)
    ]
    samples = held_with_the_hand(samples)
    held = np.array([s[3] for s in samples]).reshape(len(samples), -1, 3)
    return Demonstration(
        time=sample_t - t0,
        end_effector=ee,
        objects={n: held[:, i] for i, n in enumerate(names)},
        joints=np.array(q),
        gripper=grip,
        orientation=matrix_to_quaternion(np.array(rot)),
    )


def _check_sightings(log, rig, video):
    """Raises on a rig compound never seen, or a marker seen once only."""
    owners = rig.marker_set.owners
    field = {
        **{n: f"arm.{n}" for n in ARM_SEGMENTS},
        **{n: f"objects.{n}" for n in rig.object_names},
    }
    last = int(log.index[-1])
    for name, compound in rig.marker_set.compounds.items():
        if not any(i in log.sightings for i in compound.ids):
            raise CaptureError(
                f"{rig.source}: {field[name]}: markers {compound.ids} never "
                f"appear in {video.path} (frames 0..{last}); wrong ids or "
                "dictionary?"
            )
    for i, (n, first) in sorted(log.sightings.items()):
        if n == 1:
            raise CaptureError(
                f"{video.path}: frame {first}: marker {i} "
                f"({field[owners[i]]}) is seen in this frame only; a "
                "misread id, or a marker the camera cannot see"
            )


def capture_video(video, camera, rig, settings=None, *, progress=None):
    """Demonstrations from a video (module docstring).

    Args:
        video: A `video_frames.VideoFrames`.
        camera: A `camera_file.CameraCalibration` of the video's camera.
        rig: A `rig_file.Rig`.
        settings: `CaptureSettings`.
        progress: callable(stage str, frames done, frames total) or None.

    Returns:
        A `CaptureResult`.

    Raises:
        CaptureError: The camera's size is not the video's, no world
            marker, a compound never seen, a marker seen in one frame only,
            no segment found.
    """
    settings = settings or CaptureSettings()
    check_camera_fits(camera, video)
    K = np.asarray(camera.matrix, dtype=float)
    D = np.asarray(camera.distortion, dtype=float)
    events = None
    if settings.gripper == "annotations":
        events = read_grasp_annotations(settings.grasps)
    X_WC, world = world_camera_pose(
        video, rig, K, D, max_frames=settings.world_frames, progress=progress
    )
    static = [n for n in rig.object_names if n in rig.static_objects]
    tracker = CompoundTracker(
        rig.marker_set,
        K,
        X_WC,
        video.rate,
        dist_coeffs=D,
        acceleration_psd=settings.acceleration_psd,
        static_compounds=static,
        joints=ARM_CHAIN,
    )
    start = time.perf_counter()
    times = video.times
    spans = settings.segments
    whole = None
    if spans is None:
        whole = track_frames(
            video,
            tracker,
            progress=progress,
            stage="tracking" if not settings.pauses else "finding pauses",
        )
        _check_sightings(whole, rig, video)
        spans = [(float(times[0]), float(times[-1]))]
        if settings.pauses:
            hand = smoothed_positions(whole, (), settings.acceleration_psd)
            pauses = find_pauses(
                whole.times,
                hand["hand"],
                speed=settings.pause_speed,
                duration=settings.pause_s,
            )
            spans = segments_between(
                pauses, spans[0][0], spans[0][1], margin=settings.margin_s
            )
            spans = [
                s
                for s in spans
                if s[1] - s[0] >= settings.min_segment_s
                and _travel(whole, hand["hand"], s) >= settings.min_travel_m
            ]
            if not spans:
                raise CaptureError(
                    f"{video.path}: no demonstration found between the "
                    f"pauses {pauses}; give --segments"
                )
    logs = []
    for k, (a, b) in enumerate(spans):
        inside = np.flatnonzero((times >= a - 1e-9) & (times <= b + 1e-9))
        if len(inside) < 2:
            raise CaptureError(
                f"{video.path}: segment {k} ({a:g}-{b:g} s) holds "
                f"{len(inside)} frames (the video spans "
                f"{times[0]:g}-{times[-1]:g} s)"
            )
        if whole is not None and len(spans) == 1 and not settings.pauses:
            logs.append(whole)
            continue
        logs.append(
            track_frames(
                video,
                tracker,
                int(inside[0]),
                int(inside[-1]) + 1,
                progress=progress,
                stage=f"demonstration {k}",
            )
        )
    if whole is None:
        _check_sightings(_merged(logs), rig, video)
    demos, report = [], []
    for k, log in enumerate(logs):
        demo = demonstration_from_log(log, rig, settings, events=events)
        demos.append(demo)
        frames = len(log.times)
        report.append(
            {
                "file": f"demo_{k:03d}.npz",
                "video_start_s": float(log.times[0]),
                "video_end_s": float(log.times[-1]),
                "frames": frames,
                "frames_lost": int(log.stats.get("frames_dropped", 0)),
                "compound_lost_fraction": {
                    n: log.stats.get("lost_" + n, 0) / frames
                    for n in tracker.names
                },
                "grasped_s": float(np.sum(demo.gripper) / settings.rate),
            }
        )
    wall = time.perf_counter() - start
    processed = sum(len(g.times) for g in logs) + (
        0 if whole is None or logs[0] is whole else len(whole.times)
    )
    return CaptureResult(
        demonstrations=demos,
        segments=[(r["video_start_s"], r["video_end_s"]) for r in report],
        report={
            "video": str(video.path),
            "timestamps": None
            if video.timestamps is None
            else str(video.timestamps),
            "rig": rig.source,
            "frames": int(video.num_frames),
            "frames_lost": int(np.sum(~video.arrived)),
            "camera_pose": {
                "X_WC": np.round(X_WC, 6).tolist(),
                **world,
            },
            "gripper": settings.gripper,
            "rate_hz": settings.rate,
            "demonstrations": report,
            "frames_processed": int(processed),
            "frames_per_s": float(processed / wall) if wall > 0 else None,
        },
    )


def _merged(logs):
    """A `FrameLog` whose sightings are those of all `logs` together."""
    sightings = {}
    for log in logs:
        for i, (n, first) in log.sightings.items():
            m, f = sightings.get(i, (0, first))
            sightings[i] = (m + n, min(f, first))
    return dataclasses.replace(
        logs[-1],
        index=np.concatenate([g.index for g in logs]),
        sightings=sightings,
    )


def _travel(log, hand, span):
    """How far (m) the hand's path reaches from where it is at the span's
    start."""
    a, b = span
    inside = (log.times >= a) & (log.times <= b)
    p = hand[inside]
    p = p[np.isfinite(p).all(axis=1)]
    if len(p) < 2:
        return 0.0
    return float(np.max(np.linalg.norm(p - p[0], axis=1)))


def capture_accuracy(demo, truth, offset=0.0):
    """Captured vs true demonstration, the truth interpolated at the
    captured times + `offset` (its clock against the capture's).

    Returns:
        dict: end_effector_rmse_m, joint_angle_rmse_rad (NaN without
        joints), object_position_rmse_m, gripper_agreement (fraction of
        samples where both agree on open or closed; NaN without).
    """
    t = demo.time + offset
    inside = (t >= truth.time[0]) & (t <= truth.time[-1])
    t = t[inside]

    def at(values):
        values = np.asarray(values, dtype=float).reshape(len(truth.time), -1)
        return np.column_stack(
            [
                np.interp(t, truth.time, values[:, j])
                for j in range(values.shape[1])
            ]
        )

    out = {
        "end_effector_rmse_m": _rmse(
            demo.end_effector[inside] - at(truth.end_effector)
        )
    }
    out["joint_angle_rmse_rad"] = (
        _rmse(demo.joints[inside] - at(truth.joints), per_row=False)
        if demo.joints is not None and truth.joints is not None
        else float("nan")
    )
    errors = [
        demo.objects[n][inside] - at(truth.objects[n])
        for n in demo.object_names
        if n in truth.objects
    ]
    out["object_position_rmse_m"] = (
        _rmse(np.concatenate(errors)) if errors else float("nan")
    )
    out["gripper_agreement"] = (
        float(
            np.mean(
                (demo.gripper[inside] >= 0.5)
                == (at(truth.gripper)[:, 0] >= 0.5)
            )
        )
        if demo.gripper is not None and truth.gripper is not None
        else float("nan")
    )
    return out


def truth_accuracy(demos, segments, folder):
    """Means of `capture_accuracy` over captured demonstrations, each
    against the truth file of `folder` (`*.npz`, the video's clock) that
    overlaps its segment most.

    Returns:
        dict: end_effector_rmse_m, joint_angle_rmse_rad,
        object_position_rmse_m, gripper_agreement (means), and
        capture_per_demo (each demonstration's).

    Raises:
        CaptureError: The folder holds no truth for a segment.
    """
    truths = [
        (p.name, Demonstration.load(p))
        for p in sorted(Path(folder).glob("*.npz"))
    ]
    per_demo = []
    for demo, (a, b) in zip(demos, segments, strict=True):
        overlap = [
            (min(b, t.time[-1]) - max(a, t.time[0]), name, t)
            for name, t in truths
        ]
        best = max(overlap, key=lambda x: x[0], default=None)
        if best is None or best[0] <= 0:
            raise CaptureError(
                f"{folder}: no true demonstration covers the segment "
                f"{a:.2f}-{b:.2f} s"
            )
        per_demo.append(
            {"truth": best[1], **capture_accuracy(demo, best[2], a)}
        )
    keys = (
        "end_effector_rmse_m",
        "joint_angle_rmse_rad",
        "object_position_rmse_m",
        "gripper_agreement",
    )
    out = {k: float(np.mean([d[k] for d in per_demo])) for k in keys}
    out["capture_per_demo"] = per_demo
    return out


def _rmse(d, per_row=True):
    d = np.asarray(d, dtype=float)
    if d.size == 0:
        return float("nan")
    if per_row:
        return float(np.sqrt(np.mean(np.sum(d**2, axis=1))))
    return float(np.sqrt(np.mean(d**2)))


def capture_to_folder(
    video_path,
    camera_path,
    rig_path,
    out_dir,
    settings=None,
    *,
    timestamps=None,
    fps=None,
    overwrite=False,
    progress=None,
):
    """`capture_video` from files into `out_dir`: `demo_NNN.npz` per
    segment and `capture.json` (the `CaptureResult.report`), written
    atomically (a failed capture leaves nothing; `atomic_files`).

    Args:
        video_path: A video file or an image folder (`VideoFrames`).
        camera_path: A camera file (`camera_file.load_camera`).
        rig_path: A rig file (`rig_file.load_rig`).
        out_dir: Output folder (must not exist or be empty, unless
            `overwrite` and an earlier run wrote it).
        settings: `CaptureSettings`.
        timestamps: A timestamp CSV instead of the video's sidecar.
        fps: Frame rate of an image folder without timestamps.
        overwrite: See `out_dir`.
        progress: As for `capture_video`.

    Returns:
        The `CaptureResult`.
    """
    from drake_imitation.core.capture.camera_file import load_camera
    from drake_imitation.core.capture.rig_file import load_rig
    from drake_imitation.core.capture.video_frames import VideoFrames
    from drake_imitation.core.io import strict_json
    from drake_imitation.core.io.atomic_files import (
        check_output_folder,
        output_folder,
        write_text_atomic,
    )

    settings = settings or CaptureSettings()
    inputs = [video_path, camera_path, rig_path]
    inputs += [p for p in (timestamps, settings.grasps) if p]
    check_output_folder(out_dir, overwrite, inputs)
    camera = load_camera(camera_path)
    rig = load_rig(rig_path)
    video = VideoFrames(video_path, timestamps=timestamps, rate=fps)
    if video.timestamps is not None:
        inputs.append(video.timestamps)
    result = capture_video(video, camera, rig, settings, progress=progress)
    with output_folder(out_dir, overwrite, inputs) as work:
        for k, demo in enumerate(result.demonstrations):
            demo.save(Path(work) / f"demo_{k:03d}.npz")
        write_text_atomic(
            Path(work) / "capture.json",
            strict_json.dumps(
                strict_json.with_non_finite_noted(result.report), indent=2
            )
            + "\n",
        )
    return result
