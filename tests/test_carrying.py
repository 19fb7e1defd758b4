"""Tests of the grasp rule and of the objects a kinematic person carries
(core.tasks.carrying), against closed forms."""

import numpy as np

from drake_imitation.core.rotations import exp_map, geodesic_angle
from drake_imitation.core.tasks.carrying import (
    GRAVITY,
    carry,
    choose_grasped,
    upright,
)

STEP = 0.005


def test_choose_grasped_takes_the_nearest_graspable_within_reach():
    objects = [[0.02, 0, 0], [0.01, 0, 0], [0.005, 0, 0], [0.5, 0, 0]]
    graspable = [True, True, False, True]
    # The nearest (index 2) cannot be grasped: the next nearest is taken.
    assert choose_grasped(np.zeros(3), objects, graspable, 0.03) == 1
    assert choose_grasped(np.zeros(3), objects, graspable, 0.009) == -1
    assert (
        choose_grasped(np.array([0.5, 0, 0.02]), objects, graspable, 0.03) == 3
    )
    assert choose_grasped(np.zeros(3), np.zeros((0, 3)), [], 0.03) == -1


def test_upright_keeps_the_heading_and_removes_the_tilt():
    heading = exp_map([0.0, 0.0, 0.7])
    tilted = exp_map([0.1, -0.05, 0.0]) @ heading
    level = upright(tilted)
    assert np.allclose(level[:, 2], [0, 0, 1])
    assert np.isclose(np.arctan2(level[1, 0], level[0, 0]), 0.7, atol=0.01)
    assert np.allclose(upright(heading), heading)


def _straight_motion(n, start, velocity):
    t = np.arange(n) * STEP
    positions = np.asarray(start) + t[:, None] * np.asarray(velocity)
    return t, positions, np.tile(np.eye(3), (n, 1, 1))


def test_a_grasped_object_is_drawn_in_then_moves_and_turns_with_the_hand():
    n = 200
    t, hand, _ = _straight_motion(n, [0.0, 0.0, 0.1], [0.2, 0.0, 0.0])
    turning = exp_map(np.outer(t, [0.0, 0.0, 1.0]))  # 1 rad/s about z
    closed = t >= 0.1
    start = hand[20] + [0.0, 0.02, 0.0]  # 2 cm beside the hand at the grasp
    positions, rotations, grasps = carry(
        hand,
        turning,
        closed,
        [start],
        [True],
        reach=0.03,
        draw_speed=0.2,
        step=STEP,
    )
    assert grasps == 1
    assert np.allclose(positions[:20, 0], start)  # untouched before
    # Drawn in at 0.2 m/s: 2 cm in 0.1 s (20 steps), on the hand after.
    gap = np.linalg.norm(positions[:, 0] - hand, axis=1)
    assert np.isclose(gap[20], 0.02 - 0.2 * STEP)
    assert np.isclose(gap[25], 0.02 - 6 * 0.2 * STEP)
    assert np.allclose(gap[41:], 0.0, atol=1e-12)
    # Its rotation relative to the hand stays what it was (identity then
    # the hand's at the grasp).
    relative = np.einsum("kji,kjl->kil", turning[20:], rotations[20:, 0])
    assert np.allclose(relative, turning[20].T, atol=1e-12)


def test_a_released_object_falls_to_its_starting_height_and_lands_upright():
    n = 400
    t, hand, _ = _straight_motion(n, [0.0, 0.0, 0.77], [0.0, 0.0, 0.0])
    lift = np.where(t < 0.5, 0.77, 0.77 + np.minimum(t - 0.5, 0.5) * 0.1)
    hand[:, 2] = lift  # up 5 cm, then held still
    tilt = exp_map([0.2, 0.0, 0.0])
    rotations_hand = np.tile(tilt, (n, 1, 1))
    closed = (t >= 0.1) & (t < 1.2)
    positions, rotations, _ = carry(
        hand,
        rotations_hand,
        closed,
        [[0.0, 0.0, 0.77]],
        [True],
        reach=0.03,
        draw_speed=0.2,
        step=STEP,
    )
    release = int(np.flatnonzero(t >= 1.2)[0])
    assert np.isclose(positions[release - 1, 0, 2], 0.82)
    # Free fall of 5 cm: sqrt(2 h / g) = 0.101 s, within a step or two.
    landed = release + int(np.flatnonzero(positions[release:, 0, 2] <= 0.77)[0])
    assert (
        abs((landed - release) * STEP - np.sqrt(2 * 0.05 / GRAVITY)) < 2 * STEP
    )
    assert np.allclose(positions[landed:, 0], [0.0, 0.0, 0.77])
    assert np.degrees(geodesic_angle(rotations[-1, 0], np.eye(3))) < 1e-9


def test_no_grasp_out_of_reach_nor_without_a_closing_command():
    n = 100
    t, hand, rotations = _straight_motion(n, [0.0, 0.0, 0.0], [0.5, 0.0, 0.0])
    cup = [0.25, 0.0, 0.0]  # the hand passes it at t = 0.5 s
    # Closed all along (from before the hand gets there): no closing near
    # the cup, no grasp.
    positions, _, grasps = carry(
        hand,
        rotations,
        np.ones(n, bool),
        [cup],
        [True],
        reach=0.03,
        draw_speed=0.2,
        step=STEP,
    )
    assert grasps == 0
    assert np.allclose(positions[:, 0], cup)
    # Closing far away: none either; a fixed object is never taken.
    for closed, graspable in (((t >= 0.1), True), ((t >= 0.5), False)):
        positions, _, grasps = carry(
            hand,
            rotations,
            closed,
            [cup],
            [graspable],
            reach=0.03,
            draw_speed=0.2,
            step=STEP,
        )
        assert grasps == 0 and np.allclose(positions[:, 0], cup)
