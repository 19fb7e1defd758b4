"""Where a learned relation is tight: the demonstrator enforced it.

The paper's key idea (Sec. IV-C) is the contrast in a relation's variance
over time: small where every demonstration agreed (the hand at the cup
while grasping, the cup over the target while placing), large where they
did not. `inspect` and `relations.png` name the same spans with one rule:

    A relation is *tight* at time t where the standard deviation of every
    one of its axes is below a fixed threshold: `TIGHT_SIGMA_M` (1 cm) for
    a position relation (object - end effector), `TIGHT_SIGMA_DEG`
    (10 degrees) for an orientation track (per tangent axis) and for the
    joint relation (per joint).

The thresholds are absolute, so a relation that the demonstrations agree on
throughout is tight throughout, and one they never agree on is never tight.
(The learned variance floors, 1e-5 m^2 and 1e-3 / 1e-4 rad^2 by default,
are 3 mm, 1.8 deg and 0.6 deg: below the thresholds, so a relation held at
its floor is tight.)
"""

import dataclasses
import math

import numpy as np

from drake_imitation.core.demonstration import WORLD

#: A position relation is tight where every axis's sigma is below this, m.
TIGHT_SIGMA_M = 0.01
#: An orientation track or the joint relation is tight where every axis's
#: (joint's) sigma is below this, degrees.
TIGHT_SIGMA_DEG = 10.0


@dataclasses.dataclass(frozen=True)
class SigmaProfile:
    """One relation's largest per-axis standard deviation over time.

    Attributes:
        name: The relation: an object name (position relation),
            "orientation in world" / "orientation to <object>", or
            "joints".
        kind: "position" (metres), "orientation" or "joints" (radians).
        times: (K,) model times, seconds (the track's own grid).
        sigma: (K,) the largest sigma over the relation's axes at each
            time, metres or radians.
        threshold: The tight threshold in the same unit.
        tight: (K,) bool, sigma < threshold.
    """

    name: str
    kind: str
    times: np.ndarray
    sigma: np.ndarray
    threshold: float
    tight: np.ndarray

    @property
    def spans(self):
        """The tight spans, a list of (start, end) model times, s."""
        return spans(self.times, self.tight)


def orientation_label(frame):
    """The profile name of the orientation track relative to `frame`."""
    return (
        "orientation in world" if frame == WORLD else f"orientation to {frame}"
    )


def _profile(name, kind, track, threshold):
    t = np.asarray(track.times, dtype=float)
    sigma = np.sqrt(np.asarray(track.variance(t), dtype=float)).max(axis=1)
    return SigmaProfile(name, kind, t, sigma, threshold, sigma < threshold)


def sigma_profiles(model):
    """The `SigmaProfile` of every relation of a `TaskModel`: the position
    relations (learning order), the orientation tracks, then the joints.
    The gripper command is not a relation and has none."""
    angle = math.radians(TIGHT_SIGMA_DEG)
    profiles = [
        _profile(name, "position", model.relations[name], TIGHT_SIGMA_M)
        for name in model.relation_names
    ]
    profiles += [
        _profile(orientation_label(frame), "orientation", track, angle)
        for frame, track in model.orientations.items()
    ]
    if model.joints is not None:
        profiles.append(_profile("joints", "joints", model.joints, angle))
    return profiles


def spans(times, mask):
    """The spans where `mask` holds, as (start, end) pairs of `times`: a
    span starts at its first true sample and ends at the first false one
    after it (or the last time)."""
    out, start = [], None
    for ti, on in zip(times, mask, strict=True):
        if on and start is None:
            start = float(ti)
        if not on and start is not None:
            out.append((start, float(ti)))
            start = None
    if start is not None:
        out.append((start, float(times[-1])))
    return out
