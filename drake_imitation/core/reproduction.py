"""Incremental reproduction of a learned task (Sec. V-A, Eq. 10-16).

`IncrementalPolicy` is one step of the paper's incremental optimisation:
given the time, the configuration, the end effector's position and Jacobian
and the objects' positions, it returns the mean and covariance of the
product of the N + 1 Gaussians (N relations, the joint relation, and any
obstacle constraints). `reproduce` runs it over a kinematic model alone; the
Drake `RelationController` runs the same policy inside a simulation.

Pure numpy, no pydrake; the step's arithmetic is compiled by numba
(`kernels.incremental_step`), because the controller runs it at 1 kHz and
numpy's per-call overhead on these 3 x 7 arrays was most of the update's
time.
"""

import dataclasses
from collections.abc import Callable, Mapping, Sequence

import numpy as np
from numpy.typing import ArrayLike

from drake_imitation.core.fusion import check_status, task_information
from drake_imitation.core.kernels import (
    SOLVED,
    Distances,
    Learned,
    Orientations,
    Prior,
    StepSettings,
    incremental_step,
    interpolate_row,
    interpolate_row_into,
    select_frames,
)
from drake_imitation.core.kinematics import Kinematics
from drake_imitation.core.obstacles import Obstacle, obstacle_constraint
from drake_imitation.core.relations import TaskModel
from drake_imitation.core.rotations import matrix_to_quaternion
from drake_imitation.errors import ImitationError

#: rad^2: an orientation axis whose learned variance never comes below this
#: (about 18 degrees of sigma) was never tight and does not constrain.
TIGHT_ORIENTATION_VARIANCE = 0.1


class IncrementalPolicy:
    """The incremental maximum-likelihood step of Eq. 10-16.

    All learned tracks are stacked on one time grid at construction, so a
    step costs one table lookup, one SVD of J and one small solve.

    Args:
        model: A learned `TaskModel`.
        num_positions: Joints m of the imitator.
        damping: lambda of the damped least squares (Eq. 12-13).
        joint_constraints: Use the learned joint relation (Eq. 14). Only
            meaningful when the imitator's body matches the demonstrator's.
        rest_variance: rad^2, variance of a zero-displacement prior on each
            joint per step; keeps the fusion invertible when the relations
            leave joint directions free. np.inf disables it.
        singular_value_floor: see `fusion.task_information`.
        position_lower_limits, position_upper_limits: (m,) joint limits the
            step is clipped to (None: unlimited).
        velocity_limits: (m,) rad/s; a step of length dt moves each joint at
            most velocity_limit * dt, the whole step scaled down so that
            none exceeds it and its direction is kept (None: unlimited).
        orientation: Use the model's orientation tracks (`TaskModel.
            orientations`): the angular rows of the fusion, through the
            end effector's angular Jacobian. `step` then needs `rotation`
            and `angular_jacobian`.
        tight_variance: rad^2. An orientation axis whose learned variance
            never comes below this was never tight, and does not constrain
            (a loose yaw, say).
        max_speed: m/s. A step of length dt asks the end effector to move
            at most max_speed * dt towards where the relations want it
            (np.inf: as far as they ask).
        max_turn_rate: rad/s. A step of length dt asks the end effector to
            turn at most max_turn_rate * dt towards each orientation
            track's mean (np.inf: all the way). Both caps keep the
            linearised step short enough to hold, and none of its parts
            starved by another: a step scaled down to the velocity limit
            scales all its corrections down together.
    """

    def __init__(
        self,
        model,
        num_positions,
        *,
        damping=0.1,
        joint_constraints=True,
        rest_variance=1.0,
        singular_value_floor=1e-3,
        position_lower_limits=None,
        position_upper_limits=None,
        velocity_limits=None,
        orientation=True,
        tight_variance=TIGHT_ORIENTATION_VARIANCE,
        max_speed=np.inf,
        max_turn_rate=np.inf,
    ):
        m = int(num_positions)
        if damping < 0 or not np.isfinite(damping):
            raise ImitationError(f"damping must be >= 0, got {damping!r}")
        if not rest_variance > 0:
            raise ImitationError(
                f"rest_variance must be > 0, got {rest_variance!r}"
            )
        self.relation_names = tuple(sorted(model.relations))
        orientations = dict(model.orientations) if orientation else {}
        unknown = set(orientations) - {"world", *self.relation_names}
        if unknown:
            raise ImitationError(
                f"orientation tracks {sorted(unknown)} are neither 'world' "
                f"nor a relation's object ({list(self.relation_names)})"
            )
        #: The orientation tracks used, in table order.
        self.orientation_names = tuple(sorted(orientations))
        self.joint_constraints = bool(joint_constraints)
        if self.joint_constraints:
            if model.joints is None:
                raise ImitationError(
                    "joint constraints are on but the task model learned no "
                    "joint relation (the demonstrations had no joints)"
                )
            if model.joints.dim != m:
                raise ImitationError(
                    f"joint constraints need an imitator with "
                    f"{model.joints.dim} joints like the demonstrator, got "
                    f"{m}; switch joint constraints off for another body"
                )
        self.num_positions = m
        self.damping = float(damping)
        self.rest_variance = float(rest_variance)
        self.singular_value_floor = float(singular_value_floor)
        if not max_speed > 0:
            raise ImitationError(f"max_speed must be > 0, got {max_speed!r}")
        self.max_speed = float(max_speed)
        if not max_turn_rate > 0:
            raise ImitationError(
                f"max_turn_rate must be > 0, got {max_turn_rate!r}"
            )
        self.max_turn_rate = float(max_turn_rate)
        self.duration = float(model.duration)
        self._lower = _limits(position_lower_limits, m, -np.inf)
        self._upper = _limits(position_upper_limits, m, np.inf)
        self._velocity = _limits(velocity_limits, m, np.inf)

        # One table of every learned track on one grid, columns: relation
        # means (3n), relation variances (3n), joint means and variances
        # (m each, if used), orientation quaternions (4k) and variances
        # (3k), gripper mean and variance (1 each, if learned).
        relations = [model.relations[n] for n in self.relation_names]
        rotations = [orientations[n] for n in self.orientation_names]
        extra = []
        if self.joint_constraints:
            extra.append(model.joints)
        tracks = relations + extra + rotations
        if model.gripper is not None:
            tracks.append(model.gripper)
        grid = (
            np.unique(np.concatenate([t.times for t in tracks]))
            if tracks
            else np.array([0.0, self.duration])
        )
        if len(grid) < 2:
            grid = np.array([grid[0], grid[0] + 1.0])
        columns = [np.zeros((len(grid), 0))]
        columns += [r.mean(grid) for r in relations]
        columns += [r.variance(grid) for r in relations]
        for track in extra:
            columns += [track.mean(grid), track.variance(grid)]
        columns += [_continuous_quaternions(r, grid) for r in rotations]
        columns += [r.variance(grid) for r in rotations]
        if model.gripper is not None:
            columns += [model.gripper.mean(grid), model.gripper.variance(grid)]
        self._grid = np.asarray(grid, dtype=float)
        self._table = np.hstack(columns)
        self._has_gripper = model.gripper is not None
        # Column of the gripper mean (the last two columns are its mean and
        # variance).
        self._gripper_column = self._table.shape[1] - 2
        self._rest_precision = (
            1.0 / self.rest_variance if np.isfinite(self.rest_variance) else 0.0
        )
        # The compiled step's groups are kept as plain tuples (see
        # `kernels.incremental_step`), built by their named types.
        self._settings = tuple(
            StepSettings(
                self.damping,
                self.singular_value_floor,
                self._rest_precision,
                self.joint_constraints,
                self._lower,
                self._upper,
            )
        )
        self._no_distances = tuple(
            Distances(np.zeros((0, m)), np.zeros(0), np.zeros(0))
        )
        self._no_task_gaussian = (np.zeros(3), np.zeros(3))
        self._no_joint_gaussian = (np.zeros((m, m)), np.zeros(m))
        # The prior of a step without obstacles or point constraints (the
        # compiled step copies what it adds to: shared zeros will do).
        self._no_prior = tuple(
            Prior(*self._no_task_gaussian, *self._no_joint_gaussian)
        )
        self._unlimited = np.full(m, np.inf)
        self._reach = (None, self._unlimited)  # (dt, velocity * dt)
        k = len(rotations)
        # The row `step` reads, rewritten in place at every step, and the
        # table's columns as named views of it (see above).
        n3, joints = 3 * len(relations), m if self.joint_constraints else 0
        start = 2 * n3 + 2 * joints
        self._row = np.empty(self._table.shape[1])
        self._learned = tuple(
            Learned(
                self._row[:n3].reshape(-1, 3),
                self._row[n3 : 2 * n3].reshape(-1, 3),
                self._row[2 * n3 : 2 * n3 + joints],
                self._row[2 * n3 + joints : start],
                self._row[start : start + 4 * k].reshape(k, 4),
                self._row[start + 4 * k : start + 7 * k].reshape(k, 3),
            )
        )
        self._frame_of = [
            None if n == "world" else self.relation_names.index(n)
            for n in self.orientation_names
        ]
        # The tracks relative to an object, and those objects' indices.
        self._object_tracks = (
            np.array(
                [j for j, i in enumerate(self._frame_of) if i is not None],
                dtype=np.int64,
            ),
            np.array(
                [i for i in self._frame_of if i is not None], dtype=np.int64
            ),
        )
        self._axes = np.array(
            [np.min(r.variances, axis=0) < tight_variance for r in rotations],
            dtype=float,
        ).reshape(k, 3)
        # The step's frames and free flags, rewritten in place per step.
        self._frames = np.tile(np.eye(3), (k, 1, 1))
        self._track_free = np.ones(k, dtype=bool)
        self._orientations = tuple(
            Orientations(self._frames, self._track_free, self._axes)
        )
        self._no_orientation = (
            np.eye(3),
            np.zeros((3, m)),
            tuple(
                Orientations(
                    np.zeros((0, 3, 3)), np.zeros(0, dtype=bool), self._axes
                )
            ),
        )

    def _lookup(self, t):
        """The table row at time t, linearly interpolated (t clamped)."""
        return interpolate_row(self._grid, self._table, float(t))

    def targets(self, t):
        """Learned means and variances at model time t.

        Returns:
            dict with `relation_mean`, `relation_variance` (n, 3),
            `joint_mean`, `joint_variance` (m,) or None, `gripper` float or
            None (the mean gripper command).
        """
        row = self._lookup(t)
        n3, m = 3 * len(self.relation_names), self.num_positions
        out = {
            "relation_mean": row[:n3].reshape(-1, 3),
            "relation_variance": row[n3 : 2 * n3].reshape(-1, 3),
            "joint_mean": None,
            "joint_variance": None,
            "gripper": (
                float(row[self._gripper_column]) if self._has_gripper else None
            ),
        }
        if self.joint_constraints:
            out["joint_mean"] = row[2 * n3 : 2 * n3 + m]
            out["joint_variance"] = row[2 * n3 + m : 2 * n3 + 2 * m]
        return out

    def step(
        self,
        t_next,
        q,
        end_effector,
        jacobian,
        objects,
        obstacles=(),
        dt=None,
        attached=None,
        covariance=True,
        point_constraints=(),
        distance_constraints=None,
        rotation=None,
        angular_jacobian=None,
        object_rotations=None,
    ):
        """One incremental step towards model time t_next.

        Args:
            t_next: Model time t + 1 whose learned Gaussians are targeted.
            q: (m,) current configuration q_t.
            end_effector: (3,) x_E(t).
            jacobian: (3, m) J at q_t.
            objects: (n, 3) object positions x_i(t), in `relation_names`
                order.
            obstacles: `Obstacle`s acting on the end effector (Eq. 17-18).
            dt: Step length in seconds for the velocity limit (None: none).
            attached: (n,) bools, True for objects the robot holds. A held
                object moves with the end effector, so its relation does not
                change with q (its Jacobian is zero) and it constrains
                nothing; without this, any grasp offset would be chased
                forever.
            covariance: Compute Sigma_hat (False saves time in a loop that
                needs only the mean).
            point_constraints: Gaussians on the displacement of other robot
                points, as (jacobian (3, m), displacement (3,), variance)
                triples.
            distance_constraints: Gaussians on distances (the whole-body
                obstacle constraints, which act along the normal only), as
                (gradients (k, m), wanted distance changes (k,), variances
                (k,)); see `fusion.distance_information`.
            rotation: (3, 3) R_WE, the end effector's rotation in the
                world (needed with orientation tracks).
            angular_jacobian: (3, m) J_w, the end effector's angular
                velocity in the world per q-dot.
            object_rotations: (n, 3, 3) R_WO of the objects, in
                `relation_names` order (needed with an object's
                orientation track).

        Returns:
            (q_next (m,), covariance Sigma_hat (m, m) or None, gripper
            command or None). q_next is Eq. 15 clipped to the joint and
            velocity limits.
        """
        # The controller calls this at every update: what is the same from
        # step to step (the row's views, the empty constraints, the reach
        # at one dt) is kept, and arrays already of the compiled types
        # pass through unconverted.
        row = self._row
        interpolate_row_into(self._grid, self._table, float(t_next), row)
        m, n = self.num_positions, len(self.relation_names)
        x_E = np.array(end_effector, dtype=float)  # Drake's is read-only
        free = (
            np.ones(n, dtype=bool)
            if attached is None
            else ~np.asarray(attached, dtype=bool)
        )
        prior = self._no_prior
        if obstacles or point_constraints:
            prior = self._prior(x_E, obstacles, point_constraints)
        distances = self._no_distances
        if distance_constraints is not None:
            # C-ordered float arrays (writable ones, as the package
            # passes, share one compiled signature).
            distances = tuple(
                np.ascontiguousarray(a, dtype=float)
                for a in distance_constraints
            )
        q = np.asarray(q, dtype=float)
        jacobian = np.ascontiguousarray(jacobian, dtype=float)
        objects = np.ascontiguousarray(objects, dtype=float)
        gradients, pushes, variances = distances
        k = len(pushes)
        if (
            q.shape != (m,)
            or x_E.shape != (3,)
            or jacobian.shape != (3, m)
            or objects.shape != (n, 3)
            or free.shape != (n,)
            or gradients.shape != (k, m)
            or variances.shape != (k,)
        ):
            self._shape_error(
                q, x_E, jacobian, objects, free, gradients, variances, k
            )
        if dt is None:
            reach, cap, turn_cap = self._unlimited, np.inf, np.inf
        else:
            if self._reach[0] != dt:
                self._reach = (dt, self._velocity * dt)
            reach = self._reach[1]
            cap, turn_cap = self.max_speed * dt, self.max_turn_rate * dt
        rotation, angular_jacobian, orientations = self._orientation_inputs(
            rotation, angular_jacobian, object_rotations, free
        )
        q_next, sigma, status = incremental_step(
            self._learned,
            (q, x_E, jacobian, rotation, angular_jacobian),  # an `Arm`
            objects,
            free,
            prior,
            distances,
            orientations,
            self._settings,
            reach,
            cap,
            turn_cap,
            bool(covariance),
        )
        if status != SOLVED:
            check_status(
                status,
                "IncrementalPolicy.step: q, end_effector, "
                "jacobian, objects, the constraints or the precision "
                "of a learned variance of 0",
            )
        return (
            q_next,
            sigma if covariance else None,
            (float(row[self._gripper_column]) if self._has_gripper else None),
        )

    def _prior(self, x_E, obstacles, point_constraints):
        """The `Prior` of the paper's obstacles at the end effector (in
        task space, with the relations) and other robot points' Gaussians
        (in joint space)."""
        task_precision, task_weighted = self._no_task_gaussian
        for obstacle in obstacles:
            # Only within alpha (Eq. 17 pushes, never holds): beyond it the
            # mean asks for no motion, and its small variance would hold
            # the end effector still.
            if np.linalg.norm(x_E - obstacle.position) >= obstacle.alpha:
                continue
            displacement, variance = obstacle_constraint(x_E, obstacle)
            task_precision = task_precision + 1.0 / variance
            task_weighted = task_weighted + displacement / variance
        information, eta = self._no_joint_gaussian
        for point_jacobian, displacement, variance in point_constraints:
            L, e = task_information(
                point_jacobian,
                np.full(3, 1.0 / variance),
                displacement / variance,
                self.damping,
                self.singular_value_floor,
            )
            information = information + L
            eta = eta + e
        return tuple(Prior(task_precision, task_weighted, information, eta))

    def _orientation_inputs(self, rotation, angular_jacobian, objects, free):
        """(R_WE, J_w, `Orientations`) for the compiled step, checked (a
        few microseconds: the controller calls it at every update)."""
        if not self.orientation_names:
            return self._no_orientation
        if rotation is None or angular_jacobian is None:
            raise ImitationError(
                "IncrementalPolicy.step: the orientation tracks "
                f"{list(self.orientation_names)} need rotation and "
                "angular_jacobian (or build the policy with orientation="
                "False)"
            )
        R = np.ascontiguousarray(rotation, dtype=float)
        J_w = np.ascontiguousarray(angular_jacobian, dtype=float)
        if R.shape != (3, 3) or J_w.shape != (3, self.num_positions):
            for name, value, shape in (
                ("rotation", R, (3, 3)),
                ("angular_jacobian", J_w, (3, self.num_positions)),
            ):
                if value.shape != shape:
                    raise ImitationError(
                        f"IncrementalPolicy.step: {name} must have shape "
                        f"{shape}, got {value.shape}"
                    )
        tracks, objects_of = self._object_tracks
        if len(tracks):
            n = len(self.relation_names)
            if objects is None:
                raise ImitationError(
                    "IncrementalPolicy.step: the orientation tracks of "
                    f"objects need object_rotations ({n}, 3, 3)"
                )
            objects = np.asarray(objects, dtype=float)
            if objects.shape != (n, 3, 3):
                raise ImitationError(
                    "IncrementalPolicy.step: object_rotations must have "
                    f"shape ({n}, 3, 3), got {objects.shape}"
                )
            # In place: the world's entries never change, the objects'
            # are rewritten at every step (the step keeps no reference).
            select_frames(
                np.ascontiguousarray(objects),
                free,
                tracks,
                objects_of,
                self._frames,
                self._track_free,
            )
        return R, J_w, self._orientations

    def _shape_error(
        self, q, x_E, jacobian, objects, free, gradients, variances, k
    ):
        """Raises naming the first argument of a wrong shape (k: the
        number of distance constraints, from their pushes)."""
        m, n = self.num_positions, len(self.relation_names)
        for name, value, shape in (
            ("q", q, (m,)),
            ("end_effector", x_E, (3,)),
            ("jacobian", jacobian, (3, m)),
            ("objects", objects, (n, 3)),
            ("attached", free, (n,)),
            ("distance_constraints gradients", gradients, (k, m)),
            ("distance_constraints variances", variances, (k,)),
        ):
            if value.shape != shape:
                raise ImitationError(
                    f"IncrementalPolicy.step: {name} must "
                    f"have shape {shape}, got {value.shape}"
                )


def _continuous_quaternions(track, grid):
    """The track's mean quaternions at the grid times, signs chosen so
    that neighbours agree (q and -q are one rotation; a table interpolated
    linearly needs the nearer one)."""
    quaternions = matrix_to_quaternion(track.mean(grid)).reshape(-1, 4)
    signs = np.sign(np.einsum("ij,ij->i", quaternions[1:], quaternions[:-1]))
    signs = np.cumprod(np.concatenate([[1.0], np.where(signs == 0, 1, signs)]))
    return quaternions * signs[:, None]


def _limits(values, m, default):
    if values is None:
        return np.full(m, default)
    values = np.asarray(values, dtype=float)
    if values.shape != (m,):
        raise ImitationError(
            f"limits must have shape ({m},), got {values.shape}"
        )
    return values


@dataclasses.dataclass
class Reproduction:
    """A reproduced motion.

    Attributes:
        time: (N,) seconds, model time.
        q: (N, m) configurations.
        end_effector: (N, 3) end-effector positions.
        gripper: (N,) gripper commands (NaN if the model has none).
    """

    time: np.ndarray
    q: np.ndarray
    end_effector: np.ndarray
    gripper: np.ndarray


def reproduce(
    model: TaskModel,
    kinematics: Kinematics,
    q0: ArrayLike,
    objects: Mapping[str, ArrayLike]
    | Callable[[float], Mapping[str, ArrayLike]],
    *,
    obstacles: Sequence[Obstacle] = (),
    joint_constraints: bool = True,
    damping: float = 0.1,
    rate: float = 100.0,
    duration: float | None = None,
    rest_variance: float = 1.0,
    orientation: bool = True,
    object_rotations: Mapping[str, ArrayLike] | None = None,
) -> "Reproduction":
    """Reproduces a learned task on a kinematic imitator (Sec. V-A).

    Args:
        model: A `TaskModel`.
        kinematics: `PointKinematics`, `PlantKinematics` or anything with
            `num_positions`, `position(q)`, `jacobian(q)` (and optionally
            `position_lower_limits`, `position_upper_limits`,
            `velocity_limits`, and `rotation(q)` (3, 3) and
            `angular_jacobian(q)` (3, m) for the orientation tracks).
        q0: (m,) initial configuration.
        objects: mapping name -> (3,) position, or a callable of time that
            returns such a mapping (objects that move).
        obstacles: `Obstacle`s acting on the end effector (Eq. 17-18).
        joint_constraints: Use the learned joint relation.
        damping: lambda.
        rate: Steps per second.
        duration: Seconds to run; the model's duration by default.
        rest_variance: see `IncrementalPolicy`.
        orientation: Follow the model's orientation tracks, where it has
            any and `kinematics` has `rotation` and `angular_jacobian`.
        object_rotations: mapping name -> (3, 3) R_WO of the objects whose
            frames the orientation tracks are relative to; an object not
            named is taken as aligned with the world.

    Returns:
        A `Reproduction`.
    """
    if not rate > 0:
        raise ImitationError(f"rate must be > 0, got {rate!r}")
    policy = IncrementalPolicy(
        model,
        kinematics.num_positions,
        damping=damping,
        joint_constraints=joint_constraints,
        rest_variance=rest_variance,
        position_lower_limits=getattr(
            kinematics, "position_lower_limits", None
        ),
        position_upper_limits=getattr(
            kinematics, "position_upper_limits", None
        ),
        velocity_limits=getattr(kinematics, "velocity_limits", None),
        orientation=orientation
        and hasattr(kinematics, "rotation")
        and hasattr(kinematics, "angular_jacobian"),
    )
    rotations = _object_rotations(object_rotations, policy.relation_names)
    object_at = objects if callable(objects) else (lambda t: objects)
    duration = model.duration if duration is None else float(duration)
    dt = 1.0 / rate
    times = np.arange(int(np.ceil(duration * rate)) + 1) * dt
    q = np.array(q0, dtype=float)
    if q.shape != (kinematics.num_positions,):
        raise ImitationError(
            f"q0 must have shape ({kinematics.num_positions},), got {q.shape}"
        )
    qs, ees, grips = [], [], []
    for t in times:
        x_E = kinematics.position(q)
        positions = _object_array(object_at(t), policy.relation_names, t)
        qs.append(q)
        ees.append(x_E)
        grip = policy.targets(t)["gripper"]
        grips.append(np.nan if grip is None else grip)
        turning = {}
        if policy.orientation_names:
            turning = {
                "rotation": kinematics.rotation(q),
                "angular_jacobian": kinematics.angular_jacobian(q),
                "object_rotations": rotations,
            }
        q, _, _ = policy.step(
            t + dt,
            q,
            x_E,
            kinematics.jacobian(q),
            positions,
            obstacles,
            dt=dt,
            **turning,
        )
    return Reproduction(
        time=times,
        q=np.array(qs),
        end_effector=np.array(ees),
        gripper=np.array(grips),
    )


def _object_rotations(rotations, names):
    """(n, 3, 3) R_WO in `names` order; identity for an object not given."""
    rotations = {} if rotations is None else rotations
    if not isinstance(rotations, Mapping):
        raise ImitationError(
            "object_rotations must be a mapping name -> (3, 3) rotation"
        )
    unknown = set(rotations) - set(names)
    if unknown:
        raise ImitationError(
            f"object_rotations names {sorted(unknown)}, which are not the "
            f"task model's objects {list(names)}"
        )
    out = np.tile(np.eye(3), (len(names), 1, 1))
    for i, name in enumerate(names):
        if name in rotations:
            R = np.asarray(rotations[name], dtype=float)
            if R.shape != (3, 3) or not np.allclose(
                R @ R.T, np.eye(3), atol=1e-6
            ):
                raise ImitationError(
                    f"object_rotations[{name!r}] must be a (3, 3) rotation "
                    f"matrix, got {R.tolist()}"
                )
            out[i] = R
    return out


def _object_array(objects, names, t):
    if not isinstance(objects, Mapping):
        raise ImitationError(
            f"objects at t={t:.3f} must be a mapping name -> position"
        )
    missing = [n for n in names if n not in objects]
    if missing:
        raise ImitationError(
            f"objects at t={t:.3f} lack {missing}; the task model relates "
            f"the end effector to {list(names)}"
        )
    if not names:
        return np.zeros((0, 3))
    out = np.array([np.asarray(objects[n], dtype=float) for n in names])
    if out.shape != (len(names), 3) or not np.all(np.isfinite(out)):
        raise ImitationError(f"objects at t={t:.3f} must be finite 3-vectors")
    return out


__all__ = ["IncrementalPolicy", "Reproduction", "reproduce"]
