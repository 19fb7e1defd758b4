"""Camera files: OpenCV FileStorage YAML written and read back (by us and
by cv2.FileStorage itself), the OpenCV calibration sample's files and ROS
camera_info YAML read, and every bad file refused naming file and key."""

import cv2
import numpy as np
import pytest

from drake_imitation.core.capture.camera_file import (
    CameraCalibration,
    check_image_size,
    load_camera,
    save_camera,
)
from drake_imitation.errors import ImitationError, ModelFileError

K = [[612.5, 0.0, 318.25], [0.0, 611.75, 241.5], [0.0, 0.0, 1.0]]
D = [0.11, -0.23, 0.0012, -0.0007, 0.05]

# What OpenCV's samples/cpp/calibration.cpp writes (OpenCV 4.x: the
# header "%YAML:1.0", the distortion a 5x1 column).
OPENCV_SAMPLE = """%YAML:1.0
---
calibration_time: "Thu 17 Dec 2026 10:00:00 UTC"
nframes: 14
image_width: 640
image_height: 480
board_width: 9
board_height: 6
square_size: 2.5000000372529030e-02
flags: 0
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 6.1250000000000000e+02, 0., 3.1825000000000000e+02, 0.,
       6.1175000000000000e+02, 2.4150000000000000e+02, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 5
   cols: 1
   dt: d
   data: [ 1.1000000000000000e-01, -2.3000000000000001e-01,
       1.1999999999999999e-03, -6.9999999999999999e-04,
       5.0000000000000003e-02 ]
avg_reprojection_error: 3.1e-01
"""

# What ROS's camera_calibration (camera_calibration_parsers) writes.
ROS_CAMERA_INFO = """image_width: 640
image_height: 480
camera_name: narrow_stereo
camera_matrix:
  rows: 3
  cols: 3
  data: [612.5, 0, 318.25, 0, 611.75, 241.5, 0, 0, 1]
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data: [0.11, -0.23, 0.0012, -0.0007, 0.05]
rectification_matrix:
  rows: 3
  cols: 3
  data: [1, 0, 0, 0, 1, 0, 0, 0, 1]
projection_matrix:
  rows: 3
  cols: 4
  data: [612.5, 0, 318.25, 0, 0, 611.75, 241.5, 0, 0, 0, 1, 0]
"""


def test_save_then_load_gives_the_same_camera(tmp_path):
    camera = CameraCalibration(
        640, 480, K, D, reprojection_error_px=0.31, views=14
    )
    path = tmp_path / "camera.yaml"
    save_camera(path, camera)
    text = path.read_text()
    assert text.startswith("%YAML:1.0\n")
    loaded = load_camera(path)
    assert loaded == camera
    assert loaded.source == str(path)
    # Doubles survive the text exactly.
    assert np.array_equal(loaded.matrix, np.array(K))
    assert np.array_equal(loaded.distortion, np.array(D))
    # OpenCV itself reads it, under the sample's key names.
    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_READ)
    assert fs.getNode("image_width").real() == 640
    assert fs.getNode("image_height").real() == 480
    np.testing.assert_array_equal(fs.getNode("camera_matrix").mat(), K)
    np.testing.assert_array_equal(
        fs.getNode("distortion_coefficients").mat().ravel(), D
    )
    assert fs.getNode("avg_reprojection_error").real() == 0.31
    fs.release()
    # Nothing but the file: no temporary left beside it.
    assert [p.name for p in tmp_path.iterdir()] == ["camera.yaml"]


def test_reads_opencv_calibration_sample_file(tmp_path):
    path = tmp_path / "out_camera_data.yml"
    path.write_text(OPENCV_SAMPLE)
    camera = load_camera(path)
    assert (camera.width, camera.height) == (640, 480)
    np.testing.assert_allclose(camera.matrix, K, rtol=1e-15)
    np.testing.assert_allclose(camera.distortion, D, rtol=1e-15)
    assert camera.reprojection_error_px == pytest.approx(0.31)
    assert camera.views == 14
    assert (camera.fx, camera.fy, camera.cx, camera.cy) == (
        612.5,
        611.75,
        318.25,
        241.5,
    )


def test_reads_opencv_5_header_and_xml(tmp_path):
    camera = CameraCalibration(1280, 720, K, D[:4])
    for name, flags in (
        ("c.yaml", cv2.FILE_STORAGE_FORMAT_YAML),
        ("c.xml", cv2.FILE_STORAGE_FORMAT_XML),
    ):
        path = tmp_path / name
        fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_WRITE | flags)
        fs.write("image_width", 1280)
        fs.write("image_height", 720)
        fs.write("camera_matrix", np.array(K))
        fs.write("distortion_coefficients", np.array([D[:4]]))
        fs.release()
        assert load_camera(path) == camera, name


def test_reads_ros_camera_info(tmp_path):
    path = tmp_path / "ost.yaml"
    path.write_text(ROS_CAMERA_INFO)
    camera = load_camera(path)
    assert camera == CameraCalibration(640, 480, K, D)
    # A CameraInfo message as `ros2 topic echo --once` prints it.
    path.write_text(
        "header:\n  frame_id: camera\nheight: 480\nwidth: 640\n"
        "distortion_model: rational_polynomial\n"
        f"d: {D + [0.0, 0.0, 0.001]}\n"
        f"k: {sum(K, [])}\n"
    )
    camera = load_camera(path)
    assert (camera.width, camera.height) == (640, 480)
    np.testing.assert_array_equal(camera.matrix, K)
    np.testing.assert_array_equal(camera.distortion, D + [0.0, 0.0, 0.001])


@pytest.mark.parametrize(
    "text, message",
    [
        (
            OPENCV_SAMPLE.replace("image_width: 640\n", ""),
            "no key 'image_width'",
        ),
        (
            OPENCV_SAMPLE.replace("camera_matrix:", "camera_mat:"),
            "no key 'camera_matrix'",
        ),
        (
            OPENCV_SAMPLE.replace("rows: 3\n   cols: 3", "rows: 1\n   cols: 9"),
            "camera_matrix must be 3x3, got 1x9",
        ),
        (
            OPENCV_SAMPLE.replace("image_height: 480", "image_height: -4"),
            "image_height must be a positive integer",
        ),
        (
            OPENCV_SAMPLE.split("distortion_coefficients:")[0]
            + "distortion_coefficients: !!opencv-matrix\n   rows: 1\n"
            "   cols: 3\n   dt: d\n   data: [ 0.1, 0.2, 0.3 ]\n",
            "distortion_coefficients must hold 4, 5, 8, 12 or 14",
        ),
        (
            OPENCV_SAMPLE.replace("6.1250000000000000e+02", "-612.5"),
            "camera_matrix needs fx, fy > 0",
        ),
        (
            OPENCV_SAMPLE.replace(
                "camera_matrix: !!opencv-matrix", "x: ["
            ).replace(
                "distortion_coefficients:", " a: 3\ndistortion_coefficients:"
            ),
            "not a valid OpenCV FileStorage file (line",
        ),
        (
            ROS_CAMERA_INFO.replace(
                "distortion_model: plumb_bob", "distortion_model: equidistant"
            ),
            "distortion_model 'equidistant' is not OpenCV's pinhole model",
        ),
        (
            ROS_CAMERA_INFO.replace(
                "rows: 3\n  cols: 3\n  data: [612",
                "rows: 2\n  cols: 3\n  data: [612",
            ),
            "camera_matrix says rows=2, cols=3 but has 9 numbers",
        ),
        (
            ROS_CAMERA_INFO.replace("image_height: 480\n", ""),
            "no key 'image_height'",
        ),
        (
            ROS_CAMERA_INFO.replace(
                "data: [0.11, -0.23, 0.0012, -0.0007, 0.05]",
                "data: [0.11, -0.23, 0.0012]",
            ).replace("cols: 5", "cols: 3"),
            "distortion_model plumb_bob takes 5 coefficients",
        ),
        (
            ROS_CAMERA_INFO.replace("[612.5, 0, 318.25", "[612.5, 0, .nan"),
            "camera_matrix holds a non-finite number",
        ),
        ("- just\n- a list\n", "not a camera file"),
        ("width: [640\n", "not valid YAML (line"),
        ("image: foo.png\n", "no key 'image_width' or 'camera_matrix'"),
    ],
)
def test_bad_camera_file_names_file_and_key(tmp_path, text, message):
    path = tmp_path / "camera.yaml"
    path.write_text(text)
    with pytest.raises(ModelFileError) as e:
        load_camera(path)
    assert str(path) in str(e.value)
    assert message in str(e.value)
    assert "\n" not in str(e.value)


def test_missing_camera_file(tmp_path):
    with pytest.raises(
        ModelFileError, match="camera file .*nope.yaml does not exist"
    ):
        load_camera(tmp_path / "nope.yaml")
    with pytest.raises(ModelFileError, match="is a folder"):
        load_camera(tmp_path)


def test_image_size_check_names_both_sizes(tmp_path):
    path = tmp_path / "camera.yaml"
    save_camera(path, CameraCalibration(1280, 720, K, D))
    camera = load_camera(path)
    camera.check_image_size(1280, 720)
    check_image_size(camera, np.zeros((720, 1280, 3), np.uint8))
    with pytest.raises(ImitationError) as e:
        camera.check_image_size(640, 480, what="the frames of video.mp4")
    text = str(e.value)
    assert str(path) in text and "1280x720" in text and "640x480" in text
    assert "video.mp4" in text
    with pytest.raises(
        ImitationError, match="1280x720 images, but frame 3 are 720x1280"
    ):
        check_image_size(camera, np.zeros((1280, 720)), what="frame 3")


def test_camera_fields_are_checked():
    with pytest.raises(ImitationError, match="image width must be a positive"):
        CameraCalibration(0, 480, K, D)
    with pytest.raises(ImitationError, match="must have the form"):
        CameraCalibration(640, 480, [[500, 0, 320], [0, 500, 240], [0, 0, 2]])
    with pytest.raises(
        ImitationError, match="distortion_coefficients must hold"
    ):
        CameraCalibration(640, 480, K, [0.1, 0.2, 0.3])
    camera = CameraCalibration(640, 480, K, [])
    np.testing.assert_array_equal(camera.distortion, np.zeros(5))
    with pytest.raises(ValueError):
        camera.matrix[0, 0] = 1.0  # read-only, like the frozen fields
