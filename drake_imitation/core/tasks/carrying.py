"""The grasp rule, and the objects a kinematic person carries by it.

The rule (the simulated world's `systems.grasp.GraspLatch` decides by the
same function): an object is grasped when the gripper command closes while
the object's origin is within `reach` of the end effector, the nearest
such object if several are; it is held while the command stays closed,
its origin drawn onto the end effector's point at `draw_speed` and its
rotation relative to the hand kept; it is released when the command opens.

`carry` plays the rule along a planned hand motion, step by step as the
latch does, for a person driven kinematically (no physics): a released
object falls straight down, under gravity, back to the height it started
at (the support the scenario placed it on), and lands upright (turned
about the vertical only, as a cup settling on a table does).
"""

import numpy as np

#: m/s^2.
GRAVITY = 9.81

#: m/s: how fast a closing grip draws the object onto the end effector's
#: point (3 cm, the default reach, in 0.15 s).
DRAW_SPEED = 0.2


def choose_grasped(tool_position, object_positions, graspable, reach):
    """The object a closing grip takes: the nearest graspable object whose
    origin is within `reach` of the tool point.

    Args:
        tool_position: (3,) end-effector point, world.
        object_positions: (n, 3) object origins, world.
        graspable: (n,) bools.
        reach: metres.

    Returns:
        The object's index, or -1 for none.
    """
    gaps = np.linalg.norm(
        np.asarray(object_positions, dtype=float) - tool_position, axis=1
    )
    gaps[~np.asarray(graspable, dtype=bool)] = np.inf
    best = int(np.argmin(gaps)) if len(gaps) else -1
    return best if best >= 0 and gaps[best] <= reach else -1


def upright(rotation):
    """`rotation` turned about the vertical only: the same heading (its x
    axis projected on the horizontal plane), no tilt."""
    heading = np.arctan2(rotation[1, 0], rotation[0, 0])
    c, s = np.cos(heading), np.sin(heading)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def carry(
    tool_positions,
    tool_rotations,
    closed,
    object_positions,
    graspable,
    *,
    reach,
    draw_speed,
    step,
):
    """The objects' poses along a hand motion, by the grasp rule.

    Sample k is the time k * `step` (the grasp latch's update period):
    the rule decides with the hand and the command at sample k, and the
    poses of sample k follow.

    Args:
        tool_positions: (N, 3) end-effector point per sample, world.
        tool_rotations: (N, 3, 3) end-effector rotation per sample.
        closed: (N,) bools, the gripper command closed.
        object_positions: (n, 3) starting origins (rotation identity, as
            the station places objects).
        graspable: (n,) bools (free objects).
        reach: metres (`GraspConfig.reach`).
        draw_speed: m/s at which the fingers draw a grasped object's
            origin onto the end effector's point.
        step: seconds between samples.

    Returns:
        (positions (N, n, 3), rotations (N, n, 3, 3), grasps): the objects'
        poses per sample, and the number of grasps.
    """
    tool_positions = np.asarray(tool_positions, dtype=float)
    tool_rotations = np.asarray(tool_rotations, dtype=float)
    position = np.array(object_positions, dtype=float).reshape(-1, 3)
    n, samples = len(position), len(tool_positions)
    rotation = np.tile(np.eye(3), (n, 1, 1))
    rest_height = position[:, 2].copy()
    falling = np.zeros(n, dtype=bool)
    fall_speed = np.zeros(n)  # m/s downwards
    positions = np.empty((samples, n, 3))
    rotations = np.empty((samples, n, 3, 3))
    held, was_closed, grasps = -1, False, 0
    p_TO = R_TO = None
    for k in range(samples):
        p_WT, R_WT = tool_positions[k], tool_rotations[k]
        if held >= 0 and not closed[k]:
            rotation[held] = upright(rotation[held])
            falling[held] = True
            held = -1
        elif held < 0 and closed[k] and not was_closed:
            held = choose_grasped(p_WT, position, graspable, reach)
            if held >= 0:
                grasps += 1
                falling[held] = False
                fall_speed[held] = 0.0
                p_TO = R_WT.T @ (position[held] - p_WT)
                R_TO = R_WT.T @ rotation[held]
        was_closed = bool(closed[k])
        if held >= 0:
            gap = np.linalg.norm(p_TO)
            if gap > 1e-9:
                p_TO = p_TO * max(0.0, 1.0 - draw_speed * step / gap)
            position[held] = p_WT + R_WT @ p_TO
            rotation[held] = R_WT @ R_TO
        for i in np.flatnonzero(falling):
            fall_speed[i] += GRAVITY * step
            position[i, 2] -= fall_speed[i] * step
            if position[i, 2] <= rest_height[i]:
                position[i, 2] = rest_height[i]
                falling[i] = False
                fall_speed[i] = 0.0
        positions[k] = position
        rotations[k] = rotation
    return positions, rotations, grasps
