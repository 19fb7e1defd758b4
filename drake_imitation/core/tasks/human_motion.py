"""How the simulated person moves the hand in a pick-and-place.

Reach above the object, descend, close the hand, lift, carry, lower onto the
goal, open, back off, return. The hand turns as a person's does: over the
reach from its rest to a side grasp (the hand's approach axis horizontal,
pointing away from the person, its x axis up), held so while it works (the
cup upright, turning only about the vertical to face away from the
person), and back to rest on the return. A wiping hand holds the sponge
flat on the board the same way (the approach axis into the board).

Each segment is a minimum-jerk motion whose phase is warped by a random
power (non-uniform speed), long moves bow sideways by a random amount (a
hand never moves in straight lines), and the segment durations vary, so no
two demonstrations share a time axis. Pure numpy; everything random comes
from the caller's generator.
"""

import dataclasses

import numpy as np

from drake_imitation.core.rotations import exp_map, log_map


@dataclasses.dataclass
class HandMotion:
    """A planned hand motion.

    Attributes:
        time: (N,) seconds from 0.
        hand: (N, 3) hand (end-effector) positions, metres.
        gripper: (N,) hand command, 1 closed, 0 open.
        orientation: (N, 3, 3) the hand's rotation R_WE (its end-effector
            frame: +z the approach axis, out of the palm).
        free_roll: Whether the turn about the approach axis is free (a
            round sponge): only where that axis points is planned.
    """

    time: np.ndarray
    hand: np.ndarray
    gripper: np.ndarray
    orientation: np.ndarray
    free_roll: bool = False


#: The working hand: approach axis (+z) along world +x, x axis up.
FACING = np.column_stack([[0.0, 0.0, 1.0], [0.0, -1.0, 0.0], [1.0, 0.0, 0.0]])


def facing(azimuth):
    """(..., 3, 3) the working hand `FACING` turned about the vertical by
    `azimuth` (radians, from world +x towards +y)."""
    c, s = np.cos(azimuth), np.sin(azimuth)
    zero, one = np.zeros_like(c), np.ones_like(c)
    turn = np.stack(
        [
            np.stack([c, -s, zero], axis=-1),
            np.stack([s, c, zero], axis=-1),
            np.stack([zero, zero, one], axis=-1),
        ],
        axis=-2,
    )
    return turn @ FACING


def _orientations(time, ends, phases, rest, working):
    """The hand's rotation over the motion: `rest` turning to `working`
    (N, 3, 3) over the first segment, `working` until the last, and back
    to `rest` over it."""
    out = np.array(working, dtype=float)
    last = len(ends) - 2
    for k in (0, last):
        inside = (time >= ends[k]) & (time <= ends[k + 1])
        s = phases[k] if k == 0 else 1.0 - phases[k]
        # Geodesic from the rest towards the working rotation there.
        target = out[inside]
        turn = log_map(target @ rest.T)
        out[inside] = exp_map(s[:, None] * turn) @ rest
    return out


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
    rng,
    *,
    home,
    grasp,
    place,
    duration,
    speed_variation=0.3,
    path_deviation=0.01,
    lift_height=0.12,
    approach_height=0.08,
    rate=100.0,
    rest_orientation=FACING,
    origin=(0.0, 0.0, 0.0),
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
        rest_orientation: (3, 3) the hand's rotation at `home`.
        origin: (3,) where the person stands (the shoulder): the working
            hand faces away from it.

    Returns:
        A `HandMotion`.
    """
    home, grasp, place = (
        np.asarray(p, dtype=float) for p in (home, grasp, place)
    )
    up = np.array([0.0, 0.0, 1.0])
    waypoints = [
        home,
        grasp + approach_height * up,
        grasp,
        grasp,
        grasp + lift_height * up,
        place + lift_height * up,
        place,
        place,
        place + approach_height * up,
        home,
    ]
    shares = np.array([s for _, s, _ in _SEGMENTS])
    shares = shares * rng.uniform(0.8, 1.25, size=len(shares))
    ends = np.concatenate([[0.0], np.cumsum(shares)])
    ends *= duration / ends[-1]
    # Exactly: by rounding, ends[-1] can fall short of duration, and the
    # last sample would belong to no segment.
    ends[-1] = duration
    time = np.linspace(0.0, duration, int(round(duration * rate)) + 1)
    hand = np.empty((len(time), 3))
    gripper = np.zeros(len(time))
    phases = {}
    for k, (name, _, bow) in enumerate(_SEGMENTS):
        start, end = waypoints[k], waypoints[k + 1]
        t0, t1 = ends[k], ends[k + 1]
        inside = (time >= t0) & (time <= t1)
        tau = (time[inside] - t0) / (t1 - t0)
        warped = tau ** np.exp(rng.uniform(-speed_variation, speed_variation))
        s = minimum_jerk(warped)[:, None]
        phases[k] = s[:, 0]
        offset = (
            bow * rng.normal(0.0, path_deviation) * _sideways(rng, end - start)
        )
        hand[inside] = (
            start + s * (end - start) + np.sin(np.pi * tau)[:, None] * offset
        )
        if name == "close":
            gripper[time >= 0.5 * (t0 + t1)] = 1.0
        if name == "open":
            gripper[time >= 0.5 * (t0 + t1)] = 0.0
    away = hand - np.asarray(origin, dtype=float)
    orientation = _orientations(
        time,
        ends,
        phases,
        np.asarray(rest_orientation, dtype=float),
        facing(np.arctan2(away[:, 1], away[:, 0])),
    )
    return HandMotion(
        time=time, hand=hand, gripper=gripper, orientation=orientation
    )


def _sideways(rng, direction):
    """A random unit vector perpendicular to `direction` (any if zero)."""
    v = rng.normal(size=3)
    norm = np.linalg.norm(direction)
    if norm > 1e-9:
        d = direction / norm
        v -= v.dot(d) * d
    return v / np.linalg.norm(v)


def wiping_motion(
    rng,
    *,
    home,
    board,
    strokes,
    duration,
    sponge_radius,
    approach_distance=0.08,
    speed_variation=0.3,
    path_deviation=0.01,
    rate=100.0,
    rest_orientation=FACING,
):
    """Plans one human-like wipe of a board in a zig-zag.

    The sponge comes from `home` to a point in front of the bottom-left of
    the board, touches it, wipes up and down `strokes` times each (2 *
    strokes legs) while working to the right, lifts off, and returns. The
    legs are spread over the board's width with the sponge's footprint kept
    inside the board, so the same number of ups and downs covers boards of
    any size (a larger board: wider gaps between legs).

    Args:
        rng: numpy Generator.
        home: (3,) where the hand starts and ends.
        board: A `whiteboard.Board`.
        strokes: Number of up-and-down pairs.
        duration: Total duration, seconds.
        sponge_radius: Footprint radius, metres; the sponge centre (the end
            effector) stays this far out of the surface while wiping.
        approach_distance: How far in front of the board the sponge comes
            before touching it, metres.
        speed_variation, path_deviation, rate: as `pick_and_place_motion`
            (the deviations of the legs stay in the board plane).
        rest_orientation: (3, 3) the hand's rotation at `home`; over the
            reach the hand turns to face the board (`FACING`: the approach
            axis into it, the sponge flat on it).

    Returns:
        A `HandMotion` (gripper all zeros: nothing is grasped).
    """
    from drake_imitation.core.tasks.whiteboard import NORMAL

    home = np.asarray(home, dtype=float)
    legs = 2 * int(strokes)
    mu = min(sponge_radius / board.width, 0.5)
    mv = min(sponge_radius / board.height, 0.5)
    us = np.linspace(mu, 1.0 - mu, legs)
    r = sponge_radius
    waypoints = [
        home,
        board.point(us[0], mv, r + approach_distance),
        board.point(us[0], mv, r),
    ]
    segments = [("reach", 1.5, 1.0), ("touch", 0.5, 0.0)]
    v = mv
    for k, u in enumerate(us):
        if k > 0:
            waypoints.append(board.point(u, v, r))
            segments.append(("shift", 0.25, 0.0))
        v = 1.0 - mv if v == mv else mv
        waypoints.append(board.point(u, v, r))
        segments.append(("leg", 0.6, 0.3))
    waypoints += [board.point(us[-1], v, r + approach_distance), home]
    segments += [("lift", 0.5, 0.0), ("return", 1.5, 1.0)]
    shares = np.array([s for _, s, _ in segments])
    shares = shares * rng.uniform(0.8, 1.25, size=len(shares))
    ends = np.concatenate([[0.0], np.cumsum(shares)])
    ends *= duration / ends[-1]
    time = np.linspace(0.0, duration, int(round(duration * rate)) + 1)
    hand = np.empty((len(time), 3))
    phases = {}
    for k, (name, _, bow) in enumerate(segments):
        start, end = waypoints[k], waypoints[k + 1]
        t0, t1 = ends[k], ends[k + 1]
        inside = (time >= t0) & (time <= t1)
        tau = (time[inside] - t0) / (t1 - t0)
        warped = tau ** np.exp(rng.uniform(-speed_variation, speed_variation))
        s = minimum_jerk(warped)[:, None]
        phases[k] = s[:, 0]
        side = _sideways(rng, end - start)
        if name == "leg":  # stay on the board: bow within its plane
            side -= side.dot(NORMAL) * NORMAL
            side /= max(np.linalg.norm(side), 1e-12)
        offset = bow * rng.normal(0.0, path_deviation) * side
        hand[inside] = (
            start + s * (end - start) + np.sin(np.pi * tau)[:, None] * offset
        )
    orientation = _orientations(
        time,
        ends,
        phases,
        np.asarray(rest_orientation, dtype=float),
        np.tile(facing(0.0), (len(time), 1, 1)),
    )
    return HandMotion(
        time=time,
        hand=hand,
        gripper=np.zeros(len(time)),
        orientation=orientation,
        free_roll=True,
    )
