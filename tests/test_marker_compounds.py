"""Compound fusion: one marker gives the body pose through its offset; two
give the visibility-weighted interpolation (positions linear, rotations
slerp); ids of no compound are errors or counted, as appropriate."""

import numpy as np
import pytest

from drake_imitation.core.capture.compounds import (
    MarkerObservation,
    assign_observations,
    compound_corner_points,
    cuff_compound,
    fit_compound_pose,
    fuse_compound,
    invert,
    marker_owners,
    rotation_about,
    rotation_angle,
    slerp,
    transform,
)
from drake_imitation.errors import ImitationError

CUFF = cuff_compound(
    "forearm",
    [4, 5, 6, 7],
    half_width=0.05,
    axial_offset=0.17,
    marker_length=0.07,
)
X_WS = transform(rotation_about([1, 2, 3], 0.7), [0.3, -0.1, 0.9])


def seen(marker_id, visibility, X_WS=X_WS):
    return MarkerObservation(
        marker_id, X_WS @ CUFF.X_SM[marker_id], visibility, np.eye(6) * 1e-6
    )


def test_cuff_markers_face_four_orthogonal_directions():
    normals = np.array([CUFF.X_SM[i][:3, 2] for i in CUFF.ids])
    np.testing.assert_allclose(
        normals @ normals.T,
        np.diag([1] * 4) + np.diag([-1, -1], 2) + np.diag([-1, -1], -2),
        atol=1e-12,
    )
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
    X_b = transform(rotation_about([0, 1, 0], -0.3), [0.02, 0.01, -0.03]) @ X_WS
    v_a, v_b = 0.6, 0.2
    est = fuse_compound([seen(4, v_a, X_a), seen(5, v_b, X_b)], CUFF)
    w_b = v_b / (v_a + v_b)
    np.testing.assert_allclose(
        est.X_WS[:3, 3], (1 - w_b) * X_a[:3, 3] + w_b * X_b[:3, 3], atol=1e-12
    )
    np.testing.assert_allclose(
        est.X_WS[:3, :3], slerp(X_a[:3, :3], X_b[:3, :3], w_b), atol=1e-12
    )
    # Slerp: the fused rotation lies on the geodesic, at fraction w_b.
    total = rotation_angle(X_a[:3, :3].T @ X_b[:3, :3])
    to_a = rotation_angle(X_a[:3, :3].T @ est.X_WS[:3, :3])
    assert to_a == pytest.approx(w_b * total, rel=1e-9)
    # Order does not matter; equal weights give the midpoint.
    again = fuse_compound([seen(5, v_b, X_b), seen(4, v_a, X_a)], CUFF)
    np.testing.assert_allclose(again.X_WS, est.X_WS, atol=1e-12)
    mid = fuse_compound([seen(4, 0.3, X_a), seen(5, 0.3, X_b)], CUFF)
    np.testing.assert_allclose(
        mid.X_WS[:3, 3], 0.5 * (X_a[:3, 3] + X_b[:3, 3]), atol=1e-12
    )
    assert est.covariance.shape == (6, 6)


def test_nothing_seen_gives_none_and_low_visibility_is_ignored():
    assert fuse_compound([], CUFF) is None
    assert fuse_compound([seen(4, 0.01)], CUFF, min_visibility=0.05) is None


def test_marker_of_another_compound_is_a_configuration_error():
    with pytest.raises(ImitationError, match="does not belong"):
        fuse_compound(
            [seen(4, 0.5), MarkerObservation(9, np.eye(4), 0.5)], CUFF
        )
    hand = cuff_compound(
        "hand",
        [7, 8, 9, 10],
        half_width=0.05,
        axial_offset=0.03,
        marker_length=0.06,
    )
    with pytest.raises(ImitationError, match="both compounds"):
        marker_owners([CUFF, hand])
    with pytest.raises(ImitationError, match="4 distinct"):
        cuff_compound(
            "x",
            [1, 1, 2, 3],
            half_width=0.05,
            axial_offset=0,
            marker_length=0.05,
        )


def test_stray_markers_are_counted_not_errors():
    owners = marker_owners([CUFF])
    by, ignored = assign_observations(
        [
            seen(4, 0.5),
            MarkerObservation(33, np.eye(4), 0.9),
            MarkerObservation(34, np.eye(4), 0.9),
        ],
        owners,
    )
    assert ignored == 2
    assert [o.id for o in by["forearm"]] == [4]


def test_covariance_is_carried_to_the_body_origin():
    est = fuse_compound([seen(6, 1.0)], CUFF)
    # A rotation error of the marker moves the body origin by the lever arm.
    lever = np.linalg.norm(invert(CUFF.X_SM[6])[:3, 3])
    assert est.covariance[3:, 3:].trace() == pytest.approx(
        1e-6 * (3 + 2 * lever**2), rel=1e-9
    )


def _projected_corners(compound, ids, X_CS, K, rng, sigma):
    points = compound_corner_points(compound, ids)
    p = points @ X_CS[:3, :3].T + X_CS[:3, 3]
    uv = p @ K.T
    uv = uv[:, :2] / uv[:, 2:]
    uv += rng.normal(0.0, sigma, uv.shape)
    return {i: uv[4 * k : 4 * k + 4] for k, i in enumerate(ids)}


def test_joint_fit_of_two_markers_fixes_the_distance():
    """Two cuff markers on orthogonal faces, both seen at 45 deg from 1.5 m:
    one PnP over all 8 corners is more accurate along the ray (measured: 1.6
    vs 3.9 mm) than each marker's own IPPE pose carried to the body."""
    from drake_imitation.core.capture.markers import MarkerDetector

    K = np.array([[760.0, 0, 320], [0, 760.0, 240], [0, 0, 1]])
    # Camera looks along +z; the cuff's axis (z_S) points up the image
    # (-y_C), faces +x and +y of S at 45 deg to the ray.
    R_CS = np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]]) @ rotation_about(
        [0, 0, 1], np.radians(-135)
    )
    X_CS = transform(R_CS, [0.05, 0.02, 1.5])
    ids = [4, 5]
    for i in ids:  # both face the camera, at about 45 deg
        normal = (X_CS[:3, :3] @ CUFF.X_SM[i][:3, :3])[:, 2]
        assert -normal[2] == pytest.approx(np.cos(np.pi / 4), abs=0.05)
    detector = MarkerDetector("DICT_4X4_50")
    rng = np.random.default_rng(0)
    joint, single = [], []
    for _ in range(40):
        corners = _projected_corners(CUFF, ids, X_CS, K, rng, 0.15)
        fits = fit_compound_pose(
            CUFF,
            corners,
            K,
            None,
            [
                X_CS
                @ transform(rotation_about([1, 0, 0], 0.05), [0.01, 0.0, 0.03])
            ],
        )
        assert len(fits) == 1 and fits[0].marker_ids == (4, 5)
        assert fits[0].rms_px < 0.3
        joint.append(fits[0].X_CS[:3, 3] - X_CS[:3, 3])
        for i in ids:
            _, _, X_CM, _, _ = detector.estimate_pose(
                corners[i], CUFF.lengths[i], K, np.zeros(5)
            )
            single.append((X_CM @ invert(CUFF.X_SM[i]))[:3, 3] - X_CS[:3, 3])
    joint, single = np.array(joint), np.array(single)
    print(
        "body origin rmse: joint",
        np.sqrt(np.mean(joint**2)),
        "single",
        np.sqrt(np.mean(single**2)),
    )
    assert np.sqrt(np.mean(joint**2)) < 0.6 * np.sqrt(np.mean(single**2))
    # Its covariance is consistent with the scatter (within a factor 3).
    predicted = np.sqrt(np.trace(fits[0].covariance[3:, 3:]))
    actual = np.sqrt(np.mean(np.sum(joint**2, axis=1)))
    assert actual / 3 < predicted * 0.15 / 0.3 < 3 * actual


def test_one_marker_fit_has_two_minima_and_bad_ids_raise():
    K = np.array([[760.0, 0, 320], [0, 760.0, 240], [0, 0, 1]])
    X_CS = transform(
        np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]])
        @ rotation_about([0, 0, 1], np.radians(-100)),
        [0.0, 0.0, 1.5],
    )
    rng = np.random.default_rng(1)
    corners = _projected_corners(CUFF, [5], X_CS, K, rng, 0.0)
    flipped = X_CS @ transform(rotation_about([1, 0, 0], 0.6))
    fits = fit_compound_pose(CUFF, corners, K, None, [X_CS, flipped])
    assert fits and fits[0].rms_px < 1e-3
    np.testing.assert_allclose(fits[0].X_CS, X_CS, atol=1e-5)
    assert fit_compound_pose(CUFF, {}, K, None, [X_CS]) == []
    with pytest.raises(ImitationError, match="does not belong"):
        fit_compound_pose(CUFF, {12: corners[5]}, K, None, [X_CS])
