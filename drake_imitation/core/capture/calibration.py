"""Camera calibration from images of a ChArUco board (OpenCV).

OpenCV 5 has no `cv2.aruco.calibrateCameraCharuco`; the steps are its
replacement: `CharucoDetector.detectBoard` finds the markers and
interpolates the chessboard corners between them (sub-pixel),
`CharucoBoard.matchImagePoints` pairs each corner with its point on the
board, and `cv2.calibrateCamera` fits the pinhole model and the lens
distortion to every view at once (Zhang's method, then Levenberg-Marquardt
on the reprojection error).

k3 is held at 0 by default (`CALIB_FIX_K3`): on the few views a user
takes, a free k3 trades off against k1, k2 and the principal point, and a
fit whose RMS looks fine can have cx, cy tens of pixels off. Wide-angle
lenses, whose images the board reaches into the corners of, need it free.

A view is used if the board's corners found in it are at least
`MIN_CORNERS` and do not lie on one line (a line fixes no homography);
a calibration needs `MIN_VIEWS` such views.
"""

import dataclasses
from pathlib import Path

import cv2
import numpy as np

from drake_imitation.core.capture.camera_file import CameraCalibration
from drake_imitation.core.capture.markers import to_grey_uint8
from drake_imitation.errors import ImitationError

#: Fewest board corners a view must show to be used.
MIN_CORNERS = 6
#: Fewest views with the board that a calibration accepts.
MIN_VIEWS = 4
#: Image files a folder given to `read_images` contributes.
IMAGE_SUFFIXES = (
    ".png",
    ".jpg",
    ".jpeg",
    ".bmp",
    ".tif",
    ".tiff",
    ".webp",
    ".pgm",
    ".ppm",
)


@dataclasses.dataclass
class BoardView:
    """The board corners seen in one image.

    Attributes:
        name: The image's name (a file name), for messages.
        ids: (n,) ids of the chessboard corners found.
        image_points: (n, 2) their pixel coordinates.
        object_points: (n, 3) their points in the board frame (m).
    """

    name: str
    ids: np.ndarray
    image_points: np.ndarray
    object_points: np.ndarray


@dataclasses.dataclass
class CalibrationResult:
    """A calibration and what it was made from.

    Attributes:
        camera: The `CameraCalibration` (RMS and view count included).
        views: The views used, in order.
        view_errors_px: RMS reprojection error of each used view (pixels).
        skipped: mapping image name -> why it was not used.
    """

    camera: CameraCalibration
    views: list
    view_errors_px: np.ndarray
    skipped: dict


def detect_board(image, spec, name="image"):
    """The ChArUco corners of `spec` in `image`.

    Args:
        image: (H, W) grey or (H, W, 3|4) RGB(A) image.
        spec: A `CharucoBoardSpec`.
        name: The image's name for the result.

    Returns:
        (view, reason): a `BoardView` and None, or None and why the image
        gives no usable view (too few corners, all on one line).
    """
    board = spec.board()
    detector = cv2.aruco.CharucoDetector(board)
    grey = to_grey_uint8(image)
    corners, ids, _, marker_ids = detector.detectBoard(grey)
    found = 0 if ids is None else len(ids)
    if found < MIN_CORNERS:
        markers = 0 if marker_ids is None else len(marker_ids)
        return None, (
            f"{found} board corner{'' if found == 1 else 's'} found "
            f"({markers} marker{'' if markers == 1 else 's'}), fewer than "
            f"{MIN_CORNERS}"
        )
    object_points, image_points = board.matchImagePoints(corners, ids)
    object_points = object_points.reshape(-1, 3).astype(np.float64)
    image_points = image_points.reshape(-1, 2).astype(np.float64)
    centred = object_points[:, :2] - object_points[:, :2].mean(axis=0)
    spread = np.linalg.svd(centred, compute_uv=False)
    if spread[1] < 1e-6 * max(spread[0], 1e-12):
        return None, f"the {found} board corners found lie on one line"
    return (
        BoardView(name, ids.ravel().astype(int), image_points, object_points),
        None,
    )


def calibrate(images, spec, *, fix_k3=True, min_views=MIN_VIEWS):
    """Calibrates a camera from images of a ChArUco board.

    Args:
        images: Iterable of (name, image): every image from one camera at
            one resolution (H, W) grey or (H, W, 3|4) RGB(A).
        spec: The `CharucoBoardSpec` of the board in them.
        fix_k3: Hold the radial coefficient k3 at 0 (module docstring).
        min_views: Fewest views with the board to accept.

    Returns:
        A `CalibrationResult`.

    Raises:
        ImitationError: No images; an image of another size than the first
            (naming both files and sizes); fewer than `min_views` views
            with the board (how many, and which images have it); a fit
            that fails or gives non-finite intrinsics.
    """
    views, skipped = [], {}
    size = first = None
    for name, image in images:
        shape = np.shape(image)
        if len(shape) not in (2, 3):
            raise ImitationError(f"image {name}: not an image (shape {shape})")
        wh = (int(shape[1]), int(shape[0]))
        if size is None:
            size, first = wh, name
        elif wh != size:
            raise ImitationError(
                f"image {name} is {wh[0]}x{wh[1]}, but {first} is "
                f"{size[0]}x{size[1]}; every calibration image must come "
                f"from the camera at one resolution"
            )
        view, reason = detect_board(image, spec, name)
        if view is None:
            skipped[name] = reason
        else:
            views.append(view)
    if size is None:
        raise ImitationError("calibrate: no images given")
    if len(views) < min_views:
        total = len(views) + len(skipped)
        with_board = (
            "in none of them"
            if not views
            else "only in " + ", ".join(v.name for v in views)
        )
        raise ImitationError(
            f"board {spec} found in {len(views)} of {total} image"
            f"{'' if total == 1 else 's'} ({with_board}); calibration "
            f"needs at least {min_views} views of the board, tilted "
            f"differently and filling the image"
        )
    flags = cv2.CALIB_FIX_K3 if fix_k3 else 0
    try:
        rms, K, D, rvecs, tvecs = cv2.calibrateCamera(
            [v.object_points.astype(np.float32) for v in views],
            [v.image_points.astype(np.float32) for v in views],
            size,
            None,
            None,
            flags=flags,
        )
    except cv2.error as e:
        raise ImitationError(
            f"calibration of {len(views)} views failed in OpenCV: "
            f"{' '.join(str(e).split())}"
        ) from None
    if not (np.isfinite(rms) and np.isfinite(K).all() and np.isfinite(D).all()):
        raise ImitationError(
            f"calibration of {len(views)} views gave non-finite intrinsics; "
            f"take views that tilt the board in different directions"
        )
    errors = np.empty(len(views))
    for i, (view, rvec, tvec) in enumerate(
        zip(views, rvecs, tvecs, strict=True)
    ):
        projected, _ = cv2.projectPoints(view.object_points, rvec, tvec, K, D)
        residual = projected.reshape(-1, 2) - view.image_points
        errors[i] = np.sqrt(np.mean(np.sum(residual**2, axis=1)))
    camera = CameraCalibration(
        size[0],
        size[1],
        K,
        D.ravel(),
        reprojection_error_px=float(rms),
        views=len(views),
    )
    return CalibrationResult(camera, views, errors, skipped)


def image_paths(arguments):
    """The image files that command-line arguments name: files as given,
    folders as their image files (by `IMAGE_SUFFIXES`, sorted by name).

    Raises:
        ImitationError: An argument that does not exist, or a folder with
            no image files.
    """
    paths = []
    for argument in arguments:
        path = Path(argument)
        if path.is_dir():
            found = sorted(
                p
                for p in path.iterdir()
                if p.is_file() and p.suffix.lower() in IMAGE_SUFFIXES
            )
            if not found:
                raise ImitationError(
                    f"image folder {path} holds no image files "
                    f"({', '.join(IMAGE_SUFFIXES)})"
                )
            paths.extend(found)
        elif path.exists():
            paths.append(path)
        else:
            raise ImitationError(f"image {path} does not exist")
    return paths


def read_images(paths):
    """Yields (name, image) of each file, read with OpenCV (grey).

    Raises:
        ImitationError: naming a file OpenCV cannot read as an image.
    """
    for path in paths:
        path = Path(path)
        if not path.is_file():
            raise ImitationError(
                f"image {path} does not exist"
                if not path.exists()
                else f"image {path} is not a file"
            )
        image = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
        if image is None or image.size == 0:
            raise ImitationError(
                f"image {path} cannot be read (not an image file OpenCV "
                f"reads, or a damaged one)"
            )
        yield str(path), image
