"""Learning time-indexed Gaussian relations from aligned demonstrations
(Sec. IV-C, Eq. 7-9).

A relation r_i is the displacement l = x_i - x_E from the end effector to
object i; the joint relation r~ is the joint-angle vector itself, and the
gripper command is learned the same way. Each is a Gaussian with diagonal
covariance whose mean and variance vary with time; both are estimated with a
Parzen window (squared-exponential kernel of bandwidth h) over the samples of
all demonstrations and stored on a regular time grid (`GaussianTrack`).

Model time 0 is the first sample of the reference demonstration (the one the
others were aligned to); the model covers [0, duration].
"""

import bisect
import dataclasses
import os
import types
from collections.abc import Mapping

import numpy as np
from numpy.typing import ArrayLike

from drake_imitation.core.io.npz_files import read_npz, write_npz
from drake_imitation.core.parzen import (
    check_finite,
    check_increasing,
    check_positive,
    float_array,
)
from drake_imitation.errors import (
    ImitationError,
    ModelFileError,
)

#: Version of the task model `.npz` layout written by `TaskModel.save`.
FORMAT_VERSION = 1
#: The `kind` tag of a task model file.
KIND = "drake_imitation.TaskModel"
#: The most times a learned track may have.
MAX_GRID_POINTS = 100_000


def _read_only(array):
    array.flags.writeable = False
    return array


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
        if isinstance(t, (float, int)) or np.ndim(t) == 0:
            t = float(t)
            if t != t:
                raise ImitationError("t is NaN")
            k = bisect.bisect_right(self._time_list, t) - 1
            if k < 0:
                return values[0].copy()
            if k >= len(self._time_list) - 1:
                return values[-1].copy()
            return values[k] + (t - self._time_list[k]) * slopes[k]
        t = float_array(t, "t")
        if t.ndim != 1:
            raise ImitationError(
                f"t must be a scalar or have shape (N,), got {t.shape}"
            )
        if np.isnan(t).any():
            raise ImitationError(
                f"t[{int(np.flatnonzero(np.isnan(t))[0])}] is NaN"
            )
        count = self._times.shape[0]
        if count == 1:
            return np.repeat(values, t.shape[0], axis=0)
        k = np.searchsorted(self._times, t, side="right") - 1
        inner = np.clip(k, 0, count - 2)
        result = (
            values[inner] + (t - self._times[inner])[:, None] * (slopes[inner])
        )
        result[k < 0] = values[0]
        result[k >= count - 1] = values[-1]
        return result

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
    """

    duration: float
    relations: Mapping
    joints: GaussianTrack | None = None
    gripper: GaussianTrack | None = None
    bandwidth: float = 0.2
    num_demonstrations: int = 1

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
        object.__setattr__(self, "duration", duration)
        object.__setattr__(self, "bandwidth", bandwidth)
        object.__setattr__(self, "num_demonstrations", int(count))
        object.__setattr__(self, "relations", types.MappingProxyType(relations))

    @property
    def relation_names(self):
        """The object names of the relations, in learning order."""
        return tuple(self.relations)

    def save(self, path: str | os.PathLike) -> None:
        """Writes the model to a versioned `.npz` file, atomically.

        The archive holds `kind` ("drake_imitation.TaskModel"),
        `format_version` (1), `duration`, `bandwidth`, `num_demonstrations`,
        and `<track>/times`, `<track>/means`, `<track>/variances` for every
        track: `relation/<name>`, `joints`, `gripper`.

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
        tracks = {f"relation/{n}": t for n, t in self.relations.items()}
        tracks["joints"] = self.joints
        tracks["gripper"] = self.gripper
        for prefix, track in tracks.items():
            if track is not None:
                arrays[f"{prefix}/times"] = track.times
                arrays[f"{prefix}/means"] = track.means
                arrays[f"{prefix}/variances"] = track.variances
        write_npz(path, KIND, FORMAT_VERSION, arrays)

    @classmethod
    def load(cls, path: str | os.PathLike) -> "TaskModel":
        """Reads a model written by `save`.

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
        arrays = read_npz(path, KIND, FORMAT_VERSION)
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
        fields = {}
        for key in arrays:
            prefix, _, field = key.rpartition("/")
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
        tracks = {}
        for prefix, parts in fields.items():
            for field in ("times", "means", "variances"):
                if field not in parts:
                    raise ModelFileError(
                        f"{path}: missing key '{prefix}/{field}'"
                    )
            if np.size(parts["times"]) > MAX_GRID_POINTS:
                raise ModelFileError(
                    f"{path}: {prefix}: {np.size(parts['times'])} times; a "
                    f"learned track has at most {MAX_GRID_POINTS}"
                )
            try:
                tracks[prefix] = GaussianTrack(
                    parts["times"], parts["means"], parts["variances"]
                )
            except ImitationError as e:
                raise ModelFileError(f"{path}: {prefix}: {e}") from None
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
            )
        except ImitationError as e:
            raise ModelFileError(f"{path}: {e}") from None
