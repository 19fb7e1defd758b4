"""`kernels.ippe_square` and `kernels.marker_estimates`, the square-marker
pose of every detection, against OpenCV's SOLVEPNP_IPPE_SQUARE and
against the truth."""

import cv2
import numpy as np
import pytest

from drake_imitation.core.capture.markers import marker_object_points
from drake_imitation.core.kernels import (
    ippe_square,
    marker_estimates,
    pinhole_rms,
    pose_covariance,
    rotation_log,
)

K = np.array([[600.0, 0.0, 320.0], [0.0, 610.0, 240.0], [0.0, 0.0, 1.0]])
LENGTH = 0.05


def _random_pose(rng):
    """A marker 0.3-1.5 m in front of the camera, facing it within 70°."""
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    R_tilt = cv2.Rodrigues(axis * rng.uniform(0.0, np.radians(70.0)))[0]
    R = R_tilt @ np.diag([1.0, -1.0, -1.0])  # the marker's z to the camera
    t = np.array([rng.uniform(-0.2, 0.2), rng.uniform(-0.15, 0.15), 0.0])
    t[2] = rng.uniform(0.3, 1.5)
    return R, t


def _pixels(R, t):
    obj = marker_object_points(LENGTH)
    proj, _ = cv2.projectPoints(obj, cv2.Rodrigues(R)[0], t, K, None)
    return proj.reshape(4, 2)


@pytest.mark.parametrize("seed", range(5))
def test_both_poses_are_opencvs(seed):
    rng = np.random.default_rng(seed)
    obj = marker_object_points(LENGTH)
    for _ in range(40):
        quad = _pixels(*_random_pose(rng)) + rng.normal(0.0, 0.3, (4, 2))
        X, rms = ippe_square(K, quad, LENGTH)
        _, rvecs, tvecs, _ = cv2.solvePnPGeneric(
            obj,
            quad.reshape(4, 1, 2),
            K,
            None,
            flags=cv2.SOLVEPNP_IPPE_SQUARE,
        )
        theirs = []
        for rvec, tvec in zip(rvecs, tvecs, strict=True):
            Y = np.eye(4)
            Y[:3, :3] = cv2.Rodrigues(rvec)[0]
            Y[:3, 3] = tvec.ravel()
            theirs.append(Y)
        assert rms[0] <= rms[1]
        for k in range(2):  # the same two poses, whatever their order
            assert min(np.abs(X[k] - Y).max() for Y in theirs) < 1e-9
            assert rms[k] == pytest.approx(
                pinhole_rms(K, X[k, :3, :3], X[k, :3, 3], obj, quad)
            )
            R = X[k, :3, :3]
            assert np.allclose(R @ R.T, np.eye(3), atol=1e-12)
            assert np.linalg.det(R) == pytest.approx(1.0)


def test_noise_free_corners_give_the_true_pose():
    rng = np.random.default_rng(7)
    for _ in range(50):
        R, t = _random_pose(rng)
        X, rms = ippe_square(K, _pixels(R, t), LENGTH)
        assert rms[0] < 1e-8
        assert np.abs(X[0, :3, :3] - R).max() < 1e-8
        assert np.abs(X[0, :3, 3] - t).max() < 1e-9


def test_corners_of_no_square_have_no_pose():
    R, t = _random_pose(np.random.default_rng(3))
    quad = _pixels(R, t)
    for degenerate in (
        np.repeat(quad[:1], 4, axis=0),  # all four in one pixel
        np.linspace(quad[0], quad[2], 4),  # on one line
    ):
        _, rms = ippe_square(K, degenerate, LENGTH)
        assert not np.isfinite(rms).any()


def test_marker_estimates_is_ippe_square_with_what_a_detection_reports():
    rng = np.random.default_rng(11)
    poses = [_random_pose(rng) for _ in range(6)]
    corners = np.array([_pixels(R, t) for R, t in poses])
    corners += rng.normal(0.0, 0.2, corners.shape)
    lengths = np.full(6, LENGTH)
    X, rms, rvec, cos_view, area, visibility, cov = marker_estimates(
        K, corners, lengths, 0.3, 40.0 * 40.0
    )
    obj = marker_object_points(LENGTH)
    for m in range(6):
        Y, r = ippe_square(K, corners[m], LENGTH)
        assert np.array_equal(X[m], Y) and np.array_equal(rms[m], r)
        R, t = X[m, 0, :3, :3], X[m, 0, :3, 3]
        assert np.allclose(cv2.Rodrigues(rvec[m])[0], R, atol=1e-12)
        assert cos_view[m] == pytest.approx(R[:, 2] @ (-t / np.linalg.norm(t)))
        x, y = corners[m, :, 0], corners[m, :, 1]  # the shoelace formula
        shoelace = 0.5 * abs(x @ np.roll(y, -1) - y @ np.roll(x, -1))
        assert area[m] == pytest.approx(shoelace)
        assert visibility[m] == pytest.approx(
            min(1.0, area[m] / 1600.0) * max(0.0, cos_view[m])
        )
        sigma = max(0.3, rms[m, 0])
        expected = pose_covariance(K, R.copy(), t.copy(), obj, sigma)
        assert np.allclose(cov[m], expected, rtol=1e-12, atol=0.0)
        assert np.allclose(rotation_log(R.copy()), rvec[m])
