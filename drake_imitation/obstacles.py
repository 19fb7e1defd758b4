"""Obstacle constraints added online during reproduction (Eq. 17-18).

An obstacle that no demonstration had becomes one more Gaussian on the next
displacement of a point of the robot: an attractor at distance `alpha` on
the side of the point away from the obstacle, with a variance that grows
with the distance, so the constraint matters near the obstacle and fades
far from it. Pure numpy; no pydrake.
"""

import dataclasses

import numpy as np

from drake_imitation.errors import ImitationError


@dataclasses.dataclass(frozen=True)
class Obstacle:
    """An obstacle for the constraint of Eq. 17-18.

    Attributes:
        position: (3,) world position x_O, metres.
        alpha: Desired distance, metres (> 0), Eq. 17.
        beta: Variance at contact, m^2 (> 0): the constraint's weight
            relative to the learned relations, Eq. 18.
        length_scale: Distance scale of the variance growth, metres; the
            paper's Eq. 18 is length_scale = 1.
    """

    position: tuple
    alpha: float = 0.1
    beta: float = 1e-3
    length_scale: float = 1.0

    def __post_init__(self):
        p = np.asarray(self.position, dtype=float)
        if p.shape != (3,) or not np.all(np.isfinite(p)):
            raise ImitationError(
                f"obstacle position must be 3 finite numbers, got "
                f"{self.position!r}"
            )
        for name in ("alpha", "beta", "length_scale"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise ImitationError(
                    f"obstacle {name} must be positive, got {value!r}"
                )
        object.__setattr__(self, "position", tuple(p))


def obstacle_constraint(point, obstacle):
    """The obstacle's Gaussian on the displacement of `point` (Eq. 17-18).

    Eq. 17 prints Delta_O = -alpha (x_E - x_O)/|x_E - x_O|, which points at
    the obstacle; the text ("an attractor at the opposite side of the end
    effector") and the purpose say away from it, which is what this returns.

    Args:
        point: (3,) the robot point x_E (end effector or closest point).
        obstacle: An `Obstacle`.

    Returns:
        (displacement (3,), variance float): Delta_O = alpha * n with n the
        unit vector from the obstacle to the point (+z when they coincide,
        so the result is never NaN), and
        Sigma_O = beta * exp(|x_E - x_O|^2 / length_scale^2) (times I).
    """
    offset = np.asarray(point, dtype=float) - np.asarray(obstacle.position)
    distance = float(np.linalg.norm(offset))
    n = offset / distance if distance > 1e-12 else np.array([0.0, 0.0, 1.0])
    exponent = min((distance / obstacle.length_scale) ** 2, 700.0)
    return obstacle.alpha * n, obstacle.beta * np.exp(exponent)
