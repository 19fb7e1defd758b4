"""Images degraded like a webcam's, and how many markers a detector still
finds in them (issue 18: detection that holds up on real frames).

Our renders are bright, sharp and lossless; a webcam's frames are darker,
noisier, blurred by motion and JPEG-compressed, and hold smaller markers.
`degrade` applies those to a rendered image, in the order a camera does:

1. `scale`: the image resized (area averaging), so that markers get the
   15-40 pixels across a webcam gives them at arm's length;
2. `blur_px`: linear motion blur of that length (pixels) at `blur_deg`;
3. `gain`, `gamma`: low light, I' = 255 gain (I / 255)^gamma;
4. `noise_sigma`: Gaussian sensor noise (grey levels, 0..255), per
   channel, from `rng`;
5. `jpeg_quality`: JPEG encoding and decoding at that quality.

Pixel coordinates follow OpenCV (centre of the top-left pixel at (0, 0)),
so resizing by s maps u to s (u + 0.5) - 0.5 (`scale_points`).

`score_detections` compares a detector's output with the true corners:
a detection is right when its id's true marker lies where it was found
(centres within `tolerance`), wrong otherwise (an id that is not there:
a misread or a false marker); recall is the fraction of the `expected`
markers found right.
"""

import dataclasses

import cv2
import numpy as np

from drake_imitation.errors import ImitationError


@dataclasses.dataclass(frozen=True)
class Degradation:
    """One way of degrading an image (module docstring).

    Attributes:
        name: What it is called in tables.
        scale: Resize factor (1: none).
        blur_px: Motion blur length (pixels after resizing; 0: none).
        blur_deg: Its direction (degrees from the image's x axis).
        gain: Brightness factor (1: none).
        gamma: Gamma of the low-light curve (1: linear).
        noise_sigma: Gaussian noise (grey levels; 0: none).
        jpeg_quality: JPEG quality 1..100, or 0 for none.
    """

    name: str
    scale: float = 1.0
    blur_px: float = 0.0
    blur_deg: float = 0.0
    gain: float = 1.0
    gamma: float = 1.0
    noise_sigma: float = 0.0
    jpeg_quality: int = 0

    def __post_init__(self):
        if not (self.scale > 0 and self.gain > 0 and self.gamma > 0):
            raise ImitationError(
                f"degradation {self.name!r}: scale, gain and gamma must be "
                "positive"
            )
        if self.blur_px < 0 or self.noise_sigma < 0:
            raise ImitationError(
                f"degradation {self.name!r}: blur_px and noise_sigma must be "
                ">= 0"
            )
        if not 0 <= self.jpeg_quality <= 100:
            raise ImitationError(
                f"degradation {self.name!r}: jpeg_quality must be in 0..100, "
                f"got {self.jpeg_quality}"
            )


def motion_kernel(length, angle_deg):
    """Normalised (k, k) kernel of a line `length` pixels long."""
    k = int(np.ceil(length)) | 1
    kernel = np.zeros((k, k), np.float32)
    c = (k - 1) / 2
    d = np.array([np.cos(np.radians(angle_deg)), np.sin(np.radians(angle_deg))])
    for s in np.linspace(-(length - 1) / 2, (length - 1) / 2, 4 * k):
        x, y = c + s * d
        kernel[int(round(y)), int(round(x))] += 1.0
    return kernel / kernel.sum()


def degrade(image, degradation, rng):
    """The image degraded as `degradation` says (module docstring).

    Args:
        image: (H, W, 3) or (H, W, 4) uint8 RGB(A) image.
        degradation: A `Degradation`.
        rng: numpy Generator (the noise).

    Returns:
        (H', W', 3) uint8 RGB image.
    """
    a = np.asarray(image)
    if a.dtype != np.uint8 or a.ndim != 3 or a.shape[2] not in (3, 4):
        raise ImitationError(
            f"degrade: needs an (H, W, 3 or 4) uint8 image, got {a.dtype} "
            f"{a.shape}"
        )
    out = np.ascontiguousarray(a[:, :, :3])
    g = degradation
    if g.scale != 1.0:
        out = cv2.resize(
            out,
            None,
            fx=g.scale,
            fy=g.scale,
            interpolation=cv2.INTER_AREA if g.scale < 1 else cv2.INTER_CUBIC,
        )
    if g.blur_px > 1.0:
        out = cv2.filter2D(out, -1, motion_kernel(g.blur_px, g.blur_deg))
    f = out.astype(np.float32)
    if g.gain != 1.0 or g.gamma != 1.0:
        f = 255.0 * g.gain * (f / 255.0) ** g.gamma
    if g.noise_sigma > 0:
        f = f + rng.normal(0.0, g.noise_sigma, f.shape).astype(np.float32)
    out = np.clip(f + 0.5, 0, 255).astype(np.uint8)
    if g.jpeg_quality:
        ok, data = cv2.imencode(
            ".jpg",
            cv2.cvtColor(out, cv2.COLOR_RGB2BGR),
            [cv2.IMWRITE_JPEG_QUALITY, int(g.jpeg_quality)],
        )
        if not ok:
            raise ImitationError("degrade: JPEG encoding failed")
        out = cv2.cvtColor(
            cv2.imdecode(data, cv2.IMREAD_COLOR), cv2.COLOR_BGR2RGB
        )
    return out


def scale_points(points, scale):
    """Pixel points of an image resized by `scale` (OpenCV's centres)."""
    return scale * (np.asarray(points, dtype=float) + 0.5) - 0.5


def scale_camera_matrix(camera_matrix, scale):
    """K of an image resized by `scale`."""
    K = np.array(camera_matrix, dtype=float)
    K[:2, :2] *= scale
    K[:2, 2] = scale_points(K[:2, 2], scale)
    return K


#: The degradations of the recall table (tools/detection_recall.py): each
#: webcam trait alone on our renders (markers 33-59 px wide in
#: pick_and_place_markers.yaml's camera), then all of them together at
#: the sizes a webcam gives the markers: 22-40 px at 0.68 of the render,
#: 15-27 px at 0.46.
#: Low light, sensor noise, motion blur and JPEG 50 at once, markers
#: 22-40 px wide in our renders.
WEBCAM = Degradation(
    "webcam",
    scale=0.68,
    gain=0.45,
    gamma=1.2,
    noise_sigma=5.0,
    blur_px=4.0,
    blur_deg=20.0,
    jpeg_quality=50,
)

WEBCAM_DEGRADATIONS = (
    Degradation("render"),
    Degradation("low light", gain=0.3, gamma=1.3, noise_sigma=2.0),
    Degradation("noise", noise_sigma=8.0),
    Degradation("motion blur", blur_px=7.0, blur_deg=20.0),
    Degradation("jpeg 50", jpeg_quality=50),
    WEBCAM,
    dataclasses.replace(WEBCAM, name="webcam, small", scale=0.46, blur_px=3.0),
)


def true_marker_corners(poses, X_WC, camera_matrix, lengths):
    """mapping id -> (4, 2) pixel corners (OpenCV's order) of each marker
    in front of the camera, from its true pose.

    Args:
        poses: mapping id -> (4, 4) X_WM. X_WC: (4, 4) camera pose.
        camera_matrix: (3, 3) K (no distortion).
        lengths: mapping id -> side (m); ids without one are skipped.
    """
    from drake_imitation.core.capture.markers import marker_object_points

    X_CW = np.linalg.inv(np.asarray(X_WC, dtype=float))
    K = np.asarray(camera_matrix, dtype=float)
    out = {}
    for i, X_WM in poses.items():
        if i not in lengths:
            continue
        X_CM = X_CW @ X_WM
        p = X_CM[:3, :3] @ marker_object_points(lengths[i]).T + X_CM[:3, 3:4]
        if (p[2] <= 0).any():
            continue
        uv = K @ p
        out[int(i)] = (uv[:2] / uv[2]).T
    return out


def score_detections(ids, corners, true_corners, expected, *, tolerance=0.25):
    """Right and wrong detections against the truth.

    Args:
        ids: (n,) detected ids. corners: (n, 4, 2) their corners (pixels).
        true_corners: mapping id -> (4, 2) true pixel corners of every
            marker in the scene (in view or not).
        expected: ids that a perfect detector finds (in view, not hidden).
        tolerance: A detection is right when its centre lies within this
            fraction of the true marker's side (and at least 2 px) of the
            true centre.

    Returns:
        (found: ids of `expected` found right, wrong: ids found where
        their marker is not).
    """
    found, wrong = set(), set()
    for i, c in zip(np.asarray(ids).ravel(), np.asarray(corners), strict=True):
        truth = true_corners.get(int(i))
        if truth is None:
            wrong.add(int(i))
            continue
        truth = np.asarray(truth, dtype=float)
        side = np.linalg.norm(np.roll(truth, -1, axis=0) - truth, axis=1).mean()
        off = np.linalg.norm(np.mean(c, axis=0) - truth.mean(axis=0))
        if off <= max(2.0, tolerance * side):
            if int(i) in expected:
                found.add(int(i))
        else:
            wrong.add(int(i))
    return found, wrong
