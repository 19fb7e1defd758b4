"""Camera files: a camera's intrinsics and lens distortion, read and written.

Two formats are read, one is written:

- OpenCV `FileStorage` YAML, as OpenCV's calibration sample
  (`samples/cpp/calibration.cpp`) and most calibration tools write it:
  a `%YAML:1.0` header and the keys `image_width`, `image_height`,
  `camera_matrix` and `distortion_coefficients` (`!!opencv-matrix`).
  PyYAML cannot read that header or those tags, so `cv2.FileStorage` does
  (it reads its XML and JSON forms too). `save_camera` writes this format.
- ROS `camera_info` YAML (what `camera_calibration` and
  `camera_calibration_parsers` write): `image_width`, `image_height`,
  `camera_matrix: {rows, cols, data}`, `distortion_model`,
  `distortion_coefficients: {rows, cols, data}`; also a `CameraInfo`
  message as `rostopic echo` / `ros2 topic echo` print it (`width`,
  `height`, `K`/`k`, `D`/`d`, `distortion_model`). Read with PyYAML.

Distortion follows OpenCV's model (k1, k2, p1, p2[, k3[, k4, k5, k6[, s1,
s2, s3, s4[, tx, ty]]]]); ROS's `plumb_bob` and `rational_polynomial` are
that model's first 5 and 8 coefficients. ROS's `equidistant` (fisheye) is
another model and is refused.
"""

import dataclasses
import datetime
import re
from pathlib import Path

import cv2
import numpy as np
import yaml

from drake_imitation.core.io.atomic_files import write_text_atomic
from drake_imitation.errors import ImitationError, ModelFileError

#: How many distortion coefficients OpenCV's model takes.
DISTORTION_SIZES = (4, 5, 8, 12, 14)
#: ROS distortion models that are OpenCV's, with their coefficient counts.
ROS_DISTORTION_MODELS = {"plumb_bob": (5,), "rational_polynomial": (8,)}


@dataclasses.dataclass(frozen=True, eq=False)
class CameraCalibration:
    """A camera's intrinsics: what a calibration gives, what capture needs.

    Attributes:
        width, height: Image size (pixels) the calibration holds for.
        matrix: (3, 3) camera matrix K = [[fx, s, cx], [0, fy, cy],
            [0, 0, 1]] (pixels, OpenCV's convention: the centre of the
            top-left pixel at (0, 0)).
        distortion: (k,) OpenCV distortion coefficients, k in 4, 5, 8, 12,
            14 (an empty one becomes 5 zeros).
        reprojection_error_px: RMS reprojection error of the calibration
            (pixels), or None if unknown.
        views: How many views the calibration used, or None if unknown.
        source: The file it was read from, or None; named in messages.

    Raises:
        ImitationError: A field out of range (naming it).
    """

    width: int
    height: int
    matrix: np.ndarray
    distortion: np.ndarray = dataclasses.field(
        default_factory=lambda: np.zeros(5)
    )
    reprojection_error_px: float = None
    views: int = None
    source: str = dataclasses.field(default=None, compare=False)

    def __post_init__(self):
        where = self._where()
        for name in ("width", "height"):
            value = getattr(self, name)
            if (
                isinstance(value, bool)
                or not isinstance(value, (int, np.integer, float))
                or value != int(value)
                or int(value) < 1
            ):
                raise ImitationError(
                    f"{where}: image {name} must be a positive integer, got "
                    f"{value!r}"
                )
            object.__setattr__(self, name, int(value))
        try:
            K = np.array(self.matrix, dtype=float)
        except (TypeError, ValueError):
            raise ImitationError(
                f"{where}: camera_matrix is not a 3x3 matrix of numbers"
            ) from None
        if K.shape != (3, 3) or not np.isfinite(K).all():
            raise ImitationError(
                f"{where}: camera_matrix must be a finite 3x3 matrix, got "
                f"shape {K.shape}"
            )
        if not (K[0, 0] > 0 and K[1, 1] > 0):
            raise ImitationError(
                f"{where}: camera_matrix needs fx, fy > 0, got fx={K[0, 0]}, "
                f"fy={K[1, 1]}"
            )
        if K[1, 0] != 0 or K[2, 0] != 0 or K[2, 1] != 0 or K[2, 2] != 1:
            raise ImitationError(
                f"{where}: camera_matrix must have the form [[fx, s, cx], "
                f"[0, fy, cy], [0, 0, 1]], got {K.tolist()}"
            )
        K.flags.writeable = False
        object.__setattr__(self, "matrix", K)
        try:
            D = np.array(self.distortion, dtype=float).ravel()
        except (TypeError, ValueError):
            raise ImitationError(
                f"{where}: distortion_coefficients are not numbers"
            ) from None
        if D.size == 0:
            D = np.zeros(5)
        if D.size not in DISTORTION_SIZES or not np.isfinite(D).all():
            raise ImitationError(
                f"{where}: distortion_coefficients must hold 4, 5, 8, 12 "
                f"or 14 finite numbers (OpenCV's model), got {D.size}"
            )
        D.flags.writeable = False
        object.__setattr__(self, "distortion", D)
        e = self.reprojection_error_px
        if e is not None:
            if not (np.isfinite(e) and e >= 0):
                raise ImitationError(
                    f"{where}: avg_reprojection_error must be a finite number "
                    f">= 0, got {e!r}"
                )
            object.__setattr__(self, "reprojection_error_px", float(e))
        if self.views is not None:
            if int(self.views) != self.views or self.views < 1:
                raise ImitationError(
                    f"{where}: views must be a positive integer, got "
                    f"{self.views!r}"
                )
            object.__setattr__(self, "views", int(self.views))

    def __eq__(self, other):
        if not isinstance(other, CameraCalibration):
            return NotImplemented
        return (
            (self.width, self.height) == (other.width, other.height)
            and np.array_equal(self.matrix, other.matrix)
            and np.array_equal(self.distortion, other.distortion)
            and self.reprojection_error_px == other.reprojection_error_px
            and self.views == other.views
        )

    __hash__ = None

    def _where(self):
        return "camera" if self.source is None else f"camera file {self.source}"

    @property
    def fx(self):
        return float(self.matrix[0, 0])

    @property
    def fy(self):
        return float(self.matrix[1, 1])

    @property
    def cx(self):
        return float(self.matrix[0, 2])

    @property
    def cy(self):
        return float(self.matrix[1, 2])

    def check_image_size(self, width, height, what="the images"):
        """Refuses images of another size than the calibration's.

        Intrinsics hold for one resolution only: a camera matrix from
        1280x720 frames used on 640x360 ones puts every marker twice as
        far away.

        Args:
            width, height: The images' size (pixels).
            what: Names the images in the message (a video file, a frame).

        Raises:
            ImitationError: naming the camera file, `what` and both sizes.
        """
        if (int(width), int(height)) != (self.width, self.height):
            raise ImitationError(
                f"{self._where()} is for {self.width}x{self.height} images, "
                f"but {what} are {int(width)}x{int(height)}; calibrate the "
                f"camera at the resolution it captures at"
            )


def check_image_size(camera, image, what="the images"):
    """`camera.check_image_size` for an image array ((H, W) or (H, W, C))."""
    shape = np.shape(image)
    camera.check_image_size(shape[1], shape[0], what)


def load_camera(path):
    """Reads a camera file: OpenCV FileStorage (YAML, XML, JSON) or ROS
    camera_info YAML (module docstring).

    Args:
        path: The file.

    Returns:
        A `CameraCalibration` whose `source` is `path`.

    Raises:
        ModelFileError: naming the file and, where one is at fault, the key
            (missing, of the wrong shape, or not a number).
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8", errors="replace")
    except FileNotFoundError:
        raise ModelFileError(f"camera file {path} does not exist") from None
    except IsADirectoryError:
        raise ModelFileError(
            f"camera file {path} is a folder, not a file"
        ) from None
    except OSError as e:
        raise ModelFileError(f"camera file {path}: {e.strerror or e}") from None
    head = text.lstrip()[:64]
    if head.startswith("%YAML:1.") or "!!opencv-matrix" in text:
        fields = _read_file_storage(path)
    elif head.startswith("<") or head.startswith("{"):
        fields = _read_file_storage(path)  # OpenCV's XML or JSON
    else:
        fields = _read_ros(path, text)
    try:
        return CameraCalibration(**fields, source=str(path))
    except ImitationError as e:
        raise ModelFileError(str(e)) from None


def save_camera(path, camera):
    """Writes `camera` as OpenCV FileStorage YAML, atomically.

    The keys are those of OpenCV's calibration sample: `calibration_time`,
    `image_width`, `image_height`, `camera_matrix`,
    `distortion_coefficients`, and `avg_reprojection_error` and
    `nr_of_frames` when known. `cv2.FileStorage` and every tool that reads
    the sample's files read it.

    Args:
        path: The output file.
        camera: A `CameraCalibration`.
    """
    fs = cv2.FileStorage(
        "",
        cv2.FILE_STORAGE_WRITE
        | cv2.FILE_STORAGE_MEMORY
        | cv2.FILE_STORAGE_FORMAT_YAML,
    )
    now = datetime.datetime.now(datetime.timezone.utc)
    fs.write("calibration_time", now.strftime("%Y-%m-%d %H:%M:%S UTC"))
    if camera.views is not None:
        fs.write("nr_of_frames", int(camera.views))
    fs.write("image_width", int(camera.width))
    fs.write("image_height", int(camera.height))
    fs.write("camera_matrix", np.array(camera.matrix, dtype=np.float64))
    fs.write(
        "distortion_coefficients",
        np.array(camera.distortion, dtype=np.float64).reshape(-1, 1),
    )
    if camera.reprojection_error_px is not None:
        fs.write("avg_reprojection_error", float(camera.reprojection_error_px))
    text = fs.releaseAndGetString()
    # OpenCV 5 heads its YAML "%YAML 1.2"; the calibration sample's files
    # (and every OpenCV since 2.x) read "%YAML:1.0", which 5.x reads too.
    first, rest = text.split("\n", 1)
    if first.startswith("%YAML"):
        text = "%YAML:1.0\n" + rest
    write_text_atomic(path, text)


def _read_file_storage(path):
    try:
        fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_READ)
    except (cv2.error, SystemError) as e:
        # The bindings raise a SystemError wrapping the parser's cv2.error.
        cause = e if isinstance(e, cv2.error) else e.__cause__ or e
        raise ModelFileError(
            f"camera file {path}: not a valid OpenCV FileStorage file ("
            f"{_cv_message(cause)})"
        ) from None
    if not fs.isOpened():
        raise ModelFileError(f"camera file {path}: OpenCV cannot open it")
    try:
        fields = {}
        for key, name in (("image_width", "width"), ("image_height", "height")):
            fields[name] = _fs_int(fs, path, key)
        fields["matrix"] = _fs_matrix(fs, path, "camera_matrix", (3, 3))
        D = _fs_matrix(fs, path, "distortion_coefficients", None)
        if 1 not in D.shape and D.size:
            raise ModelFileError(
                f"camera file {path}: distortion_coefficients must be a "
                f"row or a column, got {D.shape[0]}x{D.shape[1]}"
            )
        fields["distortion"] = D.ravel()
        node = fs.getNode("avg_reprojection_error")
        if not node.empty() and node.isReal():
            fields["reprojection_error_px"] = node.real()
        for key in ("nr_of_frames", "nframes"):
            node = fs.getNode(key)
            if not node.empty() and node.isInt() and node.real() >= 1:
                fields["views"] = int(node.real())
                break
        return fields
    finally:
        fs.release()


def _fs_int(fs, path, key):
    node = fs.getNode(key)
    if node.empty():
        raise ModelFileError(f"camera file {path}: no key {key!r}")
    if not (node.isInt() or node.isReal()):
        raise ModelFileError(
            f"camera file {path}: {key} must be an integer number of pixels"
        )
    value = node.real()
    if value != int(value) or value < 1:
        raise ModelFileError(
            f"camera file {path}: {key} must be a positive integer, got "
            f"{value:g}"
        )
    return int(value)


def _fs_matrix(fs, path, key, shape):
    node = fs.getNode(key)
    if node.empty():
        raise ModelFileError(f"camera file {path}: no key {key!r}")
    try:
        m = node.mat()
    except cv2.error as e:
        m = None
        detail = f" ({_cv_message(e)})"
    else:
        detail = ""
    if m is None and node.isSeq():  # a plain list of numbers
        values = [node.at(i) for i in range(node.size())]
        if all(v.isReal() or v.isInt() for v in values):
            m = np.array([[v.real() for v in values]])
    if m is None:
        raise ModelFileError(
            f"camera file {path}: {key} is not a matrix (an "
            f"!!opencv-matrix with rows, cols, dt and data){detail}"
        )
    m = np.asarray(m, dtype=float)
    if m.ndim == 1:
        m = m.reshape(1, -1)
    if m.ndim != 2:
        raise ModelFileError(
            f"camera file {path}: {key} must be a 2-D matrix, got shape "
            f"{m.shape}"
        )
    return _checked_matrix(path, key, m, shape)


def _cv_message(error):
    """The one-line reason of a cv2.error (its text spans lines): "line N:
    what" for a parse error."""
    parse = re.search(r"\(\d+\): ([^']*)'", str(error))
    if parse is not None:
        line = re.search(r"\((\d+)\): [^']*'", str(error)).group(1)
        return f"line {line}: {parse.group(1).strip()}"
    lines = [line.strip() for line in str(error).splitlines() if line.strip()]
    for line in lines:
        if "error:" in line:
            return line.split("error:", 1)[1].strip()
    return lines[-1] if lines else "unknown OpenCV error"


def _read_ros(path, text):
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        where = f" (line {mark.line + 1})" if mark is not None else ""
        raise ModelFileError(
            f"camera file {path}: not valid YAML{where}; a camera file is "
            f"OpenCV FileStorage YAML (%YAML:1.0) or ROS camera_info YAML"
        ) from None
    if not isinstance(data, dict):
        raise ModelFileError(
            f"camera file {path}: not a camera file (expected OpenCV "
            f"FileStorage YAML with a %YAML:1.0 header, or ROS camera_info "
            f"YAML with image_width, image_height, camera_matrix)"
        )
    if "image_width" in data or "camera_matrix" in data:
        keys = ("image_width", "image_height", "camera_matrix")
        dkey = "distortion_coefficients"
    elif "width" in data and ("K" in data or "k" in data):
        keys = ("width", "height", "K" if "K" in data else "k")
        dkey = "D" if "D" in data else "d"
    else:
        raise ModelFileError(
            f"camera file {path}: no key 'image_width' or 'camera_matrix' "
            f"(expected OpenCV FileStorage YAML with a %YAML:1.0 header, or "
            f"ROS camera_info YAML)"
        )
    width_key, height_key, matrix_key = keys
    fields = {}
    for key, name in ((width_key, "width"), (height_key, "height")):
        if key not in data:
            raise ModelFileError(f"camera file {path}: no key {key!r}")
        value = data[key]
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            raise ModelFileError(
                f"camera file {path}: {key} must be a positive integer, got "
                f"{value!r}"
            )
        fields[name] = value
    if matrix_key not in data:
        raise ModelFileError(f"camera file {path}: no key {matrix_key!r}")
    fields["matrix"] = _ros_matrix(path, matrix_key, data[matrix_key], (3, 3))
    model = data.get("distortion_model")
    if dkey not in data:
        raise ModelFileError(f"camera file {path}: no key {dkey!r}")
    D = _ros_matrix(path, dkey, data[dkey], None).ravel()
    if model is not None:
        if model not in ROS_DISTORTION_MODELS:
            raise ModelFileError(
                f"camera file {path}: distortion_model {model!r} is not "
                f"OpenCV's pinhole model; use "
                f"{' or '.join(ROS_DISTORTION_MODELS)}"
            )
        if D.size and D.size not in ROS_DISTORTION_MODELS[model]:
            raise ModelFileError(
                f"camera file {path}: distortion_model {model} takes "
                f"{ROS_DISTORTION_MODELS[model][0]} coefficients, {dkey} "
                f"has {D.size}"
            )
    fields["distortion"] = D
    return fields


def _ros_matrix(path, key, value, shape):
    """A ROS matrix: {rows, cols, data} or a flat list (a message's K, D)."""
    rows = cols = None
    if isinstance(value, dict):
        if "data" not in value:
            raise ModelFileError(f"camera file {path}: no key '{key}.data'")
        rows, cols = value.get("rows"), value.get("cols")
        value = value["data"]
        where = f"{key}.data"
    else:
        where = key
    if not isinstance(value, list) or not all(
        isinstance(v, (int, float)) and not isinstance(v, bool) for v in value
    ):
        raise ModelFileError(
            f"camera file {path}: {where} must be a list of numbers"
        )
    m = np.array(value, dtype=float)
    if rows is not None and cols is not None:
        if (
            not isinstance(rows, int)
            or not isinstance(cols, int)
            or rows * cols != m.size
        ):
            raise ModelFileError(
                f"camera file {path}: {key} says rows={rows}, cols={cols} "
                f"but has {m.size} numbers"
            )
        m = m.reshape(rows, cols)
    elif shape is not None:
        if m.size != shape[0] * shape[1]:
            raise ModelFileError(
                f"camera file {path}: {where} must hold "
                f"{shape[0] * shape[1]} numbers, got {m.size}"
            )
        m = m.reshape(shape)
    return _checked_matrix(path, key, m, shape)


def _checked_matrix(path, key, m, shape):
    """`m` (2-D) if it has `shape` (None: any) and only finite numbers."""
    if shape is not None and m.shape != shape:
        raise ModelFileError(
            f"camera file {path}: {key} must be {shape[0]}x{shape[1]}, got "
            f"{m.shape[0]}x{m.shape[1]}"
        )
    if not np.isfinite(m).all():
        raise ModelFileError(
            f"camera file {path}: {key} holds a non-finite number"
        )
    return m
