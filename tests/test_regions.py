"""Regions of interest from a Kalman prediction (core math, no Drake):
the predicted box, its growth with uncertainty, that it holds every corner
the prediction allows, and the fallbacks to the whole image."""

import numpy as np
import pytest

from drake_imitation.core.capture.compounds import rotation_about
from drake_imitation.core.capture.kalman import PositionKalmanFilter
from drake_imitation.core.capture.regions import (
    Prediction,
    Region,
    RegionPolicy,
    merge_regions,
    plan_regions,
    predicted_region,
)
from drake_imitation.errors import ImitationError

K = np.array([[800.0, 0.0, 319.5], [0.0, 800.0, 239.5], [0.0, 0.0, 1.0]])
SIZE = (640, 480)
X_CW = np.eye(4)  # the world is the camera frame: z along the optical axis
SQUARE = 0.025 * np.array(
    [[-1.0, 1.0, 0.0], [1.0, 1.0, 0.0], [1.0, -1.0, 0.0], [-1.0, -1.0, 0.0]]
)


def project(points):
    uv = (K @ np.asarray(points).T).T
    return uv[:, :2] / uv[:, 2:]


def test_a_certain_point_gets_the_margin_around_its_projection():
    p = np.array([0.1, -0.05, 1.5])
    region = predicted_region(
        p,
        np.zeros((3, 3)),
        X_CW,
        K,
        SIZE,
        points=np.zeros((1, 3)),
        rotation=np.eye(3),
        margin_px=8.0,
    )
    ((u, v),) = project([p])
    assert region.contains([[u, v]]).all()
    assert region.x0 == int(np.floor(u - 8)) and region.y0 == int(
        np.floor(v - 8)
    )
    assert region.width in (17, 18, 19) and region.height in (17, 18, 19)


def test_the_region_grows_with_the_prediction_uncertainty():
    p = np.array([0.0, 0.0, 1.5])
    widths = []
    for sigma in (0.001, 0.01, 0.03):
        region = predicted_region(
            p,
            sigma**2 * np.eye(3),
            X_CW,
            K,
            SIZE,
            points=SQUARE,
            rotation=np.eye(3),
            sigmas=3.0,
            margin_px=0.0,
        )
        widths.append(region.width)
        # Half-side: the square's half (0.025 m) plus f r / (z - r).
        r = 3 * sigma
        expected = 2 * (800 * 0.025 / 1.5 + 800 * r / (1.5 - r))
        assert abs(region.width - expected) <= 3.0, (sigma, region)
    assert widths[0] < widths[1] < widths[2]


def test_every_corner_the_prediction_allows_is_inside():
    rng = np.random.default_rng(0)
    points = np.vstack([SQUARE + [0.05, 0.0, 0.0], SQUARE - [0.0, 0.04, 0.02]])
    for _ in range(200):
        p = rng.uniform([-0.3, -0.2, 0.8], [0.3, 0.2, 2.0])
        R = rotation_about(rng.normal(size=3), rng.uniform(0, 3))
        sigma = rng.uniform(0.0, 0.02)
        turn = rng.uniform(0.0, 0.2)
        region = predicted_region(
            p,
            sigma**2 * np.eye(3),
            X_CW,
            K,
            (10000, 10000),
            points=points,
            rotation=R,
            turn_rad=turn,
            sigmas=3.0,
            margin_px=0.0,
        )
        # The body anywhere within 3 sigma, turned by up to `turn`.
        d = rng.normal(size=3)
        p_true = p + 3 * sigma * rng.uniform() * d / np.linalg.norm(d)
        R_true = rotation_about(rng.normal(size=3), turn) @ R
        corners = p_true + points @ R_true.T
        # The 10000 px image keeps the box unclipped on the right and
        # below; on the left and above clipping at 0 keeps every corner
        # that is in the image.
        assert region.contains(project(corners)).all()


def test_without_a_rotation_the_ball_of_every_rotation_is_used():
    p = np.array([0.0, 0.0, 1.5])
    points = SQUARE + [0.1, 0.0, 0.0]
    free = predicted_region(
        p,
        np.zeros((3, 3)),
        X_CW,
        K,
        (10000, 10000),
        points=points,
        margin_px=0.0,
    )
    rng = np.random.default_rng(1)
    for _ in range(50):
        R = rotation_about(rng.normal(size=3), rng.uniform(0, 3))
        assert free.contains(project(p + points @ R.T)).all()


def test_out_of_view_is_empty_and_at_the_camera_is_unbounded():
    behind = predicted_region(
        [0.0, 0.0, -1.0],
        np.zeros((3, 3)),
        X_CW,
        K,
        SIZE,
        points=SQUARE,
        rotation=np.eye(3),
    )
    assert behind is None
    aside = predicted_region(
        [5.0, 0.0, 1.0],
        np.zeros((3, 3)),
        X_CW,
        K,
        SIZE,
        points=SQUARE,
        rotation=np.eye(3),
    )
    assert aside is not None and aside.area == 0
    vague = predicted_region(
        [0.0, 0.0, 1.0],
        0.25 * np.eye(3),
        X_CW,
        K,
        SIZE,
        points=SQUARE,
        rotation=np.eye(3),
    )
    assert vague is None  # 3 sigma = 1.5 m reaches the camera


def test_merging_joins_overlapping_boxes_only():
    a, b, c = Region(0, 0, 10, 10), Region(5, 5, 20, 20), Region(50, 50, 60, 60)
    merged = merge_regions([a, b, c, Region(3, 3, 3, 9)])
    assert merged == [Region(0, 0, 20, 20), Region(50, 50, 60, 60)]
    assert merge_regions([a, c], gap=41) == [Region(0, 0, 60, 60)]


def tracked(position, sigma=0.002, frames_unseen=1.0):
    return Prediction(
        np.asarray(position, float),
        sigma**2 * np.eye(3),
        SQUARE,
        np.eye(3),
        frames_unseen,
    )


def test_plan_searches_regions_while_every_track_is_tight():
    policy = RegionPolicy(full_frame_every=30)
    predictions = {
        "a": tracked([0.0, 0.0, 1.5]),
        "b": tracked([0.01, 0.0, 1.5]),
        "c": tracked([-0.3, 0.2, 1.5]),
    }
    regions, per_body = plan_regions(policy, predictions, X_CW, K, SIZE, 0)
    assert regions is not None and len(regions) == 2  # a and b merged
    assert set(per_body) == {"a", "b", "c"}
    for name, prediction in predictions.items():
        inside = project(prediction.position + SQUARE)
        assert any(r.contains(inside).all() for r in regions), name
    assert sum(r.area for r in regions) < 0.1 * SIZE[0] * SIZE[1]


def test_plan_falls_back_to_the_whole_image():
    policy = RegionPolicy(full_frame_every=10)
    good = {"a": tracked([0.0, 0.0, 1.5])}
    # Never seen.
    assert (
        plan_regions(policy, {**good, "b": None}, X_CW, K, SIZE, 0)[0] is None
    )
    # Periodically.
    assert plan_regions(policy, good, X_CW, K, SIZE, 8)[0] is not None
    assert plan_regions(policy, good, X_CW, K, SIZE, 9)[0] is None
    # A lost moving track: the Kalman prediction's spread after a second
    # without measurements covers most of the image.
    f = PositionKalmanFilter(0.5)
    f.update([0.0, 0.0, 1.5], 1e-6 * np.eye(3))
    for _ in range(30):
        f.predict(1 / 30)
    lost = {"a": Prediction(f.position, f.position_covariance, SQUARE)}
    assert plan_regions(policy, lost, X_CW, K, SIZE, 0)[0] is None
    # A few frames lost: still a region, larger than a tight track's.
    f = PositionKalmanFilter(0.5)
    f.update([0.0, 0.0, 1.5], 1e-6 * np.eye(3))
    for _ in range(3):
        f.predict(1 / 30)
    short = {"a": Prediction(f.position, f.position_covariance, SQUARE)}
    (region,), _ = plan_regions(policy, short, X_CW, K, SIZE, 0)
    (tight,), _ = plan_regions(policy, good, X_CW, K, SIZE, 0)
    assert region.area > tight.area


@pytest.mark.parametrize(
    "bad",
    [
        dict(full_frame_every=0),
        dict(max_area_fraction=0.0),
        dict(sigmas=-1.0),
        dict(turn_rad_per_frame=-0.1),
    ],
)
def test_bad_policies_raise(bad):
    with pytest.raises(ImitationError, match="RegionPolicy"):
        RegionPolicy(**bad)


def test_non_finite_prediction_raises():
    with pytest.raises(ImitationError, match="not finite"):
        predicted_region(
            [np.nan, 0, 1], np.eye(3), X_CW, K, SIZE, points=SQUARE
        )
