"""Fiducial marker detection and pose estimation (Sec. IV-A), numpy + OpenCV.

The paper tracks passive square markers (ARToolKit) in the images of one
monocular camera. Here OpenCV's aruco module finds the markers of any of its
predefined dictionaries (ArUco 4x4 ... 7x7, the original ArUco, AprilTag
16h5 ... 36h11); the corners are refined to sub-pixel accuracy and the 6-D
pose of each marker follows from a square-marker PnP (IPPE).

Conventions (OpenCV's):

- Pixel coordinates (u, v): u to the right, v down, the centre of the
  top-left pixel at (0, 0).
- Camera frame C: +x right, +y down, +z along the optical axis.
- Marker frame M: origin at the centre of the black square, +x to the
  right and +y up in the marker's printed image, +z out of the printed
  face (towards a camera that sees it).
- Corners in OpenCV's order: top-left, top-right, bottom-right,
  bottom-left of the printed image, i.e. at M coordinates (-L/2, L/2),
  (L/2, L/2), (L/2, -L/2), (-L/2, -L/2) for a marker of side L.

Degree of visibility (used to weight markers of one compound, Sec. IV-A):

    visibility = min(1, area / full_area_px) * max(0, cos(theta))

where `area` is the marker's apparent area in pixels (the quadrilateral of
its four corners), `full_area_px` the area from which a marker counts as
fully resolved (default 40 x 40 px), and `theta` the angle between the
marker's normal (+z of M) and the ray from the marker's centre to the
camera. 0 = edge-on or vanishingly small, 1 = large and frontal. Both
factors shrink where the pose gets less accurate: fewer pixels per edge and
a foreshortened square.

Pose covariance: from the first-order propagation of an isotropic corner
noise `sigma_px` (pixels) through the pinhole projection of the four
corners, Sigma = sigma^2 (J^T J)^-1, in the perturbation X_CM' =
(exp([w]) R_CM, p_CM + dp) with the 6-vector (w, dp) in the camera frame
(radians, metres).
"""

import dataclasses
import functools
from collections.abc import Mapping

import cv2
import numpy as np
from numpy.typing import ArrayLike

from drake_imitation.core.capture.dictionaries import (
    get_dictionary,
    texture_cells,
)
from drake_imitation.core.kernels import (
    ippe_square,
    marker_estimates,
    pose_covariance,
    refined_edges,
    rotation_log,
)
from drake_imitation.errors import ImitationError

#: Apparent area (pixels^2) from which a marker counts as fully resolved.
FULL_AREA_PX = 40.0 * 40.0
#: Default corner noise (pixels, standard deviation) for the covariance.
DEFAULT_SIGMA_PX = 0.3
#: Where `MarkerDetector.refine_edges` samples its intensity profiles:
#: fractions along each side, and offsets across it (in units of the
#: profile's half length).
_PROFILE_ALONG = np.linspace(0.05, 0.95, 16)
_PROFILE_ACROSS = np.linspace(-1.0, 1.0, 9)


@dataclasses.dataclass
class MarkerDetection:
    """One marker seen in one image.

    Attributes:
        id: The marker's id in its dictionary.
        corners: (4, 2) pixel coordinates of the black square's corners in
            OpenCV's order (top-left, top-right, bottom-right, bottom-left
            of the printed marker).
        rvec: (3,) Rodrigues vector of R_CM (radians).
        tvec: (3,) p_CM, the marker's centre in the camera frame (metres).
        X_CM: (4, 4) homogeneous camera-from-marker transform.
        visibility: Degree of visibility in [0, 1] (module docstring).
        covariance: (6, 6) covariance of (rotation, translation) of X_CM in
            the camera frame (rad^2, m^2; module docstring).
        reprojection_error_px: RMS distance (pixels) of the corners from the
            reprojection of the estimated pose.
        area_px: Apparent area of the marker (pixels^2).
        cos_view_angle: Cosine of the angle between the marker normal and
            the ray to the camera.
        marker_length: Side of the black square (metres).
        X_CM_alternative: (4, 4) the other pose of IPPE's two-fold
            ambiguity (a mirrored tilt that projects almost alike), or
            None; a tracker can pick it when it fits the history better.
        alternative_error_px: Its RMS reprojection error (pixels).
    """

    id: int
    corners: np.ndarray
    rvec: np.ndarray
    tvec: np.ndarray
    X_CM: np.ndarray
    visibility: float
    covariance: np.ndarray
    reprojection_error_px: float
    area_px: float
    cos_view_angle: float
    marker_length: float
    X_CM_alternative: np.ndarray = None
    alternative_error_px: float = float("inf")


def to_grey_uint8(image):
    """Converts an image to the (H, W) uint8 grey image the detector needs.

    Args:
        image: (H, W) grey, (H, W, 3) RGB or (H, W, 4) RGBA; uint8 (0..255)
            or float (0..1, values outside are clipped).

    Raises:
        ImitationError: Any other shape or dtype, or an empty image.
    """
    a = np.asarray(image)
    if a.ndim == 3 and a.shape[2] == 1:
        a = a[:, :, 0]
    if not (a.ndim == 2 or (a.ndim == 3 and a.shape[2] in (3, 4))):
        raise ImitationError(
            f"image must be (H, W), (H, W, 3) or (H, W, 4), got shape {a.shape}"
        )
    if a.shape[0] < 2 or a.shape[1] < 2:
        raise ImitationError(f"image is empty (shape {a.shape})")
    if a.dtype == np.uint8:
        pass
    elif a.dtype.kind == "f":
        if not np.isfinite(a).all():
            raise ImitationError("float image holds NaN or infinite values")
        a = (np.clip(a, 0.0, 1.0) * 255.0 + 0.5).astype(np.uint8)
    else:
        raise ImitationError(
            f"image dtype must be uint8 (0..255) or float (0..1), got {a.dtype}"
        )
    if a.ndim == 3:
        code = cv2.COLOR_RGB2GRAY if a.shape[2] == 3 else cv2.COLOR_RGBA2GRAY
        a = cv2.cvtColor(np.ascontiguousarray(a), code)
    return np.ascontiguousarray(a)


def _check_camera(camera_matrix, dist_coeffs):
    K = np.ascontiguousarray(camera_matrix, dtype=float)  # for the kernels
    if (
        K.shape != (3, 3)
        or not np.isfinite(K).all()
        or K[0, 0] <= 0
        or K[1, 1] <= 0
    ):
        raise ImitationError(
            f"camera_matrix must be a finite 3x3 matrix with fx, fy > 0, got "
            f"{np.asarray(camera_matrix).tolist()}"
        )
    if dist_coeffs is None:
        D = np.zeros(5)
    else:
        D = np.asarray(dist_coeffs, dtype=float).ravel()
        if D.size not in (0, 4, 5, 8, 12, 14) or not np.isfinite(D).all():
            raise ImitationError(
                f"dist_coeffs must hold 4, 5, 8, 12 or 14 finite numbers "
                f"(OpenCV's model), got {D.size}"
            )
        if D.size == 0:
            D = np.zeros(5)
    return K, D


def marker_object_points(marker_length):
    """(4, 3) corners in the marker frame, OpenCV's order (metres)."""
    h = 0.5 * float(marker_length)
    return np.array([[-h, h, 0.0], [h, h, 0.0], [h, -h, 0.0], [-h, -h, 0.0]])


def projection_jacobian(K, R, t, object_points):
    """(2n, 6) d(pixels) / d(w, dp) of n points at the pose (R, t).

    `object_points` (n, 3) are in the frame whose pose in the camera is
    (R, t); the perturbation is (exp([w]) R, t + dp), camera frame.
    """
    c = np.asarray(object_points, dtype=float).reshape(-1, 3)
    r = c @ np.asarray(R, dtype=float).T  # (n, 3) rotated points
    x, y, z = (r + np.asarray(t, dtype=float).reshape(3)).T
    fx, fy = K[0, 0], K[1, 1]
    n = len(c)
    P = np.zeros((n, 2, 3))
    P[:, 0, 0] = fx / z
    P[:, 0, 2] = -fx * x / z**2
    P[:, 1, 1] = fy / z
    P[:, 1, 2] = -fy * y / z**2
    # -P [r]x = P applied to the columns of -[r]x: d(R c)/dw = -[R c]x.
    skew = np.zeros((n, 3, 3))
    skew[:, 0, 1], skew[:, 0, 2] = -r[:, 2], r[:, 1]
    skew[:, 1, 0], skew[:, 1, 2] = r[:, 2], -r[:, 0]
    skew[:, 2, 0], skew[:, 2, 1] = -r[:, 1], r[:, 0]
    J = np.empty((n, 2, 6))
    J[:, :, :3] = -(P @ skew)
    J[:, :, 3:] = P
    return J.reshape(2 * n, 6)


def _quad_area(corners):
    x, y = corners[:, 0], corners[:, 1]
    return 0.5 * abs(
        (x[0] - x[2]) * (y[1] - y[3]) - (x[1] - x[3]) * (y[0] - y[2])
    )


class MarkerDetector:
    """A reusable detector for one dictionary (cheaper than a new one per
    image; `detect_markers` keeps one per dictionary).

    Args:
        dictionary: Aruco dictionary name.
        edge_refinement: Refine corners by fitting lines to the four edges
            of the black square (sub-pixel edge points along each side,
            least-squares lines, corners as their intersections) on top of
            OpenCV's sub-pixel corner search. Corners at acute image angles
            (oblique markers) are where the corner search alone errs by
            pixels; the edges stay straight. Used only without lens
            distortion.
        sigma_px: Corner noise (pixels) assumed for the covariance; the RMS
            reprojection error is used instead where it is larger.
        full_area_px: Apparent area of a fully resolved marker (pixels^2).
        parameters: mapping of `cv2.aruco.DetectorParameters` field ->
            value set over the defaults (`detector_parameters`), e.g.
            `WEBCAM_PARAMETERS`; None: the defaults.
    """

    def __init__(
        self,
        dictionary,
        *,
        edge_refinement=True,
        sigma_px=DEFAULT_SIGMA_PX,
        full_area_px=FULL_AREA_PX,
        parameters=None,
    ):
        self.dictionary = dictionary
        self._params = detector_parameters(parameters)
        self._detector = cv2.aruco.ArucoDetector(
            get_dictionary(dictionary), self._params
        )
        self._crop_params = cv2.aruco.DetectorParameters()
        _copy_parameters(self._params, self._crop_params)
        self._crop_detector = cv2.aruco.ArucoDetector(
            get_dictionary(dictionary), self._crop_params
        )
        self._inner_cells = texture_cells(dictionary)[0]
        self.edge_refinement = bool(edge_refinement)
        self.sigma_px = float(sigma_px)
        self.full_area_px = float(full_area_px)

    @property
    def parameters(self):
        """The `cv2.aruco.DetectorParameters` it detects with."""
        return self._params

    def detect_corners(self, image, *, regions=None, scale=1.0, ids=None):
        """Finds the markers' ids and refined corners.

        Args:
            image: Any image `to_grey_uint8` accepts.
            regions: None (the whole image) or an iterable of
                `regions.Region` pixel boxes to search, each on its own
                (a marker is found where it lies wholly inside one; one
                found in two keeps the first).
            scale: Each searched image (or region) is resized by this
                factor (bicubic) before detection, for markers too small
                to decode at their own size; corners are mapped back to
                the image's pixels.
            ids: None, or the only marker ids to report (a pass that
                looks for given markers ignores the rest).

        Returns:
            (ids (n,) int, corners (n, 4, 2) float pixels, grey image).
        """
        grey = to_grey_uint8(image)
        if regions is None and scale == 1.0:
            found = [self._detect_in(grey, 0, 0, 1.0, whole=True)]
        else:
            height, width = grey.shape
            boxes = (
                [(0, 0, width, height)]
                if regions is None
                else [
                    (
                        max(0, r.x0),
                        max(0, r.y0),
                        min(width, r.x1),
                        min(height, r.y1),
                    )
                    for r in regions
                ]
            )
            found = []
            for x0, y0, x1, y1 in boxes:
                if x1 - x0 < 8 or y1 - y0 < 8:
                    continue
                crop = grey[y0:y1, x0:x1]
                found.append(
                    self._detect_in(
                        crop,
                        x0,
                        y0,
                        float(scale),
                        whole=(x1 - x0, y1 - y0) == (width, height),
                        full_size=max(width, height),
                    )
                )
        out_ids, out_corners, seen = [], [], set()
        wanted = None if ids is None else {int(i) for i in ids}
        for found_ids, found_corners in found:
            for i, c in zip(found_ids, found_corners, strict=True):
                if i in seen or (wanted is not None and i not in wanted):
                    continue
                seen.add(i)
                out_ids.append(i)
                out_corners.append(c)
        if not out_ids:
            return np.zeros(0, dtype=int), np.zeros((0, 4, 2)), grey
        return np.array(out_ids, dtype=int), np.array(out_corners), grey

    def _detect_in(self, grey, x0, y0, scale, *, whole, full_size=None):
        """(ids list, corners list) of one image or crop, in the pixels of
        the image it was cut from (offset x0, y0; resized by `scale`)."""
        if scale != 1.0:
            grey = cv2.resize(
                grey, None, fx=scale, fy=scale, interpolation=cv2.INTER_CUBIC
            )
        if whole and scale == 1.0:
            detector = self._detector
        else:
            # Perimeter limits are relative to the searched image's larger
            # side: keep them those of the whole image at its own scale.
            size = max(grey.shape)
            ratio = scale * (full_size or size) / size
            self._crop_params.minMarkerPerimeterRate = (
                self._params.minMarkerPerimeterRate * ratio
            )
            self._crop_params.maxMarkerPerimeterRate = (
                self._params.maxMarkerPerimeterRate * ratio
            )
            self._crop_detector.setDetectorParameters(self._crop_params)
            detector = self._crop_detector
        corners, ids, _ = detector.detectMarkers(grey)
        if ids is None or len(ids) == 0:
            return [], []
        ids = [int(i) for i in np.asarray(ids).ravel()]
        c = np.asarray(corners, dtype=float).reshape(-1, 4, 2)
        if scale != 1.0:
            # Pixel centres: u_scaled + 0.5 = scale (u + 0.5).
            c = (c + 0.5) / scale - 0.5
        c = c + np.array([x0, y0], dtype=float)
        return ids, list(c)

    def refine_edges(self, grey, corners, iterations=1):
        """Edge-line refinement of (n, 4, 2) corners (see the class).

        Per iteration (compiled, `kernels.refine_edges_once`) intensity
        profiles across every side are sampled bilinearly; the edge
        point of a profile is the centroid of its positive gradient (dark
        inside to bright outside); a weighted total-least-squares line goes
        through each side's edge points; adjacent lines intersect in the
        new corners. A marker whose corners move by more than a cell
        (or 3 px) from OpenCV's keeps OpenCV's.
        """
        if len(corners) == 0:
            return corners.copy()
        return refined_edges(
            np.ascontiguousarray(grey),
            np.ascontiguousarray(corners, dtype=float),
            float(self._inner_cells),
            _PROFILE_ALONG,
            _PROFILE_ACROSS,
            int(iterations),
        )

    def estimate_pose(self, corners, marker_length, K, D):
        """Square-marker PnP (IPPE) of one marker: `kernels.ippe_square`
        without distortion, OpenCV's SOLVEPNP_IPPE_SQUARE with it.

        Args:
            corners: (4, 2) pixels, OpenCV's order.
            marker_length: Side of the black square (metres).
            K: (3, 3) camera matrix. D: distortion coefficients.

        Returns:
            (rvec, tvec, X_CM, rms reprojection error px, alternative) or
            None when the PnP fails or puts the marker behind the camera;
            `alternative` is (rms, rvec, tvec, X_CM) of IPPE's second
            solution, or None.
        """
        corners = np.ascontiguousarray(corners, dtype=float)
        poses = []
        if not D.any():
            X, rms = ippe_square(K, corners, float(marker_length))
            for k in range(2):
                if rms[k] < np.inf:
                    R = np.ascontiguousarray(X[k, :3, :3])
                    poses.append(
                        (
                            float(rms[k]),
                            rotation_log(R),
                            X[k, :3, 3].copy(),
                            X[k],
                        )
                    )
        else:
            poses = self._distorted_poses(corners, marker_length, K, D)
        if not poses:
            return None
        rms, rvec, tvec, X = poses[0]
        alternative = poses[1] if len(poses) > 1 else None
        return rvec, tvec, X, rms, alternative

    @staticmethod
    def _distorted_poses(corners, marker_length, K, D):
        """[(rms, rvec, tvec, X_CM)] of OpenCV's IPPE poses through a lens
        with distortion, in front of the camera, the better first."""
        obj = marker_object_points(marker_length)
        n, rvecs, tvecs, _ = cv2.solvePnPGeneric(
            obj, corners.reshape(4, 1, 2), K, D, flags=cv2.SOLVEPNP_IPPE_SQUARE
        )
        poses = []
        for k in range(n):
            rvec, tvec = rvecs[k].ravel(), tvecs[k].ravel()
            if (
                not (np.isfinite(rvec).all() and np.isfinite(tvec).all())
                or tvec[2] <= 0
            ):
                continue
            X = np.eye(4)
            X[:3, :3] = cv2.Rodrigues(rvec)[0]
            X[:3, 3] = tvec
            proj, _ = cv2.projectPoints(obj, rvec, tvec, K, D)
            rms = float(
                np.sqrt(
                    np.mean(np.sum((proj.reshape(4, 2) - corners) ** 2, axis=1))
                )
            )
            poses.append((rms, rvec, tvec, X))
        poses.sort(key=lambda p: p[0])
        return poses

    def detect(
        self,
        image,
        camera_matrix,
        dist_coeffs,
        marker_length,
        *,
        return_unknown=False,
        regions=None,
        scale=1.0,
        ids=None,
    ):
        """Detects markers and estimates their poses.

        Args:
            image: Any image `to_grey_uint8` accepts.
            camera_matrix: (3, 3) intrinsics K (pixels).
            dist_coeffs: OpenCV distortion coefficients, or None for none.
            marker_length: Side (metres) of every marker's black square, or
                a mapping id -> side; ids absent from the mapping are not
                reported (their size, hence their pose, is unknown).
            return_unknown: Also return the ids without a length.
            regions, scale, ids: As for `detect_corners` (where to look,
                at what magnification, for which markers).

        Returns:
            A list of `MarkerDetection`, sorted by id (and, with
            `return_unknown`, the list of ids seen without a length).
        """
        K, D = _check_camera(camera_matrix, dist_coeffs)
        lengths = _check_lengths(marker_length)
        wanted = ids
        ids, corners, grey = self.detect_corners(
            image, regions=regions, scale=scale, ids=wanted
        )
        if ids.size and self.edge_refinement and not D.any():
            corners = self.refine_edges(grey, corners)
        known, unknown = [], []
        for k, marker_id in enumerate(ids):
            L = (
                lengths.get(int(marker_id))
                if isinstance(lengths, dict)
                else lengths
            )
            if L is None:
                unknown.append(int(marker_id))
            else:
                known.append((k, int(marker_id), float(L)))
        if D.any():
            out = []
            for k, marker_id, L in known:
                pose = self.estimate_pose(corners[k], L, K, D)
                if pose is not None:
                    out.append(
                        self._detection(marker_id, corners[k], *pose, L, K)
                    )
        else:
            out = self._pinhole_detections(known, corners, K)
        out.sort(key=lambda d: d.id)
        return (out, unknown) if return_unknown else out

    def _pinhole_detections(self, known, corners, K):
        """The `MarkerDetection`s of the (row, id, length) `known` of
        `corners`, all in one `kernels.marker_estimates` call."""
        if not known:
            return []
        X, rms, rvec, cos_view, area, visibility, covariance = marker_estimates(
            K,
            np.ascontiguousarray(corners[[k for k, _, _ in known]]),
            np.array([L for _, _, L in known]),
            self.sigma_px,
            self.full_area_px,
        )
        out = []
        for m, (k, marker_id, L) in enumerate(known):
            if not rms[m, 0] < np.inf:  # no pose in front of the camera
                continue
            d = MarkerDetection(
                id=marker_id,
                corners=corners[k].copy(),
                rvec=rvec[m],
                tvec=X[m, 0, :3, 3].copy(),
                X_CM=X[m, 0],
                visibility=float(visibility[m]),
                covariance=covariance[m],
                reprojection_error_px=float(rms[m, 0]),
                area_px=float(area[m]),
                cos_view_angle=float(cos_view[m]),
                marker_length=L,
            )
            if rms[m, 1] < np.inf:
                d.X_CM_alternative = X[m, 1]
                d.alternative_error_px = float(rms[m, 1])
            out.append(d)
        return out

    def _detection(
        self, marker_id, quad, rvec, tvec, X, rms, alternative, L, K
    ):
        """The `MarkerDetection` of one of `estimate_pose`'s poses."""
        R = X[:3, :3]
        to_camera = -tvec / np.linalg.norm(tvec)
        cos_view = float(np.dot(R[:, 2], to_camera))
        area = _quad_area(quad)
        visibility = min(1.0, area / self.full_area_px) * max(0.0, cos_view)
        sigma = max(self.sigma_px, rms)
        cov = pose_covariance(
            K, np.ascontiguousarray(R), tvec, marker_object_points(L), sigma
        )
        return MarkerDetection(
            id=marker_id,
            corners=quad.copy(),
            rvec=rvec,
            tvec=tvec,
            X_CM=X,
            visibility=float(visibility),
            covariance=cov,
            reprojection_error_px=rms,
            area_px=float(area),
            cos_view_angle=cos_view,
            marker_length=float(L),
            X_CM_alternative=None if alternative is None else alternative[3],
            alternative_error_px=(
                float("inf") if alternative is None else alternative[0]
            ),
        )


#: DetectorParameters for webcam-like images (issue 18), over the house's
#: (`detector_parameters`). Measured with tools/detection_recall.py on
#: degraded renders (low light, noise, motion blur, JPEG 50, markers 15-40
#: px wide; the table is in the README): bits read from 8 x 8 pixels a
#: cell with a quarter of each cell's border ignored (blurred cell edges),
#: and seven adaptive-threshold windows of 3-33 px instead of three of
#: 3-23 (dim, low-contrast markers); about twice the detection time, no
#: wrong id. Looser error correction, a larger polygon tolerance or a
#: lower threshold constant were no better or read wrong ids; OpenCV's
#: AprilTag corner method found fewer markers at 10 times the cost.
WEBCAM_PARAMETERS = {
    "perspectiveRemovePixelPerCell": 8,
    "perspectiveRemoveIgnoredMarginPerCell": 0.25,
    "adaptiveThreshWinSizeMin": 3,
    "adaptiveThreshWinSizeMax": 33,
    "adaptiveThreshWinSizeStep": 5,
}


def _copy_parameters(source, target):
    for name in _PARAMETER_NAMES:
        setattr(target, name, getattr(source, name))


_PARAMETER_NAMES = tuple(
    n
    for n in dir(cv2.aruco.DetectorParameters())
    if not n.startswith("_")
    and not callable(getattr(cv2.aruco.DetectorParameters(), n))
)


def detector_parameters(overrides=None):
    """`cv2.aruco.DetectorParameters`: the house's (sub-pixel corner
    search, window 3, 50 iterations, 0.01 px), with `overrides` (mapping
    field name -> value) set over them.

    Raises:
        ImitationError: An unknown field name, or a value OpenCV rejects.
    """
    params = cv2.aruco.DetectorParameters()
    params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
    params.cornerRefinementWinSize = 3
    params.cornerRefinementMaxIterations = 50
    params.cornerRefinementMinAccuracy = 0.01
    for name, value in dict(overrides or {}).items():
        if name not in _PARAMETER_NAMES:
            raise ImitationError(
                f"detector parameter {name!r} is not one of OpenCV's "
                f"DetectorParameters ({', '.join(_PARAMETER_NAMES)})"
            )
        try:
            setattr(params, name, value)
        except (TypeError, cv2.error) as e:
            raise ImitationError(
                f"detector parameter {name!r}: bad value {value!r} ({e})"
            ) from None
    return params


def _check_lengths(marker_length):
    if isinstance(marker_length, Mapping):
        out = {}
        for k, v in marker_length.items():
            out[int(k)] = _check_length(v, f"marker_length[{k}]")
        return out
    return _check_length(marker_length, "marker_length")


def _check_length(value, field):
    try:
        L = float(value)
    except (TypeError, ValueError):
        raise ImitationError(
            f"{field} must be a positive number (metres), got {value!r}"
        ) from None
    if not np.isfinite(L) or L <= 0:
        raise ImitationError(
            f"{field} must be a positive number (metres), got {value!r}"
        )
    return L


@functools.lru_cache(maxsize=16)
def _detector(dictionary):
    return MarkerDetector(dictionary)


def detect_markers(
    image: np.ndarray,
    camera_matrix: ArrayLike,
    dist_coeffs: ArrayLike | None,
    *,
    dictionary: str,
    marker_length: float,
) -> list["MarkerDetection"]:
    """Finds the fiducial markers in an image and their poses.

    OpenCV aruco detection with sub-pixel corners (corner search plus an
    edge-line fit), then a square-marker PnP (SOLVEPNP_IPPE_SQUARE).

    Args:
        image: (H, W) grey, (H, W, 3) RGB or (H, W, 4) RGBA image; uint8
            (0..255) or float (0..1).
        camera_matrix: (3, 3) intrinsics [[fx, 0, cx], [0, fy, cy],
            [0, 0, 1]] in pixels, OpenCV's pixel-centre convention.
        dist_coeffs: OpenCV distortion coefficients, or None.
        dictionary: An OpenCV aruco dictionary name: "DICT_4X4_50",
            "DICT_APRILTAG_36h11", ... (`dictionary_names()`).
        marker_length: Side of the black square (metres), or a mapping
            id -> side (ids not in it are skipped).

    Returns:
        A list of `MarkerDetection`, sorted by id; empty if none is seen.

    Raises:
        ImitationError: Wrong image shape or dtype, unknown dictionary,
            malformed camera matrix or marker length.
    """
    get_dictionary(dictionary)
    return _detector(dictionary).detect(
        image, camera_matrix, dist_coeffs, marker_length
    )
