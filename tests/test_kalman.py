"""The position Kalman filter through dropouts: covariance grows, no NaN,
re-acquisition without a jump; the Rauch-Tung-Striebel smoother of a
recorded track."""

import numpy as np
import pytest

from drake_imitation.core.capture.kalman import PositionKalmanFilter, rts_smooth
from drake_imitation.errors import ImitationError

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
    out = track(
        f,
        times,
        lambda t: np.array([0.3 + 0.2 * t, 0, 1]),
        times * 0 + seen,
        rng,
    )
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
    errors = [
        np.linalg.norm(p - truth(t))
        for (p, _), t in zip(out[30:], times[30:], strict=True)
    ]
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


def _recorded_track(rng, n=240, hidden=slice(100, 130), outliers=()):
    times = np.arange(n) * DT
    truth = np.column_stack(
        [0.3 * np.sin(times), 0.2 * np.cos(2 * times), 1.0 + 0.1 * times]
    )
    z = truth + rng.normal(0, 0.003, truth.shape)
    z[hidden] = np.nan
    for k in outliers:
        z[k] += [0.2, 0.0, 0.0]
    covariances = np.tile(R, (n, 1, 1))
    return times, truth, z, covariances


def test_smoother_beats_the_filter_and_bridges_a_dropout():
    rng = np.random.default_rng(3)
    times, truth, z, covariances = _recorded_track(rng)
    smoothed, P = rts_smooth(times, z, covariances)
    f = PositionKalmanFilter(max_gain=1.0)
    filtered = []
    for k in range(len(times)):
        f.predict(DT if k else 0.0)
        if np.isfinite(z[k]).all():
            f.update(z[k], R)
        filtered.append(f.position)
    filtered = np.array(filtered)
    assert np.isfinite(smoothed).all() and np.isfinite(P).all()

    def rmse(a, rows=slice(10, None)):
        return np.sqrt(np.mean(np.sum((a[rows] - truth[rows]) ** 2, axis=1)))

    # Everywhere, and most of all in the 1 s dropout, where the filter can
    # only extrapolate and the smoother interpolates.
    assert rmse(smoothed) < 0.7 * rmse(filtered)
    gap = slice(100, 130)
    assert rmse(smoothed, gap) < 0.5 * rmse(filtered, gap)
    # Its covariance is smallest where measured and grows into the gap.
    trace = np.trace(P, axis1=1, axis2=2)
    assert trace[115] > 10 * trace[60]
    assert trace[115] >= trace[101] and trace[115] >= trace[128]


def test_smoother_gate_and_edge_cases():
    rng = np.random.default_rng(4)
    times, truth, z, covariances = _recorded_track(
        rng, hidden=slice(0, 5), outliers=(60,)
    )
    gated, _ = rts_smooth(times, z, covariances, gate=5.0)
    plain, _ = rts_smooth(times, z, covariances)
    # A 20 cm outlier: rejected by the gate, smoothed over without it.
    assert np.linalg.norm(gated[60] - truth[60]) < 0.01
    assert np.linalg.norm(plain[60] - truth[60]) > 0.05
    # Rows before the first measurement hold the first estimate.
    np.testing.assert_allclose(gated[:5], np.tile(gated[5], (5, 1)))
    # Nothing measured: NaN, no error.
    none, P = rts_smooth(
        times[:3], np.full((3, 3), np.nan), np.tile(R, (3, 1, 1))
    )
    assert np.isnan(none).all() and np.isnan(P).all()
    with pytest.raises(ImitationError, match="increase"):
        rts_smooth([0.0, 0.0], np.zeros((2, 3)), np.tile(R, (2, 1, 1)))
    with pytest.raises(ImitationError, match="covariances"):
        rts_smooth([0.0, 1.0], np.zeros((2, 3)), np.tile(R, (3, 1, 1)))
