"""Obstacle constraints added online during reproduction (Eq. 17-18).

An obstacle that no demonstration had becomes one more Gaussian on the next
displacement of a point of the robot: it asks the point to stand `alpha`
away from the obstacle, with a variance that grows with the distance
(Eq. 18). The paper applies it at the end effector, in full 3-D
(`Obstacle`, `obstacle_constraint`). The whole-body constraints at the
closest point of every link (`ClearanceConstraint(s)`) act on that point's
distance alone: `distance_gaussians` gives the wanted change of each
distance and its variance, which the controller fuses along the normal.
Pure numpy, no pydrake; `kernels.distance_gaussian_arrays` is the compiled
form the controller calls at every update.
"""

import dataclasses

import numpy as np

from drake_imitation.core.kernels import distance_gaussian_arrays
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


def clearance_constraint(distance, normal, alpha, beta, length_scale=1.0):
    """The Gaussian of Eq. 17-18 for a robot point near an obstacle.

    Eq. 17 is the mean of a relation between the obstacle and the point,
    mu_O = -alpha n (the obstacle is to stand alpha away from the point, on
    the side opposite the normal: "an attractor at the opposite side");
    through Eq. 11 it asks the point to move by (alpha - d) n. It is applied
    one-sided, as a potential field: only while d < alpha, so an obstacle
    pushes and never pulls a distant robot towards itself.

    Args:
        distance: Signed distance d from the obstacle to the point, metres
            (negative inside).
        normal: (3,) unit vector n from the obstacle towards the point.
        alpha: Desired distance, metres (Eq. 17).
        beta: Variance at contact, m^2 (Eq. 18).
        length_scale: Distance scale of Eq. 18, metres (the paper: 1).

    Returns:
        (displacement (3,), variance): Delta = max(alpha - d, 0) n and
        Sigma_O = beta * exp(max(d, 0)^2 / length_scale^2) (times I). The
        paper's d is a distance, never negative; inside the obstacle the
        variance stays beta, the contact value, so that the push out grows
        as the point sinks in instead of fading with exp(d^2).
    """
    (push,), (variance,) = distance_gaussians(
        [distance], [alpha], [beta], [length_scale]
    )
    return push * np.asarray(normal, dtype=float), variance


def distance_gaussians(distances, alphas, betas, length_scales):
    """Eq. 17-18 on the distances alone (what the whole-body constraints
    ask, along each normal): the wanted change max(alpha - d, 0) of every
    distance and its variance beta exp(max(d, 0)^2 / length_scale^2), as
    `clearance_constraint`.

    Args:
        distances: (k,) signed distances d, metres.
        alphas, betas, length_scales: (k,) the obstacles' parameters.

    Returns:
        (pushes (k,), variances (k,)).
    """
    return distance_gaussian_arrays(
        *(
            np.asarray(a, dtype=float)
            for a in (distances, alphas, betas, length_scales)
        )
    )


def obstacle_constraint(point, obstacle):
    """Eq. 17-18 for a point obstacle (the paper's marker) at the end
    effector: d = |x_E - x_O|, n = (x_E - x_O) / d (+z when they coincide,
    so the result is never NaN). See `clearance_constraint`.

    Args:
        point: (3,) the robot point x_E.
        obstacle: An `Obstacle`.

    Returns:
        (displacement (3,), variance float).
    """
    offset = np.asarray(point, dtype=float) - np.asarray(obstacle.position)
    distance = float(np.linalg.norm(offset))
    n = offset / distance if distance > 1e-12 else np.array([0.0, 0.0, 1.0])
    return clearance_constraint(
        distance, n, obstacle.alpha, obstacle.beta, obstacle.length_scale
    )


@dataclasses.dataclass(frozen=True)
class ClearanceConstraint:
    """The closest point of one robot body to one obstacle (whole-body
    clearance), as `ObstacleConstraintSource` finds it.

    Attributes:
        body: Name of the robot body the point is fixed to.
        point: (3,) the point in world, metres, at the instant of the
            distance query.
        distance: Signed distance to the obstacle, metres.
        normal: (3,) unit vector from the obstacle to the point, world.
        obstacle: Name of the obstacle.
        alpha, beta, length_scale: the obstacle's Eq. 17-18 parameters.
    """

    body: str
    point: np.ndarray
    distance: float
    normal: np.ndarray
    obstacle: str
    alpha: float
    beta: float
    length_scale: float = 1.0

    def gaussian(self):
        """(displacement (3,), variance) of Eq. 17-18 for this point, in
        3-D; the controller uses only its part along `normal`
        (`distance_gaussians`)."""
        return clearance_constraint(
            self.distance, self.normal, self.alpha, self.beta, self.length_scale
        )


@dataclasses.dataclass(frozen=True, eq=False)
class ClearanceConstraints:
    """The clearance constraints of one instant, as arrays: what
    `ObstacleConstraintSource` outputs and `RelationController` fuses.
    A sequence of `ClearanceConstraint`s (len, index, iterate).

    Attributes:
        bodies: k robot body names.
        points: (k, 3) closest points on the robot, world, metres.
        distances: (k,) signed distances, metres.
        normals: (k, 3) unit vectors from the obstacles to the points.
        obstacles: k obstacle names.
        alphas, betas, length_scales: (k,) the obstacles' Eq. 17-18
            parameters.
    """

    bodies: tuple = ()
    points: np.ndarray = dataclasses.field(
        default_factory=lambda: np.zeros((0, 3))
    )
    distances: np.ndarray = dataclasses.field(
        default_factory=lambda: np.zeros(0)
    )
    normals: np.ndarray = dataclasses.field(
        default_factory=lambda: np.zeros((0, 3))
    )
    obstacles: tuple = ()
    alphas: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0))
    betas: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0))
    length_scales: np.ndarray = dataclasses.field(
        default_factory=lambda: np.zeros(0)
    )

    @classmethod
    def of(cls, constraints):
        """The batch of an iterable of `ClearanceConstraint`s, in order."""
        constraints = list(constraints)
        if not constraints:
            return cls()
        return cls(
            bodies=tuple(c.body for c in constraints),
            points=np.array([c.point for c in constraints], dtype=float),
            distances=np.array([c.distance for c in constraints], float),
            normals=np.array([c.normal for c in constraints], dtype=float),
            obstacles=tuple(c.obstacle for c in constraints),
            alphas=np.array([c.alpha for c in constraints], dtype=float),
            betas=np.array([c.beta for c in constraints], dtype=float),
            length_scales=np.array(
                [c.length_scale for c in constraints], dtype=float
            ),
        )

    def __len__(self):
        return len(self.bodies)

    def __getitem__(self, i):
        if not -len(self) <= i < len(self):
            raise IndexError(f"constraint {i} of {len(self)}")
        return ClearanceConstraint(
            body=self.bodies[i],
            point=self.points[i],
            distance=float(self.distances[i]),
            normal=self.normals[i],
            obstacle=self.obstacles[i],
            alpha=float(self.alphas[i]),
            beta=float(self.betas[i]),
            length_scale=float(self.length_scales[i]),
        )

    def distance_gaussians(self):
        """(pushes (k,), variances (k,)): `distance_gaussians` of all."""
        return distance_gaussians(
            self.distances, self.alphas, self.betas, self.length_scales
        )
