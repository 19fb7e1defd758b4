"""The whiteboard-cleaning task (Fig. 8, 9): board geometry, the swept
area, the wiping demonstrator, and the three scenarios end to end."""

import json
from pathlib import Path

import numpy as np
import pytest

from drake_imitation.core.tasks.human_motion import wiping_motion
from drake_imitation.core.tasks.whiteboard import (
    NORMAL,
    Board,
    in_contact,
    swept_mask,
)
from drake_imitation.errors import ImitationError
from drake_imitation.experiments.experiment import simulate
from drake_imitation.station.loading import load_scenario

pytestmark = pytest.mark.drake  # needs pydrake (see conftest.py)

SCENARIOS = Path(__file__).resolve().parent.parent / "scenarios"


def test_corners_round_trip_and_order():
    board = Board((0.5, 0.1, 1.0), 0.4, 0.3)
    corners = board.corners()
    np.testing.assert_allclose(corners[0], [0.5, 0.3, 0.85])  # bottom-left
    np.testing.assert_allclose(corners[2], [0.5, -0.1, 1.15])  # top-right
    again = Board.from_corners(corners)
    np.testing.assert_allclose(again.center, board.center)
    assert again.width == pytest.approx(0.4)
    assert again.height == pytest.approx(0.3)


def test_corners_out_of_order_or_not_planar_raise():
    corners = Board((0.5, 0.0, 1.0), 0.4, 0.3).corners()
    with pytest.raises(ImitationError, match="out of order"):
        Board.from_corners(corners[[1, 0, 3, 2]])
    bent = corners.copy()
    bent[2, 0] += 0.05
    with pytest.raises(ImitationError, match="planar: corner 2"):
        Board.from_corners(bent)
    skewed = corners.copy()
    skewed[2, 1] -= 0.05
    with pytest.raises(ImitationError, match="rectangle"):
        Board.from_corners(skewed)
    with pytest.raises(ImitationError, match="width"):
        Board((0.5, 0.0, 1.0), 0.0, 0.3)


def test_swept_mask_of_one_stroke_is_a_capsule():
    board = Board((0.5, 0.0, 1.0), 0.4, 0.3)
    radius = 0.04
    # A stroke along the full height at u = 0.2 m, in contact.
    path = board.point(np.full(20, 0.5), np.linspace(0.25, 0.75, 20), radius)
    contact = in_contact(board, path, radius)
    assert contact.all()
    mask, u, v = swept_mask(board, path, contact, radius, resolution=0.002)
    # Closed form: a capsule of radius r around the segment v in
    # [0.075, 0.225] at u = 0.2, clipped to the board.
    area = 2 * radius * 0.15 + np.pi * radius**2
    assert mask.sum() * 0.002**2 == pytest.approx(area, rel=0.02)
    # Lifted 2 cm off the board: no contact, nothing swept.
    lifted = path + 0.02 * NORMAL
    assert not in_contact(board, lifted, radius).any()


def test_wiping_motion_has_the_same_number_of_ups_and_downs():
    rng = np.random.default_rng(3)
    for width, height in [(0.3, 0.22), (0.45, 0.35)]:
        board = Board((0.46, -0.05, 1.05), width, height)
        motion = wiping_motion(
            rng,
            home=[0.3, 0.0, 1.0],
            board=board,
            strokes=4,
            duration=16.0,
            sponge_radius=0.04,
        )
        touching = in_contact(board, motion.hand, 0.04)
        _, v, _ = board.coordinates(motion.hand[touching])
        direction = np.sign(np.diff(v))
        direction = direction[direction != 0]
        turns = np.count_nonzero(np.diff(direction) != 0)
        assert turns == 7  # 8 legs: up, down, ... with 7 turnarounds
        # The sponge's footprint stays on the board.
        u, v, _ = board.coordinates(motion.hand[touching])
        assert u.min() >= 0.04 - 1e-9 and u.max() <= width - 0.04 + 1e-9


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    out = {}
    for name in ("whiteboard", "whiteboard_resized", "whiteboard_obstacle"):
        folder = tmp_path_factory.mktemp(name) / "out"
        simulate(load_scenario(SCENARIOS / f"{name}.yaml"), folder)
        out[name] = (json.loads((folder / "metrics.json").read_text()), folder)
    return out


@pytest.mark.slow
def test_whiteboard_covers_the_board(runs):
    metrics, folder = runs["whiteboard"]
    assert metrics["success"]
    assert metrics["coverage"] >= 0.9
    assert (folder / "board.png").stat().st_size > 10_000


@pytest.mark.slow
def test_resized_board_is_wiped_but_less_well(runs):
    """The paper: on a board much larger than demonstrated "there might be
    parts that will not be covered by the sponge". Measured, not hidden."""
    metrics, _ = runs["whiteboard_resized"]
    small, _ = runs["whiteboard"]
    assert metrics["board_width_m"] == pytest.approx(0.57)
    assert 0.5 < metrics["coverage"] < small["coverage"]


@pytest.mark.slow
def test_resized_board_coverage_target(runs):
    # A board 1.5 times the largest demonstrated (demonstrations over a
    # wider range of smaller sizes, Parzen window 0.1 s): measured 0.89;
    # 0.84-0.92 with other demonstrations (seeds 3, 5, 7).
    board = load_scenario(SCENARIOS / "whiteboard_resized.yaml").whiteboard
    assert board.reproduced.width == pytest.approx(
        1.5 * max(board.demonstrated.width)
    )
    assert board.reproduced.height == pytest.approx(
        1.5 * max(board.demonstrated.height)
    )
    metrics, _ = runs["whiteboard_resized"]
    assert metrics["coverage"] >= 0.8


@pytest.mark.slow
def test_obstacle_area_is_not_wiped(runs):
    metrics, folder = runs["whiteboard_obstacle"]
    assert metrics["obstacle_area_contact_fraction"] == 0.0
    assert metrics["coverage"] >= 0.8
    assert (folder / "obstacle_relation.png").exists()


@pytest.mark.slow
def test_obstacle_is_never_touched(runs):
    # Measured 17.8 mm (14-20 mm with the marker moved by 5-10 mm, 13-14 mm
    # with other demonstrations): the sponge lifts off, with a margin.
    metrics, _ = runs["whiteboard_obstacle"]
    assert metrics["min_clearance_m"] > 0.005
    assert metrics["success"]
