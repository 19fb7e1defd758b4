"""Demonstrations made without simulating: fast inputs for CLI tests."""

import numpy as np

from drake_imitation.core.demonstration import Demonstration


def synthetic_demo(seed=0, num_samples=30):
    """A plausible pick-and-place demonstration (no simulation)."""
    rng = np.random.default_rng(seed)
    time = np.arange(num_samples) * 0.2
    phase = time / time[-1]
    cup = np.array([0.33, -0.15, 0.77]) + rng.normal(0, 0.01, 3)
    target = np.array([0.33, 0.15, 0.72]) + rng.normal(0, 0.01, 3)
    ee = np.outer(1 - phase, cup) + np.outer(phase, target)
    joints = np.outer(phase, np.linspace(0.1, 0.7, 7))
    gripper = ((phase > 0.3) & (phase < 0.7)).astype(float)
    return Demonstration(
        time,
        ee,
        {
            "cup": np.tile(cup, (num_samples, 1)),
            "target": np.tile(target, (num_samples, 1)),
        },
        joints=joints,
        gripper=gripper,
    )
