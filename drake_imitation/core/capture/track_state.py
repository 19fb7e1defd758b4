"""What the marker tracker knows from frame to frame (`TrackerState`), and
what it reports of each marker and compound (`MarkerEstimate`,
`TrackedCompound`)."""

import dataclasses

import numpy as np

from drake_imitation.core.capture.kalman import PositionKalmanFilter
from drake_imitation.core.kernels import column_medians


@dataclasses.dataclass
class MarkerEstimate:
    """One marker in one frame (`marker_poses` output).

    Attributes:
        X_WM: (4, 4) marker pose in the world (m): X_WS X_SM of its
            compound's tracked pose (its corners fitted together with the
            compound's other seen markers), or its own if not used.
        visibility: Degree of visibility in [0, 1].
        covariance: (6, 6) of (rotation, translation) in the world frame,
            of the marker's own pose estimate.
        X_WM_single: (4, 4) the pose from this marker's corners alone.
        used: Whether the compound fusion used it (visibility above the
            tracker's `min_visibility`).
    """

    X_WM: np.ndarray
    visibility: float
    covariance: np.ndarray
    X_WM_single: np.ndarray = None
    used: bool = True


@dataclasses.dataclass
class TrackedCompound:
    """A compound's state (`compound_poses` output).

    Attributes:
        X_WS: (4, 4) last measured pose (its rotation is held while the
            compound is lost), or None before the first sighting.
        visibility: Summed visibility in the last frame (0 if not seen).
        covariance: (6, 6) of the last measurement (world frame), or None.
        seen: Whether the last frame showed it.
        position: (3,) Kalman-filtered position of the body origin (m).
        position_covariance: (3, 3) its covariance (m^2).
        frames: Frames processed (dropped ones included).
        frames_lost: Frames in which it was not seen.
        marker_ids: Markers used in the last frame.
        measurement: (time s, position (3,) m, covariance (3, 3) m^2) of
            the position measurement the Kalman filter took in the last
            frame that had one: the markers' fit (fused with the joint
            prediction where the compound is a `joints` child) or, while
            hidden, the joint prediction alone; or None.
    """

    X_WS: np.ndarray
    visibility: float
    covariance: np.ndarray
    seen: bool
    position: np.ndarray
    position_covariance: np.ndarray
    frames: int
    frames_lost: int
    marker_ids: tuple
    measurement: tuple = None

    @property
    def initialized(self):
        """Whether the compound has been seen at least once."""
        return self.X_WS is not None


class JointSamples:
    """The last `size` joint points of a `joints` child (its origin in its
    parent's frame, m), in a ring: the tracker needs only their median,
    so their order is not kept, and a new point overwrites the oldest
    instead of the list being stacked again in every frame.
    `np.asarray(samples)` is the (len, 3) array of them."""

    def __init__(self, size):
        self._points = np.empty((int(size), 3))
        self._count = 0
        self._next = 0

    def append(self, point):
        """Adds a (3,) point, dropping the oldest once `size` are kept."""
        self._points[self._next] = point
        self._next = (self._next + 1) % len(self._points)
        self._count = min(self._count + 1, len(self._points))

    def __len__(self):
        return self._count

    def __array__(self, dtype=None, copy=None):
        return np.array(self._points[: self._count], dtype=dtype)

    def median(self):
        """(3,) the points' median, axis by axis."""
        return column_medians(self._points[: self._count])

    def copy(self):
        """An independent copy."""
        new = JointSamples.__new__(JointSamples)
        new._points = self._points.copy()
        new._count, new._next = self._count, self._next
        return new


class TrackerState:
    """The tracker's abstract state (copied by Drake as a whole)."""

    def __init__(self, names):
        self.filters = {n: PositionKalmanFilter() for n in names}
        self.compounds = {}
        self.markers = {}
        self.last_time = None
        self.joints = {}  # child compound -> its `JointSamples`
        self.frames_since_full = 0  # frames since a whole-image search
        self.detections = []  # the last image's `MarkerDetection`s
        self.stats = dict(
            frames=0,
            frames_dropped=0,
            unknown_markers=0,
            frame_time=None,
            processing_s=0.0,
        )

    def __deepcopy__(self, memo):
        import copy

        new = TrackerState.__new__(TrackerState)
        new.filters = {n: copy.copy(f) for n, f in self.filters.items()}
        for f in new.filters.values():
            f.x, f.P = f.x.copy(), f.P.copy()
        new.compounds = dict(self.compounds)
        new.markers = dict(self.markers)
        new.last_time = self.last_time
        new.stats = dict(self.stats)
        new.joints = {n: v.copy() for n, v in self.joints.items()}
        new.frames_since_full = self.frames_since_full
        new.detections = list(self.detections)
        return new
