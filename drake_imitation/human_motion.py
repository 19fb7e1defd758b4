"""How the simulated person moves the hand in a pick-and-place.

Reach above the object, descend, close the hand, lift, carry, lower onto the
goal, open, back off, return. Each segment is a minimum-jerk motion whose
phase is warped by a random power (non-uniform speed), long moves bow
sideways by a random amount (a hand never moves in straight lines), and the
segment durations vary, so no two demonstrations share a time axis. Pure
numpy; everything random comes from the caller's generator.
"""

import dataclasses

import numpy as np


@dataclasses.dataclass
class HandMotion:
    """A planned hand motion.

    Attributes:
        time: (N,) seconds from 0.
        hand: (N, 3) hand (end-effector) positions, metres.
        gripper: (N,) hand command, 1 closed, 0 open.
    """

    time: np.ndarray
    hand: np.ndarray
    gripper: np.ndarray


def minimum_jerk(tau):
    """Minimum-jerk phase s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5."""
    tau = np.clip(tau, 0.0, 1.0)
    return tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2)


# (name, nominal share of the duration, sideways bow in units of the
# configured deviation). Grasp and release happen in the middle of the
# two "hold" segments.
_SEGMENTS = (
    ("reach", 1.6, 1.0),
    ("descend", 0.6, 0.2),
    ("close", 0.4, 0.0),
    ("lift", 0.6, 0.2),
    ("carry", 1.6, 1.0),
    ("lower", 0.6, 0.2),
    ("open", 0.4, 0.0),
    ("back_off", 0.5, 0.2),
    ("return", 1.4, 1.0),
)


def pick_and_place_motion(
    rng, *, home, grasp, place, duration, speed_variation=0.3,
    path_deviation=0.01, lift_height=0.12, approach_height=0.08, rate=100.0,
):
    """Plans one human-like pick-and-place hand motion.

    Args:
        rng: numpy Generator.
        home: (3,) where the hand starts and ends.
        grasp: (3,) where the hand closes on the object.
        place: (3,) where the hand opens.
        duration: Total duration, seconds.
        speed_variation: Each segment's phase is tau^exp(u), u uniform in
            [-speed_variation, speed_variation].
        path_deviation: Standard deviation of the sideways bow, metres.
        lift_height: Height of the lift and carry above grasp/place, m.
        approach_height: Height above the grasp the reach aims at, m.
        rate: Samples per second of the returned motion.

    Returns:
        A `HandMotion`.
    """
    home, grasp, place = (np.asarray(p, dtype=float)
                          for p in (home, grasp, place))
    up = np.array([0.0, 0.0, 1.0])
    waypoints = [
        home, grasp + approach_height * up, grasp, grasp,
        grasp + lift_height * up, place + lift_height * up, place, place,
        place + approach_height * up, home,
    ]
    shares = np.array([s for _, s, _ in _SEGMENTS])
    shares = shares * rng.uniform(0.8, 1.25, size=len(shares))
    ends = np.concatenate([[0.0], np.cumsum(shares)])
    ends *= duration / ends[-1]
    time = np.linspace(0.0, duration, int(round(duration * rate)) + 1)
    hand = np.empty((len(time), 3))
    gripper = np.zeros(len(time))
    for k, (name, _, bow) in enumerate(_SEGMENTS):
        start, end = waypoints[k], waypoints[k + 1]
        t0, t1 = ends[k], ends[k + 1]
        inside = (time >= t0) & (time <= t1)
        tau = (time[inside] - t0) / (t1 - t0)
        warped = tau ** np.exp(rng.uniform(-speed_variation, speed_variation))
        s = minimum_jerk(warped)[:, None]
        offset = bow * rng.normal(0.0, path_deviation) * _sideways(
            rng, end - start)
        hand[inside] = start + s * (end - start) + np.sin(
            np.pi * tau)[:, None] * offset
        if name == "close":
            gripper[time >= 0.5 * (t0 + t1)] = 1.0
        if name == "open":
            gripper[time >= 0.5 * (t0 + t1)] = 0.0
    return HandMotion(time=time, hand=hand, gripper=gripper)


def _sideways(rng, direction):
    """A random unit vector perpendicular to `direction` (any if zero)."""
    v = rng.normal(size=3)
    norm = np.linalg.norm(direction)
    if norm > 1e-9:
        d = direction / norm
        v -= v.dot(d) * d
    return v / np.linalg.norm(v)
