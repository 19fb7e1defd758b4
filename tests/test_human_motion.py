"""The simulated person's pick-and-place motion (human_motion.py)."""

import numpy as np

from drake_imitation.core.tasks.human_motion import pick_and_place_motion

HOME = np.array([0.36, -0.03, 1.0])
GRASP = np.array([0.33, -0.16, 0.77])
PLACE = np.array([0.33, 0.15, 0.77])


def test_every_sample_lies_on_the_motion_for_any_seed_and_duration():
    # Regression: by rounding, the last sample once fell outside every
    # segment and kept np.empty's garbage (seen as [0, 0, 0] at seed 5 of
    # u_obstacle.yaml).
    for seed in range(400):
        rng = np.random.default_rng(seed)
        duration = rng.uniform(5.5, 7.5)
        motion = pick_and_place_motion(
            rng, home=HOME, grasp=GRASP, place=PLACE, duration=duration
        )
        assert np.all(np.isfinite(motion.hand)), seed
        np.testing.assert_allclose(motion.hand[-1], HOME, atol=1e-9)
        np.testing.assert_allclose(motion.hand[0], HOME, atol=1e-9)
        # Never farther from home than the farthest waypoint plus a bow.
        reach = max(np.linalg.norm(p - HOME) for p in (GRASP, PLACE))
        assert np.linalg.norm(motion.hand - HOME, axis=1).max() < reach + 0.2


def test_the_gripper_closes_once_and_opens_once():
    motion = pick_and_place_motion(
        np.random.default_rng(0),
        home=HOME,
        grasp=GRASP,
        place=PLACE,
        duration=6.0,
    )
    changes = np.flatnonzero(np.diff(motion.gripper) != 0)
    assert len(changes) == 2
    assert motion.gripper[changes[0] + 1] == 1.0
    assert motion.gripper[changes[1] + 1] == 0.0
