"""Marker detection on frames degraded like a webcam's (issue 18): real
Drake renders of the arm, darkened, noised, blurred, JPEG-compressed and
shrunk (`core.capture.degradation`); recall above the floors measured
here and not a single wrong id, for the webcam parameters and for the
tracker's upscaled second pass. The full table is tools/detection_recall.py.
"""

import dataclasses

import numpy as np
import pytest
from marker_scene import Q0, Scene

from drake_imitation.core.capture.degradation import WEBCAM as RENDERED_WEBCAM
from drake_imitation.core.capture.degradation import (
    Degradation,
    degrade,
    scale_camera_matrix,
    scale_points,
    score_detections,
    true_marker_corners,
)
from drake_imitation.core.capture.markers import (
    WEBCAM_PARAMETERS,
    MarkerDetector,
)
from drake_imitation.core.capture.tracking import CompoundTracker
from drake_imitation.errors import ImitationError

pytestmark = pytest.mark.drake  # needs pydrake (see conftest.py)

Q1 = np.array([0.7, 0.35, 0.3, 1.2, 0.4, 0.2, 0.1])

# The webcam's degradations at the render's own scale.
WEBCAM = dataclasses.replace(RENDERED_WEBCAM, scale=1.0)


@pytest.fixture(scope="module")
def frames(tmp_path_factory):
    """1 s of the arm reaching from Q0 towards Q1 at 30 Hz: (t, RGBA
    pixels, true corners, the ids a clean render shows)."""
    scene = Scene(tmp_path_factory.mktemp("markers"))
    detector = MarkerDetector(scene.marker_set.dictionary)
    out = []
    for k in range(30):
        t = k / 30
        s = 0.5 - 0.5 * np.cos(np.pi * t)
        image = scene.render((1 - s) * Q0 + s * Q1, t)
        pixels = np.array(image.data, copy=True)
        corners = true_marker_corners(
            scene.true_marker_poses(),
            scene.camera.X_WC,
            scene.camera.camera_matrix,
            scene.marker_set.lengths,
        )
        ids, found, _ = detector.detect_corners(pixels)
        right, wrong = score_detections(ids, found, corners, set(corners))
        assert not wrong
        out.append((t, pixels, corners, right))
    return scene, out


def recall(detector, frames, degradation, seed=0):
    rng = np.random.default_rng(seed)
    found = wrong = expected = 0
    widths = []
    for _, pixels, corners, ids in frames:
        image = degrade(pixels, degradation, rng)
        scaled = {
            i: scale_points(c, degradation.scale) for i, c in corners.items()
        }
        got, c, _ = detector.detect_corners(image)
        right, bad = score_detections(got, c, scaled, ids)
        found, wrong, expected = (
            found + len(right),
            wrong + len(bad),
            expected + len(ids),
        )
        widths += [
            np.linalg.norm(np.roll(scaled[i], -1, 0) - scaled[i], axis=1).mean()
            for i in ids
        ]
    return found / expected, wrong, (min(widths), max(widths))


# Measured (30 frames, 176 markers expected): at full size (markers 25-33
# px wide) default 0.938, webcam 0.955; at 0.7 (17-23 px) default 0.710,
# webcam 0.835; no wrong id anywhere.
FLOORS = {1.0: 0.93, 0.7: 0.80}


@pytest.mark.parametrize("scale", [1.0, 0.7])
def test_webcam_parameters_find_degraded_markers_without_a_wrong_id(
    frames, scale
):
    scene, frames = frames
    g = dataclasses.replace(WEBCAM, scale=scale)
    default = recall(MarkerDetector(scene.marker_set.dictionary), frames, g)
    webcam = recall(
        MarkerDetector(
            scene.marker_set.dictionary, parameters=WEBCAM_PARAMETERS
        ),
        frames,
        g,
    )
    print(f"scale {scale}: default {default}, webcam {webcam}")
    assert default[1] == 0 and webcam[1] == 0
    assert webcam[0] >= FLOORS[scale]
    assert webcam[0] >= default[0]
    low, high = webcam[2]
    assert 15 <= low and high <= 40  # a webcam's marker sizes


def test_second_pass_finds_markers_the_first_misses(frames):
    scene, frames = frames
    g = dataclasses.replace(WEBCAM, scale=0.7)
    K = scale_camera_matrix(scene.camera.camera_matrix, g.scale)
    results = {}
    for label, second in (("first pass only", None), ("second pass", 2.0)):
        tracking = CompoundTracker(
            scene.marker_set,
            K,
            scene.camera.X_WC,
            30.0,
            detector_parameters=WEBCAM_PARAMETERS,
            second_pass_scale=second,
        )
        state = tracking.initial_state()
        rng = np.random.default_rng(0)
        found = wrong = expected = 0
        for t, pixels, corners, ids in frames:
            tracking.process(state, degrade(pixels, g, rng), t)
            scaled = {i: scale_points(c, g.scale) for i, c in corners.items()}
            got = [d.id for d in state.detections]
            c = np.array([d.corners for d in state.detections]).reshape(
                -1, 4, 2
            )
            right, bad = score_detections(got, c, scaled, ids)
            found, wrong, expected = (
                found + len(right),
                wrong + len(bad),
                expected + len(ids),
            )
        results[label] = (
            found / expected,
            wrong,
            state.stats.get("second_pass_markers", 0),
        )
    print(results)
    # Measured: 0.835 with the first pass alone, 0.898 with the second
    # (11 markers found by it), no wrong id.
    first, second = results["first pass only"], results["second pass"]
    assert first[1] == 0 and second[1] == 0
    assert second[2] > 0
    assert second[0] >= 0.87 and second[0] > first[0]


def test_degradation_keeps_shape_and_checks_its_input():
    image = np.full((48, 64, 4), 200, np.uint8)
    out = degrade(
        image,
        Degradation("d", scale=0.5, jpeg_quality=50),
        np.random.default_rng(0),
    )
    assert out.shape == (24, 32, 3) and out.dtype == np.uint8
    dark = degrade(image, Degradation("d", gain=0.5), np.random.default_rng(0))
    assert abs(int(dark[0, 0, 0]) - 100) <= 1
    with pytest.raises(ImitationError, match="jpeg_quality"):
        Degradation("d", jpeg_quality=101)
    with pytest.raises(ImitationError, match="uint8"):
        degrade(image.astype(float), WEBCAM, np.random.default_rng(0))
    # Pixel centres: the centre of a 2x2 block is the centre of its pixel
    # after halving.
    np.testing.assert_allclose(scale_points([[0.5, 0.5]], 0.5), [[0.0, 0.0]])
