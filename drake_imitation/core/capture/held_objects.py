"""Where a held object is: with the hand that holds it (marker capture).

A held cup is mostly hidden by the hand holding it, so its own markers'
estimate drifts; the hand's is seen. `held_with_the_hand` places it by
the hand instead, for the in-simulation recorder (`MarkerRecorder`) and
for capture from a video alike.
"""

import numpy as np

#: An object this near the hand when the hand closes is taken as held, m
#: (the grasp rule's reach).
HELD_REACH = 0.03


def held_with_the_hand(samples):
    """The samples with each held object placed by the hand: while the
    hand is closed on an object (its estimate within `HELD_REACH` of the
    hand when the hand closed), the object moves rigidly with the hand, at
    the offset it had then; once let go, it stays where the hand left it
    until its own estimate comes back within `HELD_REACH` of there. A held
    cup is mostly hidden by the hand holding it, and its own markers'
    estimate drifts (up to 20 cm in a side grasp, and lags after the
    release); the hand's is seen.

    Args:
        samples: list of (t, q, end effector (3,), objects (n, 3), gripper
            in [0, 1], (3, 3) end-effector rotation) tuples.

    Returns:
        The same list with the held objects' positions replaced.
    """
    out, held, left, closed = [], None, None, False
    for t, q, ee, objects, grip, rotation in samples:
        now_closed = grip >= 0.5
        if now_closed and not closed:
            left = None
            gaps = np.linalg.norm(objects - ee, axis=1)
            k = int(np.argmin(gaps)) if len(gaps) else -1
            held = None
            if k >= 0 and gaps[k] <= HELD_REACH:
                offset = np.asarray(rotation).T @ (objects[k] - ee)
                held = (k, offset)
        elif not now_closed and held is not None:
            k, offset = held
            left = (k, ee + np.asarray(rotation) @ offset)
            held = None
        closed = now_closed
        if held is not None:
            k, offset = held
            objects = objects.copy()
            objects[k] = ee + np.asarray(rotation) @ offset
        elif left is not None:
            k, where = left
            if np.linalg.norm(objects[k] - where) <= HELD_REACH:
                left = None
            else:
                objects = objects.copy()
                objects[k] = where
        out.append((t, q, ee, objects, grip, rotation))
    return out
