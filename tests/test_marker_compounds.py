"""Compound fusion: one marker gives the body pose through its offset; two
give the visibility-weighted interpolation (positions linear, rotations
slerp); ids of no compound are errors or counted, as appropriate."""

import numpy as np
import pytest

from drake_imitation.errors import ImitationError
from drake_imitation.marker_compounds import (
    MarkerObservation,
    assign_observations,
    cuff_compound,
    fuse_compound,
    invert,
    marker_owners,
    rotation_about,
    rotation_angle,
    slerp,
    transform,
)

CUFF = cuff_compound("forearm", [4, 5, 6, 7], half_width=0.05,
                     axial_offset=0.17, marker_length=0.07)
X_WS = transform(rotation_about([1, 2, 3], 0.7), [0.3, -0.1, 0.9])


def seen(marker_id, visibility, X_WS=X_WS):
    return MarkerObservation(
        marker_id, X_WS @ CUFF.X_SM[marker_id], visibility, np.eye(6) * 1e-6)


def test_cuff_markers_face_four_orthogonal_directions():
    normals = np.array([CUFF.X_SM[i][:3, 2] for i in CUFF.ids])
    np.testing.assert_allclose(normals @ normals.T, np.diag([1] * 4) + np.diag(
        [-1, -1], 2) + np.diag([-1, -1], -2), atol=1e-12)
    for i in CUFF.ids:
        R = CUFF.X_SM[i][:3, :3]
        np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
        assert np.linalg.det(R) == pytest.approx(1.0)
        assert CUFF.X_SM[i][2, 3] == pytest.approx(-0.17)


def test_one_marker_gives_the_pose_through_its_offset():
    for i in CUFF.ids:
        est = fuse_compound([seen(i, 0.4)], CUFF)
        np.testing.assert_allclose(est.X_WS, X_WS, atol=1e-12)
        assert est.visibility == pytest.approx(0.4)
        assert est.marker_ids == (i,)


def test_two_markers_interpolate_by_visibility():
    # Two markers that disagree: each implies a different body pose.
    X_a = transform(rotation_about([0, 0, 1], 0.2), [0.0, 0.0, 0.0]) @ X_WS
    X_b = transform(rotation_about([0, 1, 0], -0.3), [0.02, 0.01, -0.03]) @ \
        X_WS
    v_a, v_b = 0.6, 0.2
    est = fuse_compound([seen(4, v_a, X_a), seen(5, v_b, X_b)], CUFF)
    w_b = v_b / (v_a + v_b)
    np.testing.assert_allclose(
        est.X_WS[:3, 3], (1 - w_b) * X_a[:3, 3] + w_b * X_b[:3, 3],
        atol=1e-12)
    np.testing.assert_allclose(
        est.X_WS[:3, :3], slerp(X_a[:3, :3], X_b[:3, :3], w_b), atol=1e-12)
    # Slerp: the fused rotation lies on the geodesic, at fraction w_b.
    total = rotation_angle(X_a[:3, :3].T @ X_b[:3, :3])
    to_a = rotation_angle(X_a[:3, :3].T @ est.X_WS[:3, :3])
    assert to_a == pytest.approx(w_b * total, rel=1e-9)
    # Order does not matter; equal weights give the midpoint.
    again = fuse_compound([seen(5, v_b, X_b), seen(4, v_a, X_a)], CUFF)
    np.testing.assert_allclose(again.X_WS, est.X_WS, atol=1e-12)
    mid = fuse_compound([seen(4, 0.3, X_a), seen(5, 0.3, X_b)], CUFF)
    np.testing.assert_allclose(
        mid.X_WS[:3, 3], 0.5 * (X_a[:3, 3] + X_b[:3, 3]), atol=1e-12)
    assert est.covariance.shape == (6, 6)


def test_nothing_seen_gives_none_and_low_visibility_is_ignored():
    assert fuse_compound([], CUFF) is None
    assert fuse_compound([seen(4, 0.01)], CUFF, min_visibility=0.05) is None


def test_marker_of_another_compound_is_a_configuration_error():
    with pytest.raises(ImitationError, match="does not belong"):
        fuse_compound([seen(4, 0.5), MarkerObservation(
            9, np.eye(4), 0.5)], CUFF)
    hand = cuff_compound("hand", [7, 8, 9, 10], half_width=0.05,
                         axial_offset=0.03, marker_length=0.06)
    with pytest.raises(ImitationError, match="both compounds"):
        marker_owners([CUFF, hand])
    with pytest.raises(ImitationError, match="4 distinct"):
        cuff_compound("x", [1, 1, 2, 3], half_width=0.05, axial_offset=0,
                      marker_length=0.05)


def test_stray_markers_are_counted_not_errors():
    owners = marker_owners([CUFF])
    by, ignored = assign_observations(
        [seen(4, 0.5), MarkerObservation(33, np.eye(4), 0.9),
         MarkerObservation(34, np.eye(4), 0.9)], owners)
    assert ignored == 2
    assert [o.id for o in by["forearm"]] == [4]


def test_covariance_is_carried_to_the_body_origin():
    est = fuse_compound([seen(6, 1.0)], CUFF)
    # A rotation error of the marker moves the body origin by the lever arm.
    lever = np.linalg.norm(invert(CUFF.X_SM[6])[:3, 3])
    assert est.covariance[3:, 3:].trace() == pytest.approx(
        1e-6 * (3 + 2 * lever**2), rel=1e-9)
