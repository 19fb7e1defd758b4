"""detect_markers on images rendered by a real Drake RgbdSensor
(RenderEngineVtk) of markers placed by add_markers_to_plant: every marker
found, corners within 1 pixel of the projected true corners, poses right;
image formats and bad input."""

import numpy as np
import pytest
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.systems.framework import DiagramBuilder

from drake_imitation.core.capture.compounds import (
    MarkerCompound,
    rotation_about,
    transform,
)
from drake_imitation.core.capture.dictionaries import (
    dictionary_names,
    marker_texture,
    texture_cells,
)
from drake_imitation.core.capture.markers import (
    detect_markers,
    marker_object_points,
    to_grey_uint8,
)
from drake_imitation.core.capture.rig import MarkerSet
from drake_imitation.errors import ImitationError
from drake_imitation.systems.camera import (
    CameraConfig,
    add_camera,
    add_markers_to_plant,
    true_marker_poses,
)

pytestmark = pytest.mark.drake  # needs pydrake (see conftest.py)

LENGTH = 0.08
CAMERA = CameraConfig(
    position=(0.0, -1.5, 0.0), target=(0.0, 0.0, 0.0), fov_y=np.radians(40.0)
)


def board(ids, seed=0, max_tilt=0.8):
    """12 markers on a 4 x 3 grid in the plane y = 0, each tilted by up to
    `max_tilt` rad about a random axis in that plane, facing -y."""
    rng = np.random.default_rng(seed)
    X_SM = {}
    face_camera = rotation_about([1, 0, 0], np.pi / 2)  # +z of M -> -y
    for k, marker_id in enumerate(ids):
        axis = rng.normal(size=3)
        axis[1] = 0.0
        tilt = rotation_about(axis, rng.uniform(0.2, max_tilt))
        p = [(k % 4 - 1.5) * 0.2, rng.uniform(-0.1, 0.1), (k // 4 - 1) * 0.2]
        X_SM[marker_id] = transform(tilt @ face_camera, p)
    return MarkerCompound("board", X_SM, {i: LENGTH for i in ids})


def render_board(tmp_path, dictionary, ids, with_markers=True):
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
    markers = MarkerSet(
        dictionary, {"board": board(ids)}, {"board": (None, "world")}
    )
    mounts = (
        add_markers_to_plant(plant, markers, tmp_path) if with_markers else {}
    )
    plant.Finalize()
    camera = add_camera(builder, scene_graph, CAMERA)
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    image = camera.image_output.Eval(
        camera.imperfections.GetMyContextFromRoot(context)
    )
    truth = true_marker_poses(
        plant.get_body_poses_output_port().Eval(
            plant.GetMyContextFromRoot(context)
        ),
        mounts,
    )
    return np.array(image.data), camera, truth


def projected(camera, X_WM, length):
    X_CM = np.linalg.inv(camera.X_WC) @ X_WM
    p = X_CM[:3, :3] @ marker_object_points(length).T + X_CM[:3, 3:4]
    uv = camera.camera_matrix @ p
    return (uv[:2] / uv[2]).T


@pytest.fixture(scope="module")
def aruco_board(tmp_path_factory):
    return render_board(
        tmp_path_factory.mktemp("tex"), "DICT_4X4_50", list(range(3, 15))
    )


@pytest.mark.parametrize(
    "dictionary,ids",
    [
        ("DICT_4X4_50", list(range(3, 15))),
        (
            "DICT_APRILTAG_36h11",
            [0, 5, 17, 42, 99, 100, 200, 250, 300, 400, 500, 586],
        ),
    ],
)
def test_every_marker_found_with_subpixel_corners(
    tmp_path, aruco_board, dictionary, ids
):
    if dictionary == "DICT_4X4_50":
        image, camera, truth = aruco_board
    else:
        image, camera, truth = render_board(tmp_path, dictionary, ids)
    found = detect_markers(
        image,
        camera.camera_matrix,
        None,
        dictionary=dictionary,
        marker_length=LENGTH,
    )
    assert sorted(d.id for d in found) == sorted(ids)
    errors, position, angle = [], [], []
    for d in found:
        true = projected(camera, truth[d.id], LENGTH)
        errors.append(np.linalg.norm(d.corners - true, axis=1).max())
        X_WM = camera.X_WC @ d.X_CM
        position.append(np.linalg.norm(X_WM[:3, 3] - truth[d.id][:3, 3]))
        R = X_WM[:3, :3].T @ truth[d.id][:3, :3]
        angle.append(np.arccos(np.clip((np.trace(R) - 1) / 2, -1, 1)))
        assert 0 < d.visibility <= 1
        assert d.covariance.shape == (6, 6)
        assert np.all(np.linalg.eigvalsh(d.covariance) > 0)
    print(
        dictionary,
        "corner error px: max",
        max(errors),
        "mean",
        np.mean(errors),
        "position rmse m",
        np.sqrt(np.mean(np.square(position))),
        "max",
        max(position),
        "angle median rad",
        np.median(angle),
    )
    assert max(errors) < 1.0, errors
    # 8 cm markers at 1.5 m (about 35 px): depth is the weak direction.
    assert np.sqrt(np.mean(np.square(position))) < 0.012, position
    assert max(position) < 0.025, position
    assert np.median(angle) < 0.05, angle


def test_empty_image_has_no_marker(tmp_path):
    image, camera, _ = render_board(
        tmp_path, "DICT_4X4_50", list(range(12)), with_markers=False
    )
    assert (
        detect_markers(
            image,
            camera.camera_matrix,
            None,
            dictionary="DICT_4X4_50",
            marker_length=LENGTH,
        )
        == []
    )
    blank = np.full((480, 640), 255, np.uint8)
    assert (
        detect_markers(
            blank,
            camera.camera_matrix,
            None,
            dictionary="DICT_4X4_50",
            marker_length=LENGTH,
        )
        == []
    )


def test_grey_colour_uint8_float_give_the_same_markers(aruco_board):
    image, camera, _ = aruco_board
    K = camera.camera_matrix

    def ids_and_corners(img):
        found = detect_markers(
            img, K, None, dictionary="DICT_4X4_50", marker_length=LENGTH
        )
        return [d.id for d in found], np.array([d.corners for d in found])

    ref_ids, ref = ids_and_corners(image)
    grey = to_grey_uint8(image)
    for variant in (
        image[:, :, :3],
        grey,
        grey[:, :, None],
        image.astype(np.float32) / 255.0,
        grey.astype(np.float64) / 255.0,
    ):
        ids, corners = ids_and_corners(variant)
        assert ids == ref_ids
        np.testing.assert_allclose(corners, ref, atol=0.05)


@pytest.mark.parametrize(
    "bad,what",
    [
        (np.zeros((480, 640, 2), np.uint8), "shape"),
        (np.zeros((4, 480, 640, 3), np.uint8), "shape"),
        (np.zeros(100, np.uint8), "shape"),
        (np.zeros((480, 640), np.int32), "dtype"),
        (np.zeros((480, 640), bool), "dtype"),
        (np.zeros((0, 640), np.uint8), "empty"),
        (np.full((10, 10), np.nan), "NaN"),
    ],
)
def test_bad_images_raise(bad, what):
    with pytest.raises(ImitationError, match=what):
        detect_markers(
            bad, np.eye(3), None, dictionary="DICT_4X4_50", marker_length=0.05
        )


def test_unknown_dictionary_and_bad_arguments_raise():
    image = np.zeros((48, 64), np.uint8)
    with pytest.raises(ImitationError, match="DICT_4X4_50.*DICT_APRILTAG"):
        detect_markers(
            image, np.eye(3), None, dictionary="DICT_5X5_7", marker_length=0.05
        )
    with pytest.raises(ImitationError, match="marker_length"):
        detect_markers(
            image, np.eye(3), None, dictionary="DICT_4X4_50", marker_length=-1.0
        )
    with pytest.raises(ImitationError, match="camera_matrix"):
        detect_markers(
            image,
            np.zeros((2, 2)),
            None,
            dictionary="DICT_4X4_50",
            marker_length=0.05,
        )
    with pytest.raises(ImitationError, match="not in DICT_4X4_50"):
        marker_texture("DICT_4X4_50", 50, 100)


def test_every_opencv_dictionary_round_trips_through_its_texture():
    K = np.array([[400.0, 0, 99.5], [0, 400.0, 99.5], [0, 0, 1]])
    names = dictionary_names()
    assert "DICT_APRILTAG_36h11" in names and "DICT_4X4_50" in names
    for name in names:
        texture = marker_texture(name, 1, 120)
        inner, total = texture_cells(name)
        assert texture.shape[0] == texture.shape[1]
        assert texture.shape[0] % total == 0
        image = np.full((200, 200), 255, np.uint8)
        n = texture.shape[0]
        image[
            100 - n // 2 : 100 - n // 2 + n, 100 - n // 2 : 100 - n // 2 + n
        ] = texture
        found = detect_markers(
            image, K, None, dictionary=name, marker_length=0.05
        )
        assert [d.id for d in found] == [1], name
        # Frontal: the normal points at the camera.
        assert found[0].cos_view_angle > 0.99


def test_visibility_grows_with_size_and_frontality():
    K = np.array([[500.0, 0, 159.5], [0, 500.0, 119.5], [0, 0, 1]])
    texture = marker_texture("DICT_4X4_50", 7, 80)
    small = np.full((240, 320), 255, np.uint8)
    small[80:160, 120:200] = texture
    import cv2

    big = np.full((240, 320), 255, np.uint8)
    big[20:220, 60:260] = cv2.resize(
        texture, (200, 200), interpolation=cv2.INTER_NEAREST
    )
    v_small, v_big = (
        detect_markers(
            i, K, None, dictionary="DICT_4X4_50", marker_length=0.05
        )[0].visibility
        for i in (small, big)
    )
    assert 0 < v_small < v_big <= 1.0
