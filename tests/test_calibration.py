"""Camera calibration from ChArUco images rendered by a real Drake camera
(RgbdSensor + RenderEngineVtk) with known intrinsics: the board is a
textured plate (cv2.aruco's generateImage) on a free body, filmed from 10
known poses; the calibration recovers the focal length within 1% and the
principal point within 2 px. Also `drake-imitation calibrate` end to end,
the board spec, and the bad inputs."""

import subprocess
import sys

import cv2
import numpy as np
import pytest
from pydrake.geometry import (
    GeometryInstance,
    IllustrationProperties,
    Mesh,
    PerceptionProperties,
)
from pydrake.math import RigidTransform
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.multibody.tree import SpatialInertia
from pydrake.systems.framework import DiagramBuilder

from drake_imitation.core.capture.calibration import (
    MIN_VIEWS,
    calibrate,
    detect_board,
    image_paths,
    read_images,
)
from drake_imitation.core.capture.camera_file import load_camera
from drake_imitation.core.capture.charuco import (
    CharucoBoardSpec,
    write_board_mesh,
)
from drake_imitation.core.capture.compounds import rotation_about, transform
from drake_imitation.errors import ImitationError
from drake_imitation.systems.camera import CameraConfig, add_camera

pytestmark = pytest.mark.drake  # needs pydrake (see conftest.py)

SPEC_TEXT = "charuco:5x7:0.04:0.03:DICT_5X5_100"
SPEC = CharucoBoardSpec.parse(SPEC_TEXT)
# An off-centre principal point, so that "the image centre" is not right.
CAMERA = CameraConfig(
    position=(0.0, 0.0, 0.0),
    target=(0.0, 1.0, 0.0),
    width=640,
    height=480,
    focal=(610.0, 610.0),
    center=(331.0, 236.0),
)


# Texture pixels per board square. RenderEngineVtk samples a texture
# finer than the screen with aliased edges: at 100 (two texels a pixel
# here) the corners scatter 0.18 px RMS and a calibration of these views
# was 0.6 px off in cx; at 40 (under one texel a pixel) 0.10 px RMS.
PIXELS_PER_SQUARE = 40


def board_poses():
    """10 X_CB as a user takes them: the board 0.38-0.46 m away, filling a
    good part of the image, tilted 25-45 degrees about axes all round the
    optical axis, turned about it and shifted over the image."""
    poses = []
    w, h = SPEC.size
    for k in range(10):
        phi = 2 * np.pi * k / 10
        axis = [np.cos(phi), np.sin(phi), 0.0]
        R = rotation_about(axis, np.radians(25 + 20 * (k % 3) / 2))
        R = rotation_about([0, 0, 1], np.radians(15 * (k % 4) - 20)) @ R
        centre = np.array(
            [
                0.08 * np.cos(3 * phi),
                0.06 * np.sin(2 * phi),
                0.38 + 0.02 * (k % 5),
            ]
        )
        poses.append(transform(R, centre - R @ [w / 2, h / 2, 0.0]))
    return poses


def render_views(folder, poses):
    """Renders the board at each X_CB; returns (images, camera)."""
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
    body = plant.AddRigidBody(
        "charuco_board", SpatialInertia.SolidSphereWithMass(0.1, 0.1)
    )
    gi = GeometryInstance(
        RigidTransform(),
        Mesh(str(write_board_mesh(folder, SPEC, PIXELS_PER_SQUARE))),
        "board",
    )
    gi.set_illustration_properties(IllustrationProperties())
    gi.set_perception_properties(PerceptionProperties())
    plant.RegisterVisualGeometry(body, gi)
    plant.Finalize()
    camera = add_camera(builder, scene_graph, CAMERA)
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    plant_context = plant.GetMyContextFromRoot(context)
    camera_context = camera.imperfections.GetMyContextFromRoot(context)
    images = []
    for X_CB in poses:
        plant.SetFreeBodyPose(
            plant_context, body, RigidTransform(camera.X_WC @ X_CB)
        )
        rgba = camera.image_output.Eval(camera_context)
        images.append(np.array(rgba.data[:, :, :3]))
    return images, camera


@pytest.fixture(scope="module")
def rendered(tmp_path_factory):
    folder = tmp_path_factory.mktemp("charuco")
    poses = board_poses()
    images, camera = render_views(folder / "texture", poses)
    paths = []
    for k, image in enumerate(images):
        path = folder / f"view_{k:02d}.png"
        cv2.imwrite(str(path), cv2.cvtColor(image, cv2.COLOR_RGB2BGR))
        paths.append(path)
    return images, camera, poses, paths


def test_rendered_corners_are_where_the_true_pose_projects(rendered):
    """The rendering's truth holds: detected corners within 0.6 px (0.15
    px RMS) of the projection of the board's known pose with the
    renderer's K."""
    images, camera, poses, _ = rendered
    worst, squares = [], []
    for k, (image, X_CB) in enumerate(zip(images, poses, strict=True)):
        view, reason = detect_board(image, SPEC, f"view {k}")
        assert view is not None, reason
        assert len(view.ids) >= 16, (k, len(view.ids))
        p = X_CB[:3, :3] @ view.object_points.T + X_CB[:3, 3:4]
        uv = camera.camera_matrix @ p
        error = np.linalg.norm((uv[:2] / uv[2]).T - view.image_points, axis=1)
        worst.append(error.max())
        squares.extend(error**2)
    rms = np.sqrt(np.mean(squares))
    print("corner error px: rms", rms, "worst per view", np.round(worst, 3))
    assert max(worst) < 0.6
    assert rms < 0.15


def test_calibration_recovers_the_renderers_intrinsics(rendered):
    images, camera, _, _ = rendered
    result = calibrate(((f"view {k}", im) for k, im in enumerate(images)), SPEC)
    K = result.camera.matrix
    truth = camera.camera_matrix
    print(
        "fx, fy, cx, cy:",
        np.round([K[0, 0], K[1, 1], K[0, 2], K[1, 2]], 3),
        "truth:",
        [truth[0, 0], truth[1, 1], truth[0, 2], truth[1, 2]],
        "rms px:",
        round(result.camera.reprojection_error_px, 4),
        "distortion:",
        np.round(result.camera.distortion, 5),
    )
    assert abs(K[0, 0] / truth[0, 0] - 1) < 0.01
    assert abs(K[1, 1] / truth[1, 1] - 1) < 0.01
    assert abs(K[0, 2] - truth[0, 2]) < 2.0
    assert abs(K[1, 2] - truth[1, 2]) < 2.0
    assert result.camera.distortion[4] == 0.0  # k3 held
    assert (result.camera.width, result.camera.height) == (640, 480)
    assert result.camera.views == 10 and not result.skipped
    assert result.camera.reprojection_error_px < 0.3
    assert result.view_errors_px.shape == (10,)


def run_cli(*args):
    return subprocess.run(
        [sys.executable, "-m", "drake_imitation.cli", *map(str, args)],
        capture_output=True,
        text=True,
        timeout=300,
    )


def test_calibrate_command_writes_the_camera_file(rendered, tmp_path):
    _, camera, _, paths = rendered
    # One image without the board is skipped and named.
    blank = tmp_path / "blank.png"
    cv2.imwrite(str(blank), np.full((480, 640), 128, np.uint8))
    out = tmp_path / "camera.yaml"
    result = run_cli(
        "calibrate", *paths, blank, "--board", SPEC_TEXT, "-o", out
    )
    assert result.returncode == 0, result.stderr
    assert "10 of 11 images" in result.stdout
    assert "blank.png" in result.stdout
    assert "RMS reprojection error" in result.stdout
    loaded = load_camera(out)
    assert abs(loaded.fx / camera.camera_matrix[0, 0] - 1) < 0.01
    assert abs(loaded.cx - camera.camera_matrix[0, 2]) < 2.0
    assert loaded.views == 10
    assert out.read_text().startswith("%YAML:1.0")
    # The same folder as a folder argument; an existing output is kept
    # without --overwrite.
    before = out.read_bytes()
    result = run_cli(
        "calibrate", paths[0].parent, "--board", SPEC_TEXT, "-o", out
    )
    assert result.returncode == 2
    assert "exists" in result.stderr and "--overwrite" in result.stderr
    assert out.read_bytes() == before
    result = run_cli(
        "calibrate",
        paths[0].parent,
        "--board",
        SPEC_TEXT,
        "-o",
        out,
        "--overwrite",
    )
    assert result.returncode == 0, result.stderr
    assert "10 of 10 images" in result.stdout


def test_bad_images_are_named(rendered, tmp_path):
    images, _, _, paths = rendered
    broken = tmp_path / "broken.png"
    broken.write_bytes(b"not a png at all")
    out = tmp_path / "camera.yaml"
    result = run_cli(
        "calibrate", paths[0], broken, "--board", SPEC_TEXT, "-o", out
    )
    assert result.returncode == 2
    assert f"image {broken} cannot be read" in result.stderr
    assert "Traceback" not in result.stderr
    assert not out.exists()
    # An image of another size: both files and both sizes named.
    small = tmp_path / "small.png"
    cv2.imwrite(str(small), cv2.resize(images[1], (320, 240)))
    result = run_cli(
        "calibrate", paths[0], small, "--board", SPEC_TEXT, "-o", out
    )
    assert result.returncode == 2
    line = result.stderr.strip()
    assert f"image {small} is 320x240, but {paths[0]} is 640x480" in line
    assert not out.exists()
    result = run_cli(
        "calibrate", tmp_path / "nope.png", "--board", SPEC_TEXT, "-o", out
    )
    assert result.returncode == 2
    assert "nope.png does not exist" in result.stderr


def test_too_few_views_says_how_many_and_which(rendered):
    images, _, _, _ = rendered
    blank = np.full((480, 640), 200, np.uint8)
    named = [("a.png", images[0]), ("b.png", images[1]), ("c.png", blank)]
    with pytest.raises(ImitationError) as e:
        calibrate(named, SPEC)
    text = str(e.value)
    assert "found in 2 of 3 images (only in a.png, b.png)" in text
    assert f"at least {MIN_VIEWS} views" in text
    with pytest.raises(
        ImitationError, match=r"found in 0 of 1 image \(in none"
    ):
        calibrate([("c.png", blank)], SPEC)
    # The wrong board: markers of another dictionary are not this board's.
    other = CharucoBoardSpec.parse("charuco:5x7:0.04:0.03:DICT_4X4_50")
    with pytest.raises(ImitationError, match="found in 0 of 2"):
        calibrate(named[:2], other)


def test_calibration_size_is_checked_against_the_frames(rendered, tmp_path):
    images, _, _, _ = rendered
    result = calibrate(((str(k), im) for k, im in enumerate(images)), SPEC)
    result.camera.check_image_size(640, 480)
    with pytest.raises(ImitationError, match="640x480 images, but .* 1280x720"):
        result.camera.check_image_size(1280, 720, what="the frames of v.mp4")


@pytest.mark.parametrize(
    "text, message",
    [
        ("charuco:5x7:0.04:0.03", "expected charuco:SXxSY:SQUARE_M:MARKER_M"),
        ("chess:5x7:0.04:0.03:DICT_5X5_100", "board type 'chess'"),
        ("charuco:5by7:0.04:0.03:DICT_5X5_100", "squares '5by7' must be SXxSY"),
        ("charuco:1x7:0.04:0.03:DICT_5X5_100", "squares_x must be at least 2"),
        ("charuco:5x7:4cm:0.03:DICT_5X5_100", "square length '4cm' is not"),
        ("charuco:5x7:0.04:-0.03:DICT_5X5_100", "marker length '-0.03' must"),
        ("charuco:5x7:40:30:DICT_5X5_100", "over a metre"),
        ("charuco:5x7:0.03:0.04:DICT_5X5_100", "marker length 0.04 m must be"),
        ("charuco:5x7:0.04:0.03:DICT_5X5_1000000", "unknown marker dictionary"),
        ("charuco:20x20:0.04:0.03:DICT_4X4_50", "has 50 markers; a 20x20"),
    ],
)
def test_bad_board_spec_names_the_part(text, message):
    with pytest.raises(ImitationError) as e:
        CharucoBoardSpec.parse(text)
    assert message in str(e.value)
    assert repr(text) in str(e.value)


def test_board_spec_round_trips_and_cli_names_it(tmp_path):
    assert str(SPEC) == SPEC_TEXT
    assert SPEC.num_corners == 24
    assert SPEC.size == pytest.approx((0.2, 0.28))
    result = run_cli(
        "calibrate",
        tmp_path,
        "--board",
        "charuco:5x7:0.04",
        "-o",
        tmp_path / "c.yaml",
    )
    assert result.returncode == 2
    assert "--board" in result.stderr and "3 parts" in result.stderr
    result = run_cli(
        "calibrate", tmp_path, "--board", SPEC_TEXT, "-o", tmp_path / "c.xml"
    )
    assert result.returncode == 2
    assert "name it .yaml or .yml" in result.stderr


def test_image_paths_expand_folders(tmp_path):
    for name in ("b.png", "a.JPG", "notes.txt"):
        (tmp_path / name).write_bytes(b"")
    assert [p.name for p in image_paths([tmp_path])] == ["a.JPG", "b.png"]
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(ImitationError, match="holds no image files"):
        image_paths([empty])
    with pytest.raises(ImitationError, match="cannot be read"):
        list(read_images([tmp_path / "b.png"]))


def test_corners_on_one_line_are_no_view():
    """A strip of the printed board that shows one row of corners fixes no
    homography: refused with the reason, whatever the count."""
    spec = CharucoBoardSpec.parse("charuco:8x5:0.04:0.03:DICT_5X5_100")
    image = spec.image(pixels_per_square=100, margin_squares=0.5)
    full, reason = detect_board(image, spec)
    assert reason is None and len(full.ids) == spec.num_corners
    # Square rows 0 and 1 (y 50..250 px): their markers, and the 7 corners
    # between them at y = 150.
    strip = np.full((260, image.shape[1]), 255, np.uint8)
    strip[20:220] = image[50:250]
    view, reason = detect_board(strip, spec, "strip")
    assert view is None
    assert reason == "the 7 board corners found lie on one line"
