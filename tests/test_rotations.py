"""core.rotations and the SO(3) Parzen estimator: closed forms."""

import numpy as np
import pytest

from drake_imitation.core import rotations
from drake_imitation.core.parzen import (
    parzen_mean_variance,
    parzen_rotation_mean_variance,
)
from drake_imitation.errors import ImitationError

Z = np.array([0.0, 0.0, 1.0])


def about(axis, angles):
    """Rotations by `angles` (rad) about one fixed `axis`, (N, 3, 3)."""
    axis = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    return rotations.exp_map(np.outer(angles, axis))


def random_rotations(rng, count):
    return rotations.quaternion_to_matrix(rng.normal(size=(count, 4)))


def test_quaternion_matrix_round_trip():
    rng = np.random.default_rng(0)
    q = rng.normal(size=(500, 4))
    back = rotations.matrix_to_quaternion(rotations.quaternion_to_matrix(q))
    expected = q / np.linalg.norm(q, axis=1, keepdims=True)
    expected[expected[:, 0] < 0] *= -1
    np.testing.assert_allclose(back, expected, atol=1e-14)
    assert (back[:, 0] >= 0).all()


def test_quaternion_to_matrix_is_a_rotation_and_vectorised():
    rng = np.random.default_rng(1)
    R = rotations.quaternion_to_matrix(rng.normal(size=(2, 5, 4)))
    assert R.shape == (2, 5, 3, 3)
    np.testing.assert_allclose(
        np.swapaxes(R, -1, -2) @ R,
        np.broadcast_to(np.eye(3), R.shape),
        atol=1e-14,
    )
    np.testing.assert_allclose(np.linalg.det(R), 1.0, atol=1e-14)


def test_matrix_to_quaternion_near_pi():
    # The trace formula loses every digit at pi; Shepperd's method does not.
    axis = np.array([0.6, -0.8, 0.0])
    R = about(axis, [np.pi - 1e-9])[0]
    q = rotations.matrix_to_quaternion(R)
    np.testing.assert_allclose(rotations.quaternion_to_matrix(q), R, atol=1e-14)
    np.testing.assert_allclose(np.abs(q[1:]), np.abs(axis), atol=1e-9)


@pytest.mark.parametrize(
    "angle", [0.0, 1e-14, 1e-9, 1e-7, 1e-5, 0.3, 2.0, np.pi - 1e-6]
)
def test_exp_log_round_trip(angle):
    axis = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
    v = angle * axis
    np.testing.assert_allclose(
        rotations.log_map(rotations.exp_map(v)), v, rtol=1e-10, atol=1e-15
    )


def test_exp_log_round_trip_random_and_at_pi():
    rng = np.random.default_rng(2)
    v = rng.normal(size=(1000, 3))
    v *= (rng.uniform(0, np.pi, 1000) / np.linalg.norm(v, axis=1))[:, None]
    np.testing.assert_allclose(
        rotations.log_map(rotations.exp_map(v)), v, atol=1e-12
    )
    # At exactly pi the axis's sign is arbitrary, the rotation is not.
    R = rotations.exp_map(np.pi * Z)
    np.testing.assert_allclose(
        rotations.exp_map(rotations.log_map(R)), R, atol=1e-14
    )
    assert np.linalg.norm(rotations.log_map(R)) == pytest.approx(np.pi)


def test_exp_map_matches_the_closed_form_about_z():
    R = rotations.exp_map(0.7 * Z)
    c, s = np.cos(0.7), np.sin(0.7)
    np.testing.assert_allclose(R, [[c, -s, 0], [s, c, 0], [0, 0, 1]])


def test_quaternion_exp_log_and_multiply_agree_with_matrices():
    rng = np.random.default_rng(3)
    a, b = rng.normal(size=(2, 20, 4))
    product = rotations.quaternion_multiply(a, b)
    np.testing.assert_allclose(
        rotations.quaternion_to_matrix(product),
        rotations.quaternion_to_matrix(a) @ rotations.quaternion_to_matrix(b),
        atol=1e-14,
    )
    v = rng.normal(size=(20, 3))
    np.testing.assert_allclose(
        rotations.quaternion_to_matrix(rotations.quaternion_exp(v)),
        rotations.exp_map(v),
        atol=1e-14,
    )


def test_geodesic_angle():
    rng = np.random.default_rng(4)
    R = random_rotations(rng, 10)
    angles = rng.uniform(0, 3.0, 10)
    axes = rng.normal(size=(10, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    moved = rotations.exp_map(angles[:, None] * axes) @ R
    np.testing.assert_allclose(rotations.geodesic_angle(R, moved), angles)
    np.testing.assert_allclose(rotations.geodesic_angle(moved, R), angles)
    assert rotations.geodesic_angle(R[0], R[0]) == pytest.approx(0, abs=1e-7)


def test_project_to_rotation_is_the_chordal_mean():
    R = about(Z, [0.2, -0.2])
    mean = rotations.project_to_rotation(R.sum(axis=0))
    np.testing.assert_allclose(mean, np.eye(3), atol=1e-15)
    # A reflection is turned into the nearest proper rotation.
    assert np.linalg.det(rotations.project_to_rotation(-np.eye(3))) > 0


def test_interpolate_rotations_is_slerp_and_clamps():
    R = about(Z, [0.0, 1.0, 3.0])
    times = np.array([0.0, 1.0, 2.0])
    got = rotations.interpolate_rotations(
        times, R, np.array([-1.0, 0.25, 1.5, 2.0, 5.0])
    )
    np.testing.assert_allclose(
        got, about(Z, [0.0, 0.25, 2.0, 3.0, 3.0]), atol=1e-14
    )


def test_weighted_mean_of_rotations_about_one_axis_is_the_angle_mean():
    rng = np.random.default_rng(5)
    base = random_rotations(rng, 1)[0]
    axis = np.array([1.0, 2.0, -0.5])
    angles = np.array([0.1, 0.5, -0.3, 1.2, 0.9])
    weights = np.array([1.0, 2.0, 3.0, 0.5, 0.25])
    # Left perturbations of one base rotation about one world axis.
    R = about(axis, angles) @ base
    mean = rotations.weighted_mean_rotation(R, weights)
    expected = about(axis, [np.average(angles, weights=weights)])[0] @ base
    np.testing.assert_allclose(mean, expected, atol=1e-12)
    unweighted = rotations.weighted_mean_rotation(R)
    np.testing.assert_allclose(
        unweighted, about(axis, [angles.mean()])[0] @ base, atol=1e-12
    )


def test_weighted_mean_rotations_of_many_weightings():
    angles = np.array([-1.0, 0.0, 2.0])
    weights = np.array([[1.0, 0.0, 0.0], [1.0, 1.0, 1.0], [0.0, 1.0, 3.0]])
    means = rotations.weighted_mean_rotations(about(Z, angles), weights)
    expected = weights @ angles / weights.sum(axis=1)
    np.testing.assert_allclose(means, about(Z, expected), atol=1e-12)


def test_parzen_rotation_mean_about_one_axis_matches_the_positional_mean():
    # Angles about one axis average like numbers: the SO(3) estimator gives
    # the positional estimator's mean and variance of the angle.
    rng = np.random.default_rng(6)
    times = np.linspace(0.0, 7.0, 35)
    angles = 0.4 * np.sin(times)[None] + rng.normal(0, 0.1, (4, 35))
    grid = np.arange(0.0, 7.0 + 1e-9, 0.05)
    means, variances = parzen_rotation_mean_variance(
        times, about(Z, angles.ravel()).reshape(4, 35, 3, 3), grid, 0.2
    )
    mean_angle, variance_angle = parzen_mean_variance(
        times, angles[:, :, None], grid, 0.2
    )
    np.testing.assert_allclose(means, about(Z, mean_angle[:, 0]), atol=1e-10)
    np.testing.assert_allclose(variances[:, 2], variance_angle[:, 0], 1e-9)
    np.testing.assert_allclose(variances[:, :2], 0.0, atol=1e-20)


def test_parzen_rotation_variance_is_loose_on_the_spread_axis_only():
    # "Keep upright, yaw free": spread about world z, tilted base.
    rng = np.random.default_rng(7)
    base = about([1.0, 0.0, 0.0], [0.4])[0]
    times = np.linspace(0.0, 5.0, 50)
    yaw = rng.uniform(-1.0, 1.0, (5, 50))
    R = about(Z, yaw.ravel()).reshape(5, 50, 3, 3) @ base
    _, variances = parzen_rotation_mean_variance(
        times, R, np.linspace(0, 5, 11), 0.3
    )
    assert (variances[:, 2] > 0.1).all()
    assert (variances[:, :2] < 1e-20).all()


def test_parzen_rotation_mean_variance_rejects_bad_shapes():
    times = np.linspace(0, 1, 5)
    with pytest.raises(ImitationError, match="rotations must have shape"):
        parzen_rotation_mean_variance(times, np.zeros((2, 4, 3, 3)), times, 0.1)
    bad = np.broadcast_to(np.eye(3), (1, 5, 3, 3)).copy()
    bad[0, 2, 1, 1] = np.nan
    with pytest.raises(ImitationError, match=r"rotations\[0, 2, 1, 1\]"):
        parzen_rotation_mean_variance(times, bad, times, 0.1)
    with pytest.raises(ImitationError, match="bandwidth"):
        parzen_rotation_mean_variance(times, bad, times, 0.0)
