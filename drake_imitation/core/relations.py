"""Learning time-indexed Gaussian relations from aligned demonstrations
(Sec. IV-C, Eq. 7-9).

A relation r_i is the displacement l = x_i - x_E from the end effector to
object i; the joint relation r~ is the joint-angle vector itself, and the
gripper command is learned the same way. Each is a Gaussian with diagonal
covariance whose mean and variance vary with time; both are estimated with a
Parzen window (squared-exponential kernel of bandwidth h) over the samples of
all demonstrations and stored on a regular time grid (`GaussianTrack`).

Orientation tracks (`RotationTrack`) hold the end effector's rotation in the
world ("world") or relative to an object's frame (R_OE = R_WO^T R_WE): a
mean rotation and a per-axis variance in the tangent space at the mean
(left perturbation, R = exp(delta) R_mean, delta in the axes of the
reference frame; see `rotations`).

Model time 0 is the first sample of the reference demonstration (the one the
others were aligned to); the model covers [0, duration].
"""

import bisect
import dataclasses
import math
import os
import types
from collections.abc import Mapping

import numpy as np
from numpy.typing import ArrayLike

from drake_imitation.core.demonstration import (
    QUATERNION_NORM_TOLERANCE,
    WORLD,
)
from drake_imitation.core.io.npz_files import read_versioned_npz, write_npz
from drake_imitation.core.parzen import (
    check_finite,
    check_increasing,
    check_positive,
    float_array,
)
from drake_imitation.core.rotations import (
    canonical_quaternions,
    log_map,
    matrix_to_quaternion,
    quaternion_to_matrix,
)
from drake_imitation.errors import (
    ImitationError,
    ModelFileError,
)

#: Version of the task model `.npz` layout written by `TaskModel.save`
#: (2: orientation tracks).
FORMAT_VERSION = 2
#: The versions `TaskModel.load` reads (1: no orientation tracks).
READABLE_VERSIONS = (1, 2)
#: How far from orthonormal (max |R^T R - I|) a mean rotation may be.
ROTATION_TOLERANCE = 1e-6
#: The `kind` tag of a task model file.
KIND = "drake_imitation.TaskModel"
#: The most times a learned track may have.
MAX_GRID_POINTS = 100_000

_ORIENTATION_PREFIX = "orientation/"
_ROTATION_FIELDS = ("times", "quaternions", "variances")


def _read_only(array):
    array.flags.writeable = False
    return array


def _interpolate(times, time_list, values, slopes, t):
    """Piecewise-linear interpolation, held constant outside the grid.

    Args:
        times: Grid times, shape (K,), seconds.
        time_list: `times` as a list (for `bisect` on scalar `t`).
        values: Shape (K, d).
        slopes: Shape (K - 1, d), per second.
        t: A time, seconds, or an array of times, shape (N,).

    Returns:
        Shape (d,) for a scalar `t`, (N, d) for an array.
    """
    if isinstance(t, (float, int)) or np.ndim(t) == 0:
        t = float(t)
        if t != t:
            raise ImitationError("t is NaN")
        k = bisect.bisect_right(time_list, t) - 1
        if k < 0:
            return values[0].copy()
        if k >= len(time_list) - 1:
            return values[-1].copy()
        return values[k] + (t - time_list[k]) * slopes[k]
    t = _check_times(t)
    count = times.shape[0]
    if count == 1:
        return np.repeat(values, t.shape[0], axis=0)
    k = np.searchsorted(times, t, side="right") - 1
    inner = np.clip(k, 0, count - 2)
    result = values[inner] + (t - times[inner])[:, None] * (slopes[inner])
    result[k < 0] = values[0]
    result[k >= count - 1] = values[-1]
    return result


def _check_times(t):
    """Validates an array of query times, shape (N,), none NaN."""
    t = float_array(t, "t")
    if t.ndim != 1:
        raise ImitationError(
            f"t must be a scalar or have shape (N,), got {t.shape}"
        )
    if np.isnan(t).any():
        raise ImitationError(f"t[{int(np.flatnonzero(np.isnan(t))[0])}] is NaN")
    return t


class GaussianTrack:
    """A time-indexed Gaussian with diagonal covariance, on a time grid.

    Between grid times the mean and variance are interpolated linearly;
    before the first and after the last grid time they are held constant.

    Args:
        times: Grid times, shape (K,), seconds, strictly increasing, K >= 1.
        means: Means at the grid times, shape (K, d) (or (K,) for d = 1),
            in the tracked quantity's unit (metres, radians, ...).
        variances: Variances, shape (K, d) (or (K,)), unit squared, >= 0.

    Raises:
        ImitationError: Shapes disagree, a value is not finite, times do not
            increase, or a variance is negative.
    """

    def __init__(self, times, means, variances):
        times = float_array(times, "times")
        means = float_array(means, "means")
        variances = float_array(variances, "variances")
        if times.ndim != 1 or times.shape[0] < 1:
            raise ImitationError(
                f"times must have shape (K,), K >= 1, got {times.shape}"
            )
        if means.ndim == 1:
            means = means[:, None]
        if variances.ndim == 1:
            variances = variances[:, None]
        count = times.shape[0]
        if means.ndim != 2 or means.shape[0] != count or means.shape[1] < 1:
            raise ImitationError(
                f"means must have shape (K, d) with K = {count}, got "
                f"{means.shape}"
            )
        if variances.shape != means.shape:
            raise ImitationError(
                f"variances must have the shape of means {means.shape}, got "
                f"{variances.shape}"
            )
        check_finite(times, "times")
        check_finite(means, "means")
        check_finite(variances, "variances")
        check_increasing(times, "times")
        if (variances < 0).any():
            k, j = np.argwhere(variances < 0)[0]
            raise ImitationError(
                f"variances[{k}, {j}] = {variances[k, j]} is negative"
            )
        self._times = _read_only(times)
        self._means = _read_only(means)
        self._variances = _read_only(variances)
        # Scalar evaluation (a 1 kHz control loop) uses bisect on a list
        # and precomputed slopes: about 1 us per call.
        self._time_list = times.tolist()
        if count > 1:
            step = np.diff(times)[:, None]
            self._mean_slopes = np.diff(means, axis=0) / step
            self._variance_slopes = np.diff(variances, axis=0) / step
        else:
            self._mean_slopes = self._variance_slopes = np.zeros((0, 1))

    @property
    def times(self):
        """Grid times, shape (K,), seconds (read-only)."""
        return self._times

    @property
    def means(self):
        """Means at the grid times, shape (K, d) (read-only)."""
        return self._means

    @property
    def variances(self):
        """Variances at the grid times, shape (K, d) (read-only)."""
        return self._variances

    @property
    def dim(self):
        """The dimension d."""
        return self._means.shape[1]

    def __repr__(self):
        return (
            f"GaussianTrack(dim={self.dim}, num_times={len(self._times)}, "
            f"times=[{self._times[0]}, {self._times[-1]}] s)"
        )

    def _evaluate(self, values, slopes, t):
        return _interpolate(self._times, self._time_list, values, slopes, t)

    def mean(self, t: float | ArrayLike) -> np.ndarray:
        """The mean at time `t`, clamped to [times[0], times[-1]].

        Args:
            t: A time in seconds, or an array of times, shape (N,).

        Returns:
            Shape (d,) for a scalar `t`, (N, d) for an array.
        """
        return self._evaluate(self._means, self._mean_slopes, t)

    def variance(self, t: float | ArrayLike) -> np.ndarray:
        """The variance at time `t`, clamped to [times[0], times[-1]].

        Args:
            t: A time in seconds, or an array of times, shape (N,).

        Returns:
            Shape (d,) for a scalar `t`, (N, d) for an array.
        """
        return self._evaluate(self._variances, self._variance_slopes, t)


def _check_rotations(means, count):
    """Validated unit quaternions (K, 4), w >= 0, of rotations given as
    matrices (K, 3, 3) or quaternions (K, 4)."""
    if means.shape == (count, 4):
        norms = np.linalg.norm(means, axis=1)
        bad = np.abs(norms - 1.0) > QUATERNION_NORM_TOLERANCE
        if bad.any():
            k = int(np.flatnonzero(bad)[0])
            raise ImitationError(
                f"quaternions[{k}] has norm {norms[k]:.6g}; a unit "
                f"quaternion (w, x, y, z) needs norm 1 (within "
                f"{QUATERNION_NORM_TOLERANCE})"
            )
        return canonical_quaternions(means)
    if means.shape != (count, 3, 3):
        raise ImitationError(
            f"means must have shape (K, 3, 3) (rotation matrices) or (K, 4) "
            f"(quaternions w, x, y, z) with K = {count}, got {means.shape}"
        )
    error = np.abs(np.swapaxes(means, 1, 2) @ means - np.eye(3)).max(
        axis=(1, 2)
    )
    bad = (error > ROTATION_TOLERANCE) | (np.linalg.det(means) <= 0)
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        raise ImitationError(
            f"means[{k}] is not a rotation matrix (max |R^T R - I| = "
            f"{error[k]:.3g}, det = {np.linalg.det(means[k]):.6g})"
        )
    return matrix_to_quaternion(means)


class RotationTrack:
    """A time-indexed rotation with a per-axis variance, on a time grid.

    Between grid times the mean follows the geodesic (slerp) from one grid
    rotation to the next and the variance is interpolated linearly; before
    the first and after the last grid time both are held constant.

    The variance is per axis of the reference frame in the tangent space at
    the mean (left perturbation: R = exp(delta) R_mean, see `rotations`).

    Args:
        times: Grid times, shape (K,), seconds, strictly increasing, K >= 1.
        means: Mean rotations at the grid times: rotation matrices, shape
            (K, 3, 3) (orthonormal within `ROTATION_TOLERANCE`, det +1), or
            unit quaternions (w, x, y, z), shape (K, 4) (norm within
            `QUATERNION_NORM_TOLERANCE` of 1).
        variances: Variances, shape (K, 3), rad^2, >= 0.

    Raises:
        ImitationError: Shapes disagree, a value is not finite, times do not
            increase, a mean is not a rotation, or a variance is negative;
            the message names the field and index.
    """

    def __init__(self, times, means, variances):
        times = float_array(times, "times")
        means = float_array(means, "means")
        variances = float_array(variances, "variances")
        if times.ndim != 1 or times.shape[0] < 1:
            raise ImitationError(
                f"times must have shape (K,), K >= 1, got {times.shape}"
            )
        count = times.shape[0]
        if variances.shape != (count, 3):
            raise ImitationError(
                f"variances must have shape (K, 3) with K = {count}, got "
                f"{variances.shape}"
            )
        check_finite(times, "times")
        check_finite(means, "quaternions" if means.ndim == 2 else "means")
        check_finite(variances, "variances")
        check_increasing(times, "times")
        quaternions = _check_rotations(means, count)
        if (variances < 0).any():
            k, j = np.argwhere(variances < 0)[0]
            raise ImitationError(
                f"variances[{k}, {j}] = {variances[k, j]} is negative"
            )
        rotations = quaternion_to_matrix(quaternions)
        self._times = _read_only(times)
        self._quaternions = _read_only(quaternions)
        self._means = _read_only(rotations)
        self._variances = _read_only(variances)
        self._time_list = times.tolist()
        # On interval k the mean is exp(s theta_k [u_k]x) R_k, s in [0, 1]
        # the fraction of the interval: by Rodrigues' formula
        # R_k + sin(s theta_k) A_k + (1 - cos(s theta_k)) B_k with
        # A_k = [u_k]x R_k and B_k = [u_k]x^2 R_k, precomputed here.
        if count > 1:
            steps = log_map(rotations[1:] @ np.swapaxes(rotations[:-1], 1, 2))
            angles = np.linalg.norm(steps, axis=1)
            axes = steps / np.where(angles > 0, angles, 1.0)[:, None]
            skew = np.zeros((count - 1, 3, 3))
            skew[:, 0, 1], skew[:, 0, 2] = -axes[:, 2], axes[:, 1]
            skew[:, 1, 0], skew[:, 1, 2] = axes[:, 2], -axes[:, 0]
            skew[:, 2, 0], skew[:, 2, 1] = -axes[:, 1], axes[:, 0]
            self._first = skew @ rotations[:-1]
            self._second = skew @ self._first
            self._angles = angles
            self._angle_list = angles.tolist()
            self._rates = (angles / np.diff(times)).tolist()
            step = np.diff(times)[:, None]
            self._variance_slopes = np.diff(variances, axis=0) / step
        else:
            self._first = self._second = np.zeros((0, 3, 3))
            self._angles = np.zeros(0)
            self._angle_list = self._rates = []
            self._variance_slopes = np.zeros((0, 3))

    @property
    def times(self):
        """Grid times, shape (K,), seconds (read-only)."""
        return self._times

    @property
    def quaternions(self):
        """Mean rotations at the grid times, unit quaternions (w, x, y, z)
        with w >= 0, shape (K, 4) (read-only)."""
        return self._quaternions

    @property
    def means(self):
        """Mean rotations at the grid times, shape (K, 3, 3) (read-only)."""
        return self._means

    @property
    def variances(self):
        """Variances at the grid times, shape (K, 3), rad^2 (read-only)."""
        return self._variances

    def __repr__(self):
        return (
            f"RotationTrack(num_times={len(self._times)}, "
            f"times=[{self._times[0]}, {self._times[-1]}] s)"
        )

    def mean(self, t: float | ArrayLike) -> np.ndarray:
        """The mean rotation at time `t`, clamped to [times[0], times[-1]].

        Args:
            t: A time in seconds, or an array of times, shape (N,).

        Returns:
            A rotation matrix, shape (3, 3) for a scalar `t`, (N, 3, 3) for
            an array.
        """
        times = self._time_list
        if isinstance(t, (float, int)) or np.ndim(t) == 0:
            t = float(t)
            if t != t:
                raise ImitationError("t is NaN")
            k = bisect.bisect_right(times, t) - 1
            if k < 0:
                return self._means[0].copy()
            if k >= len(times) - 1:
                return self._means[-1].copy()
            angle = (t - times[k]) * self._rates[k]
            return (
                self._means[k]
                + math.sin(angle) * self._first[k]
                + (1.0 - math.cos(angle)) * self._second[k]
            )
        t = _check_times(t)
        count = self._times.shape[0]
        if count == 1:
            return np.repeat(self._means, t.shape[0], axis=0)
        k = np.clip(np.searchsorted(self._times, t, side="right") - 1, 0, None)
        k = np.minimum(k, count - 2)
        fraction = (t - self._times[k]) / (self._times[k + 1] - self._times[k])
        angle = np.clip(fraction, 0.0, 1.0) * self._angles[k]
        return (
            self._means[k]
            + np.sin(angle)[:, None, None] * self._first[k]
            + (1.0 - np.cos(angle))[:, None, None] * self._second[k]
        )

    def variance(self, t: float | ArrayLike) -> np.ndarray:
        """The per-axis variance at time `t`, rad^2, clamped to
        [times[0], times[-1]].

        Args:
            t: A time in seconds, or an array of times, shape (N,).

        Returns:
            Shape (3,) for a scalar `t`, (N, 3) for an array.
        """
        return _interpolate(
            self._times,
            self._time_list,
            self._variances,
            self._variance_slopes,
            t,
        )


@dataclasses.dataclass(frozen=True, eq=False)
class TaskModel:
    """A learned task description: the relations of the DBN (Sec. III).

    Attributes:
        duration: Length of the task in model time, seconds (model time 0 is
            the reference demonstration's first sample).
        relations: Mapping object name -> `GaussianTrack` of dim 3 of the
            relation l = x_i - x_E (object minus end effector), metres and
            square metres. Stored read-only.
        joints: `GaussianTrack` of the joint angles (the paper's r~),
            radians, or None.
        gripper: `GaussianTrack` of dim 1 of the gripper command in [0, 1],
            or None.
        bandwidth: The Parzen window size h it was learned with, seconds.
        num_demonstrations: How many demonstrations it was learned from.
        orientations: Mapping frame name -> `RotationTrack` of the end
            effector's rotation relative to that frame: "world" for R_WE,
            an object name (one of `relations`) for R_OE = R_WO^T R_WE.
            Empty (the default) without orientations. Stored read-only.
        estimator: The name of the estimator it was learned with
            (`learning.ESTIMATORS`), or None where that is not recorded.
    """

    duration: float
    relations: Mapping
    joints: GaussianTrack | None = None
    gripper: GaussianTrack | None = None
    bandwidth: float = 0.2
    num_demonstrations: int = 1
    orientations: Mapping = dataclasses.field(default_factory=dict)
    estimator: str | None = None

    def __post_init__(self):
        duration = check_positive(self.duration, "duration", " s")
        bandwidth = check_positive(self.bandwidth, "bandwidth", " s")
        if not isinstance(self.relations, Mapping):
            raise ImitationError(
                "relations must be a mapping name -> GaussianTrack, got "
                f"{type(self.relations).__name__}"
            )
        relations = {}
        for name, track in self.relations.items():
            if not isinstance(name, str) or not name:
                raise ImitationError(
                    f"relations has an invalid name {name!r} (names must be "
                    "non-empty strings)"
                )
            if not isinstance(track, GaussianTrack) or track.dim != 3:
                raise ImitationError(
                    f"relations[{name!r}] must be a GaussianTrack of dim 3, "
                    f"got {track!r}"
                )
            relations[name] = track
        if self.joints is not None and not isinstance(
            self.joints, GaussianTrack
        ):
            raise ImitationError(
                f"joints must be a GaussianTrack or None, got {self.joints!r}"
            )
        if self.gripper is not None and (
            not isinstance(self.gripper, GaussianTrack) or self.gripper.dim != 1
        ):
            raise ImitationError(
                "gripper must be a GaussianTrack of dim 1 or None, got "
                f"{self.gripper!r}"
            )
        count = self.num_demonstrations
        if (
            isinstance(count, bool)
            or not isinstance(count, (int, np.integer))
            or count < 1
        ):
            raise ImitationError(
                f"num_demonstrations must be an int >= 1, got {count!r}"
            )
        if self.estimator is not None and not (
            isinstance(self.estimator, str) and self.estimator
        ):
            raise ImitationError(
                f"estimator must be a non-empty name or None, got "
                f"{self.estimator!r}"
            )
        object.__setattr__(self, "duration", duration)
        object.__setattr__(self, "bandwidth", bandwidth)
        object.__setattr__(self, "num_demonstrations", int(count))
        object.__setattr__(self, "relations", types.MappingProxyType(relations))
        object.__setattr__(
            self,
            "orientations",
            types.MappingProxyType(self._checked_orientations(relations)),
        )

    def _checked_orientations(self, relations):
        if not isinstance(self.orientations, Mapping):
            raise ImitationError(
                "orientations must be a mapping name -> RotationTrack, got "
                f"{type(self.orientations).__name__}"
            )
        orientations = {}
        for name, track in self.orientations.items():
            if name != WORLD and name not in relations:
                raise ImitationError(
                    f"orientations has the name {name!r}, which is neither "
                    f"{WORLD!r} nor an object of relations "
                    f"{sorted(relations)}"
                )
            if not isinstance(track, RotationTrack):
                raise ImitationError(
                    f"orientations[{name!r}] must be a RotationTrack, got "
                    f"{track!r}"
                )
            orientations[name] = track
        return orientations

    def __reduce__(self):
        # Pickled as its fields (the read-only mappings as dicts), checked
        # again on loading: for another process (a sweep worker, the
        # figure process), not a file format (`save` is).
        return (
            TaskModel,
            (
                self.duration,
                dict(self.relations),
                self.joints,
                self.gripper,
                self.bandwidth,
                self.num_demonstrations,
                dict(self.orientations),
                self.estimator,
            ),
        )

    @property
    def relation_names(self):
        """The object names of the relations, in learning order."""
        return tuple(self.relations)

    def save(self, path: str | os.PathLike) -> None:
        """Writes the model to a versioned `.npz` file, atomically.

        The archive holds `kind` ("drake_imitation.TaskModel"),
        `format_version` (2), `duration`, `bandwidth`, `num_demonstrations`,
        `estimator` (a string, where known), and `<track>/times`,
        `<track>/means`, `<track>/variances` for every track:
        `relation/<name>`, `joints`, `gripper`; and
        `orientation/<name>/times`, `orientation/<name>/quaternions` (K, 4)
        (w, x, y, z), `orientation/<name>/variances` (K, 3) for every
        orientation track.

        Args:
            path: The file to write (conventionally ending in `.npz`).
        """
        arrays = {
            "duration": np.array(self.duration),
            "bandwidth": np.array(self.bandwidth),
            "num_demonstrations": np.array(
                self.num_demonstrations, dtype=np.int64
            ),
        }
        if self.estimator is not None:
            arrays["estimator"] = np.array(self.estimator)
        tracks = {f"relation/{n}": t for n, t in self.relations.items()}
        tracks["joints"] = self.joints
        tracks["gripper"] = self.gripper
        for prefix, track in tracks.items():
            if track is not None:
                arrays[f"{prefix}/times"] = track.times
                arrays[f"{prefix}/means"] = track.means
                arrays[f"{prefix}/variances"] = track.variances
        for name, track in self.orientations.items():
            arrays[f"{_ORIENTATION_PREFIX}{name}/times"] = track.times
            arrays[f"{_ORIENTATION_PREFIX}{name}/quaternions"] = (
                track.quaternions
            )
            arrays[f"{_ORIENTATION_PREFIX}{name}/variances"] = track.variances
        write_npz(path, KIND, FORMAT_VERSION, arrays)

    @classmethod
    def load(cls, path: str | os.PathLike) -> "TaskModel":
        """Reads a model written by `save` (format version 2, or 1: a model
        without orientation tracks).

        Args:
            path: The `.npz` file.

        Returns:
            The `TaskModel`.

        Raises:
            ModelFileError: The file is missing, corrupt or truncated, of
                another kind or format version, lacks a key, has an
                unexpected one, or holds invalid values; the message names
                the file and the problem.
        """
        version, arrays = read_versioned_npz(path, KIND, READABLE_VERSIONS)
        scalars = {}
        for key in ("duration", "bandwidth", "num_demonstrations"):
            if key not in arrays:
                raise ModelFileError(f"{path}: missing key {key!r}")
            value = arrays.pop(key)
            if value.shape != () or value.dtype.kind not in "iuf":
                raise ModelFileError(f"{path}: {key!r} is not a number")
            scalars[key] = value.item()
        if not float(scalars["num_demonstrations"]).is_integer():
            raise ModelFileError(f"{path}: 'num_demonstrations' is not an int")
        estimator = arrays.pop("estimator", None)
        if estimator is not None:
            if estimator.shape != () or estimator.dtype.kind != "U":
                raise ModelFileError(f"{path}: 'estimator' is not a name")
            estimator = str(estimator)
        fields = {}
        rotation_fields = {}
        for key in arrays:
            prefix, _, field = key.rpartition("/")
            if version >= 2 and prefix.startswith(_ORIENTATION_PREFIX):
                if field not in _ROTATION_FIELDS:
                    raise ModelFileError(f"{path}: unexpected key {key!r}")
                rotation_fields.setdefault(prefix, {})[field] = arrays[key]
                continue
            if (
                not prefix
                or field not in ("times", "means", "variances")
                or (
                    prefix not in ("joints", "gripper")
                    and not prefix.startswith("relation/")
                )
            ):
                raise ModelFileError(f"{path}: unexpected key {key!r}")
            fields.setdefault(prefix, {})[field] = arrays[key]
        tracks = {
            prefix: _load_track(
                path, prefix, parts, ("times", "means", "variances")
            )
            for prefix, parts in fields.items()
        }
        orientations = {
            prefix[len(_ORIENTATION_PREFIX) :]: _load_track(
                path, prefix, parts, _ROTATION_FIELDS
            )
            for prefix, parts in rotation_fields.items()
        }
        relations = {
            prefix[len("relation/") :]: track
            for prefix, track in tracks.items()
            if prefix.startswith("relation/")
        }
        try:
            return cls(
                duration=scalars["duration"],
                relations=relations,
                joints=tracks.get("joints"),
                gripper=tracks.get("gripper"),
                bandwidth=scalars["bandwidth"],
                num_demonstrations=int(scalars["num_demonstrations"]),
                orientations=orientations,
                estimator=estimator,
            )
        except ImitationError as e:
            raise ModelFileError(f"{path}: {e}") from None


def _load_track(path, prefix, parts, names):
    """A `GaussianTrack` (names times, means, variances) or `RotationTrack`
    (times, quaternions, variances) from the arrays of one file prefix."""
    for field in names:
        if field not in parts:
            raise ModelFileError(f"{path}: missing key '{prefix}/{field}'")
    if np.size(parts["times"]) > MAX_GRID_POINTS:
        raise ModelFileError(
            f"{path}: {prefix}: {np.size(parts['times'])} times; a "
            f"learned track has at most {MAX_GRID_POINTS}"
        )
    kind = RotationTrack if "quaternions" in names else GaussianTrack
    try:
        return kind(*(parts[field] for field in names))
    except ImitationError as e:
        raise ModelFileError(f"{path}: {prefix}: {e}") from None
