"""Constant-velocity Kalman filter of a 3-D position (Sec. IV-A), numpy.

The paper filters the tracked 3-D marker positions with a Kalman filter.
State x = (p, v) in R^6 (metres, m/s), white-noise acceleration of spectral
density `q` (m^2/s^3) per axis:

    predict(dt):  F = [[I, dt I], [0, I]],
                  Q = q [[dt^3/3 I, dt^2/2 I], [dt^2/2 I, dt I]]
    update(z, R): K = P H^T (H P H^T + R)^-1, H = [I 0],
                  Joseph form P = (I - K H) P (I - K H)^T + K R K^T.

Its own (compiled: `kernels.kalman_predict`, `kernels.kalman_update`)
rather than cv2.KalmanFilter: the filter is 6-D, the noise matrices
change with every step (dt, the measurement covariance R), and the update
uses the Joseph form and the gain limit below; OpenCV would need its
matrices rewritten before every call anyway.

Dropouts: `predict` alone runs on; the position covariance grows like
q dt^3 / 3 (and is capped at `max_position_variance`, so that a marker lost
for minutes still has a finite, meaningful covariance). Nothing in the
filter can produce NaN: dt is checked, the innovation covariance is
symmetric positive definite (R is checked, P stays symmetric).

Re-acquisition: after a long dropout the optimal gain is close to 1, and the
estimate would jump onto the first new measurement (and its velocity by
innovation / dt). The gain's largest eigenvalue is limited to `max_gain`
(the covariance stays consistent, the Joseph form holds for any gain), so
the estimate converges over a few frames instead; a measurement whose
Mahalanobis distance exceeds `gate` (if given) is rejected as an outlier,
unless `max_rejections` came in a row (then the filter re-initialises on
it: the world really moved).

Offline (a whole recorded demonstration), `rts_smooth` runs the filter
forward and the Rauch-Tung-Striebel smoother backward: every estimate then
uses the measurements after it as well as before it, so a few poor frames
(a marker seen edge-on while the hand covers the others) are outweighed by
the good frames on both sides, and no estimate lags the motion.
"""

import numpy as np

from drake_imitation.core.kernels import (
    KALMAN_BAD_MEASUREMENT,
    KALMAN_GATED,
    kalman_predict,
    kalman_update,
)
from drake_imitation.errors import ImitationError


class PositionKalmanFilter:
    """Constant-velocity Kalman filter of one 3-D point.

    Args:
        acceleration_psd: q, spectral density of the white acceleration
            noise (m^2/s^3) per axis.
        initial_velocity_std: Standard deviation (m/s) of the velocity at
            initialisation.
        max_gain: Upper bound in (0, 1] of the position gain's largest
            eigenvalue (1 = plain Kalman filter).
        max_position_variance: Cap (m^2) of the predicted position
            variance per axis.
        gate: Mahalanobis distance (not squared) beyond which a measurement
            is an outlier, or None to accept everything.
        max_rejections: Outliers in a row after which the filter restarts
            from the measurement.
    """

    def __init__(
        self,
        acceleration_psd=0.5,
        *,
        initial_velocity_std=0.5,
        max_gain=0.8,
        max_position_variance=1.0,
        gate=None,
        max_rejections=3,
    ):
        if not acceleration_psd > 0:
            raise ImitationError(
                f"acceleration_psd must be positive, got {acceleration_psd}"
            )
        if not 0 < max_gain <= 1:
            raise ImitationError(f"max_gain must be in (0, 1], got {max_gain}")
        self.q = float(acceleration_psd)
        self.initial_velocity_std = float(initial_velocity_std)
        self.max_gain = float(max_gain)
        self.max_position_variance = float(max_position_variance)
        self.gate = None if gate is None else float(gate)
        self.max_rejections = int(max_rejections)
        self.x = np.zeros(6)
        self.P = np.eye(6)
        self.initialized = False
        self.rejections = 0
        self.restarts = 0
        self.time_since_update = np.inf

    @property
    def position(self):
        """(3,) estimated position (m); NaN-free, zeros before any data."""
        return self.x[:3].copy()

    @property
    def velocity(self):
        """(3,) estimated velocity (m/s)."""
        return self.x[3:].copy()

    @property
    def position_covariance(self):
        """(3, 3) covariance of the position (m^2)."""
        return self.P[:3, :3].copy()

    def reset(self, z, R):
        """Starts the track at measurement z (3,) with covariance R (3x3)."""
        z, R = _check_measurement(z, R)
        self.x = np.concatenate([z, np.zeros(3)])
        self.P = np.zeros((6, 6))
        self.P[:3, :3] = R
        self.P[3:, 3:] = self.initial_velocity_std**2 * np.eye(3)
        self.initialized = True
        self.rejections = 0
        self.time_since_update = 0.0

    def predict(self, dt):
        """Propagates the state by dt >= 0 seconds."""
        dt = float(dt)
        if not np.isfinite(dt) or dt < 0:
            raise ImitationError(f"dt must be finite and >= 0, got {dt}")
        if not self.initialized or dt == 0:
            self.time_since_update += dt
            return
        F, Q = transition(dt)
        self.x, self.P = kalman_predict(
            self.x, self.P, F, Q, self.q, self.max_position_variance
        )
        self.time_since_update += dt

    def update(self, z, R):
        """Fuses a position measurement.

        Args:
            z: (3,) measured position (m).
            R: (3, 3) its covariance (m^2), symmetric positive definite.

        Returns:
            True if used, False if rejected by the gate.
        """
        z = np.asarray(z, dtype=float).reshape(-1)
        R = np.asarray(R, dtype=float)
        if z.shape != (3,) or R.shape != (3, 3) or not self.initialized:
            z, R = _check_measurement(z, R)
        if not self.initialized:
            self.reset(z, R)
            return True
        status, x, P, R = kalman_update(
            self.x,
            self.P,
            z,
            np.ascontiguousarray(R),
            np.inf if self.gate is None else self.gate,
            self.max_gain,
        )
        if status == KALMAN_BAD_MEASUREMENT:
            _check_measurement(z, R)  # raises, saying what is wrong
            raise ImitationError(
                "measurement covariance must be positive definite"
            )
        if status == KALMAN_GATED:
            self.rejections += 1
            if self.rejections >= self.max_rejections:
                self.reset(z, R)
                self.restarts += 1
                return True
            return False
        self.x, self.P = x, P
        self.rejections = 0
        self.time_since_update = 0.0
        return True


def transition(dt):
    """(6, 6) F and Q of the constant-velocity model over dt seconds (Q for
    a unit q); the last few are kept (a camera's dt repeats)."""
    key = float(dt)
    cached = _TRANSITIONS.get(key)
    if cached is None:
        if len(_TRANSITIONS) > 64:
            _TRANSITIONS.clear()
        cached = _TRANSITIONS[key] = _transition(key)
        for a in cached:
            a.flags.writeable = False
    return cached


_TRANSITIONS = {}


def _transition(dt):
    F = np.eye(6)
    F[:3, 3:] = dt * np.eye(3)
    I3 = np.eye(3)
    Q = np.block([[dt**3 / 3 * I3, dt**2 / 2 * I3], [dt**2 / 2 * I3, dt * I3]])
    return F, Q


def rts_smooth(
    times,
    measurements,
    covariances,
    *,
    acceleration_psd=0.5,
    initial_velocity_std=0.5,
    gate=None,
    max_rejections=3,
):
    """Rauch-Tung-Striebel smoothing of one 3-D track (offline).

    The forward pass is `PositionKalmanFilter` without its gain limit (the
    smoother needs the optimal filter; the limit only matters to an online
    user), with the same gate; the backward pass is

        C_k = P_k|k F^T P_k+1|k^-1
        x_k|n = x_k|k + C_k (x_k+1|n - x_k+1|k)
        P_k|n = P_k|k + C_k (P_k+1|n - P_k+1|k) C_k^T.

    Args:
        times: (n,) strictly increasing times (s).
        measurements: (n, 3) measured positions (m); rows of NaN where
            nothing was measured (dropped frame, compound hidden).
        covariances: (n, 3, 3) their covariances (m^2) (ignored in NaN
            rows).
        acceleration_psd, initial_velocity_std, gate, max_rejections: As
            for `PositionKalmanFilter`.

    Returns:
        (positions (n, 3), position covariances (n, 3, 3)). Rows before the
        first measurement hold the first smoothed estimate; with no
        measurement at all, NaN.

    Raises:
        ImitationError: Shapes disagree or times do not increase.
    """
    t = np.asarray(times, dtype=float).reshape(-1)
    z = np.asarray(measurements, dtype=float)
    Rs = np.asarray(covariances, dtype=float)
    n = len(t)
    if z.shape != (n, 3) or Rs.shape != (n, 3, 3):
        raise ImitationError(
            f"rts_smooth: {n} times need (n, 3) measurements and (n, 3, 3) "
            f"covariances, got {z.shape} and {Rs.shape}"
        )
    if n > 1 and not (np.diff(t) > 0).all():
        raise ImitationError("rts_smooth: times must increase strictly")
    seen = np.isfinite(z).all(axis=1)
    positions = np.full((n, 3), np.nan)
    position_covariances = np.full((n, 3, 3), np.nan)
    if not seen.any():
        return positions, position_covariances
    first = int(np.argmax(seen))
    f = PositionKalmanFilter(
        acceleration_psd,
        initial_velocity_std=initial_velocity_std,
        max_gain=1.0,
        max_position_variance=np.inf,
        gate=gate,
        max_rejections=max_rejections,
    )
    m = n - first
    x_prior, P_prior = np.empty((m, 6)), np.empty((m, 6, 6))
    x_post, P_post = np.empty((m, 6)), np.empty((m, 6, 6))
    Fs = np.empty((m, 6, 6))
    cut = np.zeros(m, dtype=bool)  # the gate restarted the track there
    for j, k in enumerate(range(first, n)):
        dt = 0.0 if j == 0 else t[k] - t[k - 1]
        f.predict(dt)
        Fs[j] = transition(dt)[0]
        x_prior[j], P_prior[j] = f.x, f.P
        if seen[k]:
            restarts = f.restarts
            f.update(z[k], Rs[k])
            cut[j] = f.restarts > restarts
        x_post[j], P_post[j] = f.x, f.P
    xs, Ps = x_post.copy(), P_post.copy()
    for j in range(m - 2, -1, -1):
        if cut[j + 1]:
            continue  # no smoothing across a restart
        P_next = 0.5 * (P_prior[j + 1] + P_prior[j + 1].T)
        C = np.linalg.solve(P_next, Fs[j + 1] @ P_post[j]).T
        xs[j] = x_post[j] + C @ (xs[j + 1] - x_prior[j + 1])
        P = P_post[j] + C @ (Ps[j + 1] - P_next) @ C.T
        Ps[j] = 0.5 * (P + P.T)
    positions[first:] = xs[:, :3]
    position_covariances[first:] = Ps[:, :3, :3]
    positions[:first] = xs[0, :3]
    position_covariances[:first] = Ps[0, :3, :3]
    return positions, position_covariances


def _check_measurement(z, R):
    z = np.asarray(z, dtype=float).reshape(-1)
    R = np.asarray(R, dtype=float)
    if z.shape != (3,) or not np.isfinite(z).all():
        raise ImitationError(f"measurement must be 3 finite numbers, got {z}")
    if R.shape != (3, 3) or not np.isfinite(R).all():
        raise ImitationError(
            f"measurement covariance must be a finite 3x3, got shape {R.shape}"
        )
    R = 0.5 * (R + R.T)
    if np.linalg.eigvalsh(R).min() <= 0:
        raise ImitationError("measurement covariance must be positive definite")
    return z, R
