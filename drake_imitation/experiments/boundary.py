"""The boundary test of issue 15: what each estimator of `learn_task`
learns near the end of the time axis when the demonstrations still move
there.

Demonstrations share one time axis (no alignment) and differ by a
constant offset each: the relation goal - x_E is trend(T - t) + offset_d,
with a linear trend (the hand arrives at constant speed) and a quadratic
one (it arrives still slowing down), and offsets placed symmetrically, so
the truth is known exactly: the mean is the trend and the standard
deviation that of the offsets, at every t. Parzen's window (Eq. 7-9) is
one-sided at the end and averages relations from before it: its mean lags
by about speed x h. A local linear fit follows a linear trend to the end.
"""

import numpy as np

from drake_imitation.core.demonstration import Demonstration
from drake_imitation.core.learning import ESTIMATORS, learn_task
from drake_imitation.experiments.leave_one_out import (
    BANDWIDTH,
)

#: Speed of the hand at the end, m/s, and the quadratic trend's
#: deceleration, m/s^2 (relation x = v tau + a tau^2 / 2, tau = T - t).
END_SPEED, DECELERATION = 0.1, 0.5

#: The trends: name -> relation x (m) of the time left tau (s).
TRENDS = {
    "linear": lambda tau: END_SPEED * tau,
    "quadratic": lambda tau: END_SPEED * tau + 0.5 * DECELERATION * tau**2,
}

#: Standard deviation of the demonstrations' offsets, metres.
OFFSET_SIGMA = 0.005

#: Seconds before the end that the study looks at.
WINDOW = 0.6


def trend_demos(trend, *, count=6, duration=1.6, rate=100.0):
    """Demonstrations whose goal relation is `trend(T - t)` + offset.

    Args:
        trend: callable of the time left (s) -> relation along x, metres.
        count: Demonstrations (offsets evenly spaced, mean 0, standard
            deviation `OFFSET_SIGMA`).
        duration: Seconds.
        rate: Samples per second.

    Returns:
        A list of `Demonstration`s with one object, "goal", at the origin.
    """
    t = np.arange(int(round(duration * rate)) + 1) / rate
    offsets = np.linspace(-1.0, 1.0, count)
    offsets *= OFFSET_SIGMA / offsets.std()
    demos = []
    for offset in offsets:
        relation = np.zeros((len(t), 3))
        relation[:, 0] = trend(t[-1] - t) + offset
        demos.append(
            Demonstration(t, -relation, {"goal": np.zeros((len(t), 3))})
        )
    return demos


def boundary_study(*, count=6, duration=1.6):
    """Learns every trend's demonstrations with each offered estimator.

    Returns:
        dict trend name -> {`time` (K,) the last `WINDOW` seconds,
        `truth_mean` (K,), `truth_sigma` (float), and per estimator name
        {`mean` (K,), `sigma` (K,), `end_bias_m` (|mean - truth| at the
        end), `end_sigma_m` (sigma at the end)}}, all along x, metres.
    """
    out = {}
    for name, trend in TRENDS.items():
        demos = trend_demos(trend, count=count, duration=duration)
        t = np.linspace(duration - WINDOW, duration, 61)
        entry = {
            "time": t,
            "truth_mean": trend(duration - t),
            "truth_sigma": OFFSET_SIGMA,
        }
        for estimator in ESTIMATORS:
            track = learn_task(
                demos, bandwidth=BANDWIDTH, align=False, estimator=estimator
            ).relations["goal"]
            mean = track.mean(t)[:, 0]
            sigma = np.sqrt(track.variance(t)[:, 0])
            entry[estimator] = {
                "mean": mean,
                "sigma": sigma,
                "end_bias_m": float(abs(mean[-1] - entry["truth_mean"][-1])),
                "end_sigma_m": float(sigma[-1]),
            }
        out[name] = entry
    return out
