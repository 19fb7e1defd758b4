"""Regions of interest: where in the next image a tracked body's markers
can be, from its Kalman prediction (the tracker's speed-up, and the place
a second, finer detection pass looks).

The Kalman filter predicts a compound's body origin at p (world) with
covariance P; its rotation is the last measured R (frames_unseen frames
ago). Each marker corner c (body frame) is then within the ball of radius

    r = sigmas * sqrt(lambda_max(P)) + turn * frames_unseen * |c|

around p + R c (`turn` radians a frame of possible rotation; without a
measured rotation, one ball of radius max |c| + sigmas sqrt(lambda_max(P))
around p). A ball of radius r at depth z projects inside the square of
half-side

    h = f r / (z - r) + margin_px

around its centre's projection (f the larger focal length; the circle of
radius f r / sqrt(z^2 - r^2) on the optical axis, and `margin_px` for the
stretch of a projected ball off it and the corner refinement's window).
The region is the box around all the corners' squares. A ball that
reaches the camera's plane (z <= r) has no bounded image: None, and the
caller looks at the whole image.

`RegionPolicy` decides per frame between those regions and the whole
image (`plan_regions`): the whole image when any compound has never been
seen, when a prediction is unbounded, when the regions together cover more
than `max_area_fraction` of the image (a lost moving body's uncertainty
grows as q dt^3 / 3, so its region soon covers everything: that is the
fallback when a track is lost), and every `full_frame_every` frames (a
body that was out of view, a marker of no compound).

Pixel boxes are half-open integer rectangles [x0, x1) x [y0, y1) in the
image's pixel grid (OpenCV's convention, the centre of the top-left pixel
at (0, 0)).
"""

import dataclasses

import numpy as np

from drake_imitation.core.kernels import (
    REGION_NOT_FINITE,
    REGION_UNBOUNDED,
    region_box,
)
from drake_imitation.errors import ImitationError


@dataclasses.dataclass(frozen=True)
class Region:
    """A half-open pixel box [x0, x1) x [y0, y1).

    Attributes:
        x0, y0, x1, y1: Its bounds (pixels, integers).
    """

    x0: int
    y0: int
    x1: int
    y1: int

    @property
    def width(self):
        return max(0, self.x1 - self.x0)

    @property
    def height(self):
        return max(0, self.y1 - self.y0)

    @property
    def area(self):
        """Pixels in it (0 for an empty box)."""
        return self.width * self.height

    def overlaps(self, other, gap=0):
        """Whether the boxes overlap or are within `gap` pixels."""
        return (
            self.x0 < other.x1 + gap
            and other.x0 < self.x1 + gap
            and self.y0 < other.y1 + gap
            and other.y0 < self.y1 + gap
        )

    def union(self, other):
        """The smallest box holding both."""
        return Region(
            min(self.x0, other.x0),
            min(self.y0, other.y0),
            max(self.x1, other.x1),
            max(self.y1, other.y1),
        )

    def contains(self, points):
        """(n,) whether each (n, 2) pixel point lies inside."""
        p = np.asarray(points, dtype=float).reshape(-1, 2)
        return (
            (p[:, 0] >= self.x0)
            & (p[:, 0] <= self.x1 - 1)
            & (p[:, 1] >= self.y0)
            & (p[:, 1] <= self.y1 - 1)
        )


def predicted_region(
    position,
    position_covariance,
    X_CW,
    camera_matrix,
    image_size,
    *,
    points,
    rotation=None,
    turn_rad=0.0,
    sigmas=3.0,
    margin_px=8.0,
):
    """The pixel box where a body's markers can be (module docstring).

    Args:
        position: (3,) predicted body origin in the world (m).
        position_covariance: (3, 3) its covariance (m^2).
        X_CW: (4, 4) world-to-camera transform.
        camera_matrix: (3, 3) K.
        image_size: (width, height) pixels.
        points: (n, 3) the markers' corners in the body frame (m,
            `compounds.compound_corner_points`).
        rotation: (3, 3) the body's last measured rotation R_WS, or None
            (then every rotation: the ball of the points' largest
            distance from the origin).
        turn_rad: How far (rad) the body may have turned since `rotation`
            was measured: a corner at distance d from the origin gets
            d * turn_rad more slack.
        sigmas: Standard deviations of the prediction added to it.
        margin_px: Pixels added on every side.

    Returns:
        A `Region` clipped to the image (area 0: predicted out of view),
        or None when a corner's ball reaches the camera's plane (no
        bounded image).

    Raises:
        ImitationError: A non-finite prediction, or negative `sigmas`,
            `turn_rad` or `margin_px`.
    """
    if min(sigmas, margin_px, turn_rad) < 0:
        raise ImitationError(
            f"predicted_region: sigmas, turn_rad and margin_px must be >= 0, "
            f"got {sigmas}, {turn_rad}, {margin_px}"
        )
    width, height = (int(v) for v in image_size)
    status, box = region_box(
        np.ascontiguousarray(position, dtype=float).reshape(3),
        np.ascontiguousarray(position_covariance, dtype=float).reshape(3, 3),
        np.ascontiguousarray(X_CW, dtype=float),
        np.ascontiguousarray(camera_matrix, dtype=float),
        width,
        height,
        np.ascontiguousarray(points, dtype=float).reshape(-1, 3),
        _NO_ROTATION
        if rotation is None
        else np.ascontiguousarray(rotation, dtype=float),
        float(turn_rad),
        float(sigmas),
        float(margin_px),
    )
    if status == REGION_NOT_FINITE:
        raise ImitationError("predicted_region: the prediction is not finite")
    if status == REGION_UNBOUNDED:
        return None
    return Region(int(box[0]), int(box[1]), int(box[2]), int(box[3]))


_NO_ROTATION = np.zeros((0, 0))


def merge_regions(regions, gap=0):
    """Non-overlapping boxes covering the given ones: boxes that overlap
    (or lie within `gap` pixels) are replaced by their union until none
    do; empty boxes are dropped."""
    boxes = [r for r in regions if r.area > 0]
    merged = True
    while merged:
        merged = False
        out = []
        for box in boxes:
            for k, other in enumerate(out):
                if box.overlaps(other, gap):
                    out[k] = other.union(box)
                    merged = True
                    break
            else:
                out.append(box)
        boxes = out
    return sorted(boxes, key=lambda b: (b.y0, b.x0))


@dataclasses.dataclass(frozen=True)
class RegionPolicy:
    """When the tracker detects in predicted regions, and how large they
    are (module docstring).

    Attributes:
        sigmas: Standard deviations of the Kalman prediction in a region.
        turn_rad_per_frame: How far (rad) a body may turn per frame since
            its rotation was last measured (slack of its far corners).
        margin_px: Pixels added on every side of a region.
        full_frame_every: Every this many frames the whole image is
            searched (1: always; the tracker without regions).
        max_area_fraction: Regions covering more of the image than this
            (together) are replaced by the whole image.
        merge_gap_px: Regions closer than this are merged into one.
    """

    sigmas: float = 3.0
    turn_rad_per_frame: float = 0.1
    margin_px: float = 8.0
    full_frame_every: int = 30
    max_area_fraction: float = 0.5
    merge_gap_px: int = 16

    def __post_init__(self):
        if self.full_frame_every < 1:
            raise ImitationError(
                f"RegionPolicy: full_frame_every must be >= 1, got "
                f"{self.full_frame_every}"
            )
        if not 0 < self.max_area_fraction <= 1:
            raise ImitationError(
                f"RegionPolicy: max_area_fraction must be in (0, 1], got "
                f"{self.max_area_fraction}"
            )
        if (
            min(
                self.sigmas,
                self.margin_px,
                self.merge_gap_px,
                self.turn_rad_per_frame,
            )
            < 0
        ):
            raise ImitationError(
                "RegionPolicy: sigmas, turn_rad_per_frame, margin_px and "
                "merge_gap_px must be >= 0"
            )


@dataclasses.dataclass
class Prediction:
    """What `plan_regions` needs of one tracked body.

    Attributes:
        position: (3,) predicted origin in the world (m).
        covariance: (3, 3) its covariance (m^2).
        points: (n, 3) its markers' corners in the body frame (m).
        rotation: (3, 3) last measured R_WS, or None.
        frames_unseen: Frames since that rotation was measured (0 for a
            body that cannot turn).
    """

    position: np.ndarray
    covariance: np.ndarray
    points: np.ndarray
    rotation: np.ndarray = None
    frames_unseen: float = 1.0


def plan_regions(
    policy,
    predictions,
    X_CW,
    camera_matrix,
    image_size,
    frames_since_full,
):
    """The regions to search in the next image, or None for all of it.

    Args:
        policy: A `RegionPolicy`.
        predictions: mapping name -> `Prediction` of every tracked body,
            or None for one never seen.
        X_CW: (4, 4) world-to-camera transform. camera_matrix: (3, 3) K.
        image_size: (width, height) pixels.
        frames_since_full: Frames since the last whole-image search.

    Returns:
        (regions, per_body): `regions` the merged `Region`s to search, or
        None (search the whole image); `per_body` mapping name -> its own
        `Region` (or None where unbounded or never seen).
    """
    per_body = {}
    full = frames_since_full + 1 >= policy.full_frame_every
    for name, prediction in predictions.items():
        if prediction is None:
            per_body[name] = None
            full = True
            continue
        region = predicted_region(
            prediction.position,
            prediction.covariance,
            X_CW,
            camera_matrix,
            image_size,
            points=prediction.points,
            rotation=prediction.rotation,
            turn_rad=policy.turn_rad_per_frame * prediction.frames_unseen,
            sigmas=policy.sigmas,
            margin_px=policy.margin_px,
        )
        per_body[name] = region
        if region is None:
            full = True
    if full:
        return None, per_body
    regions = merge_regions(
        [r for r in per_body.values() if r is not None],
        gap=policy.merge_gap_px,
    )
    width, height = image_size
    if sum(r.area for r in regions) > policy.max_area_fraction * (
        width * height
    ):
        return None, per_body
    return regions, per_body
