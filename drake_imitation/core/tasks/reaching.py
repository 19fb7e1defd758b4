"""Arm-sized reaching motions of a free hand, with their truth: the
demonstration sets of the leave-one-out and alignment studies (issue 15).

A person moving the hand from where it rests (the "start" marker) to a
"goal" object neither starts from rest nor stops still before the
recording ends: the hand is already moving in the first sample and is
still moving, at 5-15 cm/s, over the last 0.2 s. Each motion here is a
quintic Hermite profile along the line start -> goal with those end
speeds (zero acceleration at both ends), plus a lift above that line
(sin^2 of the phase, so it adds no end velocity) and a small sideways bow
(likewise): 0.3-0.5 m long, 1.4-1.8 s, starts spread by several cm. The
recorded samples carry a little measurement noise; the noiseless path is
kept as the truth.

Two odd members make the alignment study's sets: a demonstration much
slower than the others (the same path, twice the time), and a partial one
that stops short (the recording ends at a fraction of the path, the hand
away from the goal). Pure numpy; everything random comes from the
caller's seed.
"""

import dataclasses

import numpy as np

from drake_imitation.core.demonstration import Demonstration
from drake_imitation.errors import ImitationError

#: Objects of every demonstration: the marker the hand starts on (the
#: relation start - x_E is 0 in the first sample) and the goal (goal - x_E
#: is 0 at the end of a complete demonstration).
START, GOAL = "start", "goal"

#: Nominal positions, metres: the hand moves about 0.4 m forward-left and
#: lifts over the way, like an arm reaching across a table.
NOMINAL_START = np.array([0.30, -0.20, 0.80])
NOMINAL_GOAL = np.array([0.45, 0.15, 0.75])

#: Seconds over which "still moving at the end" is measured.
END_WINDOW = 0.2


@dataclasses.dataclass
class ReachingSet:
    """Demonstrations and the truth they were sampled from.

    Attributes:
        demos: The `Demonstration`s (noisy hand samples; objects "start"
            and "goal", fixed during each).
        truth: Per demonstration, the (N_k, 3) noiseless hand path over
            the whole intended motion, sampled on `truth_time[k]`: for a
            partial demonstration it goes on to the goal after the
            recording stopped.
        truth_time: Per demonstration, (N_k,) seconds from 0.
        odd: Index of the slow or partial demonstration, or None.
    """

    demos: list
    truth: list
    truth_time: list
    odd: int | None = None


def hermite_profile(u, start_slope, end_slope):
    """Quintic Hermite phase f(u) from 0 to 1 with given end slopes.

    f(0) = 0, f(1) = 1, f'(0) = start_slope, f'(1) = end_slope and
    f''(0) = f''(1) = 0.

    Args:
        u: Phase in [0, 1], any shape.
        start_slope, end_slope: df/du at u = 0 and u = 1.

    Returns:
        f(u), the shape of `u`.
    """
    u = np.clip(np.asarray(u, dtype=float), 0.0, 1.0)
    u3, u4, u5 = u**3, u**4, u**5
    h1 = u - 6 * u3 + 8 * u4 - 3 * u5  # slope at 0
    h3 = 10 * u3 - 15 * u4 + 6 * u5  # the unit rise
    h4 = -4 * u3 + 7 * u4 - 3 * u5  # slope at 1
    return start_slope * h1 + h3 + end_slope * h4


def reaching_path(
    u, start, goal, *, start_speed, end_speed, duration, lift=0.06, bow=0.0
):
    """The hand's position along one reaching motion.

    Args:
        u: (N,) phase t / duration in [0, 1].
        start, goal: (3,) positions, metres.
        start_speed, end_speed: m/s along start -> goal at u = 0 and 1.
        duration: Seconds.
        lift: Metres above the straight line at mid-phase.
        bow: Metres sideways (horizontal, normal to the line) at mid-phase.

    Returns:
        (N, 3) positions, metres.
    """
    start, goal = np.asarray(start, float), np.asarray(goal, float)
    line = goal - start
    length = float(np.linalg.norm(line))
    f = hermite_profile(
        u, start_speed * duration / length, end_speed * duration / length
    )
    side = np.cross([0.0, 0.0, 1.0], line / length)
    side /= max(np.linalg.norm(side), 1e-12)
    hump = np.sin(np.pi * np.asarray(u, float)) ** 2
    return (
        start
        + f[:, None] * line
        + hump[:, None] * (lift * np.array([0.0, 0.0, 1.0]) + bow * side)
    )


def end_speed(demo, window=END_WINDOW):
    """Mean hand speed over the last `window` seconds of a demonstration,
    m/s (path length over time, so noise adds a little)."""
    inside = demo.time >= demo.time[-1] - window
    ee = demo.end_effector[inside]
    # The chord, not the path: measurement noise would inflate a sum of
    # per-sample steps.
    return float(
        np.linalg.norm(ee[-1] - ee[0])
        / (demo.time[inside][-1] - demo.time[inside][0])
    )


def reaching_set(
    count=8,
    seed=0,
    *,
    rate=100.0,
    start_spread=0.04,
    goal_spread=0.03,
    duration=(1.4, 1.8),
    end_speeds=(0.02, 0.08),
    noise=0.0005,
    slow=False,
    partial=None,
):
    """Reaching demonstrations that start moving at once and end moving.

    Args:
        count: Number of demonstrations.
        seed: Seed of the generator (starts, goals, speeds, bows, noise).
        rate: Samples per second.
        start_spread, goal_spread: Half-width of the uniform offsets of
            start and goal from the nominal ones, per axis, metres.
        duration: (low, high) seconds of a demonstration.
        end_speeds: (low, high) m/s of the hand in the first and the last
            sample (over the last 0.2 s it averages 5-15 cm/s: it slows
            down towards the end).
        noise: Standard deviation of the measurement noise, metres.
        slow: Whether the last demonstration takes twice as long (same
            path; its end speed halves).
        partial: None, or a fraction in (0, 1): the last demonstration's
            recording stops there (of its duration), short of the goal.

    Returns:
        A `ReachingSet`.

    Raises:
        ImitationError: on bad settings.
    """
    if count < 2:
        raise ImitationError(f"count must be >= 2, got {count}")
    if slow and partial is not None:
        raise ImitationError("a set has one odd demonstration: slow or partial")
    if partial is not None and not 0.2 <= partial < 1.0:
        raise ImitationError(f"partial must be in [0.2, 1), got {partial}")
    rng = np.random.default_rng([seed, 15])
    demos, truth, truth_time = [], [], []
    for k in range(count):
        start = NOMINAL_START + rng.uniform(-start_spread, start_spread, 3)
        goal = NOMINAL_GOAL + rng.uniform(-goal_spread, goal_spread, 3)
        seconds = rng.uniform(*duration)
        v0, v1 = rng.uniform(*end_speeds, 2)
        lift, bow = rng.uniform(0.04, 0.08), rng.uniform(-0.02, 0.02)
        odd = k == count - 1
        if slow and odd:
            seconds, v0, v1 = 2.0 * seconds, 0.5 * v0, 0.5 * v1
        t = np.arange(int(round(seconds * rate)) + 1) / rate
        path = reaching_path(
            t / t[-1],
            start,
            goal,
            start_speed=v0,
            end_speed=v1,
            duration=t[-1],
            lift=lift,
            bow=bow,
        )
        truth.append(path)
        truth_time.append(t)
        if partial is not None and odd:
            keep = int(round(partial * (len(t) - 1))) + 1
            t, path = t[:keep], path[:keep]
        hand = path + rng.normal(0.0, noise, path.shape)
        n = len(t)
        demos.append(
            Demonstration(
                t,
                hand,
                {START: np.tile(start, (n, 1)), GOAL: np.tile(goal, (n, 1))},
            )
        )
    return ReachingSet(
        demos,
        truth,
        truth_time,
        odd=count - 1 if (slow or partial is not None) else None,
    )
