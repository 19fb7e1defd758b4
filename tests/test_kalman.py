"""The position Kalman filter through dropouts: covariance grows, no NaN,
re-acquisition without a jump."""

import numpy as np
import pytest

from drake_imitation.errors import ImitationError
from drake_imitation.kalman import PositionKalmanFilter

DT = 1.0 / 30.0
R = (0.003**2) * np.eye(3)


def track(f, times, truth, measured, rng):
    out = []
    for k, t in enumerate(times):
        if k:
            f.predict(DT)
        if measured[k]:
            f.update(truth(t) + rng.normal(0, 0.003, 3), R)
        out.append((f.position, np.trace(f.position_covariance)))
    return out


def test_dropout_grows_covariance_and_never_nans():
    rng = np.random.default_rng(0)
    f = PositionKalmanFilter()
    times = np.arange(120) * DT
    seen = np.ones(120, bool)
    seen[40:70] = False  # 1 s without the marker
    out = track(f, times, lambda t: np.array([0.3 + 0.2 * t, 0, 1]),
                times * 0 + seen, rng)
    traces = np.array([c for _, c in out])
    assert np.all(np.diff(traces[40:70]) > 0)
    assert traces[69] > 100 * traces[39]
    assert traces[75] < 0.01 * traces[69]  # and shrinks when seen again
    assert all(np.isfinite(p).all() for p, _ in out)
    # Long dropouts: capped, finite.
    for _ in range(10000):
        f.predict(DT)
    assert np.isfinite(f.P).all() and f.position_covariance.max() <= 1.0


def test_reacquisition_converges_without_a_jump():
    rng = np.random.default_rng(1)
    f = PositionKalmanFilter()
    # The point stands still, is hidden for 1 s, and reappears 10 cm away.
    for _ in range(30):
        f.update(np.zeros(3) + rng.normal(0, 0.003, 3), R)
        f.predict(DT)
    for _ in range(30):
        f.predict(DT)
    target = np.array([0.1, 0.0, 0.0])
    before = f.position
    innovation = np.linalg.norm(target - before)
    f.update(target, R)
    # The gain limit: the first correction covers at most 80 % of the way.
    assert np.linalg.norm(f.position - before) <= 0.8 * innovation + 1e-12
    errors = [np.linalg.norm(f.position - target)]
    for _ in range(10):
        f.predict(DT)
        f.update(target, R)
        errors.append(np.linalg.norm(f.position - target))
    # Converges within a few frames, the error shrinking at first.
    assert errors[1] < errors[0] and errors[2] < errors[1]
    assert errors[-1] < 0.005
    assert np.linalg.norm(f.velocity) < 1.0


def test_tracks_a_moving_point_better_than_the_measurements():
    rng = np.random.default_rng(2)
    f = PositionKalmanFilter()
    times = np.arange(300) * DT
    truth = lambda t: np.array([0.3 * np.sin(t), 0.2 * np.cos(t), 1.0])  # noqa: E731
    out = track(f, times, truth, np.ones(300, bool), rng)
    errors = [np.linalg.norm(p - truth(t)) for (p, _), t in zip(
        out[30:], times[30:], strict=True)]
    assert np.sqrt(np.mean(np.square(errors))) < 0.003 * np.sqrt(3)


def test_gate_rejects_outliers_and_restarts_after_a_run_of_them():
    f = PositionKalmanFilter(gate=5.0, max_rejections=3)
    for _ in range(20):
        f.update(np.zeros(3), R)
        f.predict(DT)
    assert not f.update(np.array([1.0, 0, 0]), R)
    assert np.linalg.norm(f.position) < 0.01
    assert not f.update(np.array([1.0, 0, 0]), R)
    assert f.update(np.array([1.0, 0, 0]), R)  # third in a row: restart
    np.testing.assert_allclose(f.position, [1.0, 0, 0])


def test_bad_input_raises():
    f = PositionKalmanFilter()
    with pytest.raises(ImitationError, match="3 finite"):
        f.update([np.nan, 0, 0], R)
    with pytest.raises(ImitationError, match="positive definite"):
        f.update([0, 0, 0], np.zeros((3, 3)))
    with pytest.raises(ImitationError, match="dt"):
        f.predict(-1.0)
    with pytest.raises(ImitationError, match="max_gain"):
        PositionKalmanFilter(max_gain=0.0)
