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
import itertools
import math
import types
from collections.abc import Mapping

import numpy as np

from drake_imitation.core import alignment
from drake_imitation.core.demonstration import (
    as_float_array,
    check_compatible,
)
from drake_imitation.core.io.npz_files import read_npz, write_npz
from drake_imitation.errors import (
    DemonstrationError,
    ImitationError,
    ModelFileError,
)

#: Version of the task model `.npz` layout written by `TaskModel.save`.
FORMAT_VERSION = 1
#: The `kind` tag of a task model file.
KIND = "drake_imitation.TaskModel"

# Kernel terms whose weight, relative to the largest weight of the same
# query, is below exp(-CUTOFF**2 / 2) = exp(-50) ~ 2e-22 are skipped: far
# below double precision, so the sums equal Eq. 7-9 to rounding.
_KERNEL_CUTOFF = 10.0
# Queries per block of the kernel matrix (bounds memory for long series).
_QUERY_BLOCK = 512


def _float_array(value, name):
    return as_float_array(value, name, error=ImitationError)


def _check_finite(array, name):
    bad = ~np.isfinite(array)
    if bad.any():
        index = tuple(int(i) for i in np.argwhere(bad)[0])
        where = ", ".join(str(i) for i in index)
        raise ImitationError(f"{name}[{where}] is {array[index]}")


def _check_increasing(times, name):
    steps = np.diff(times)
    if (steps <= 0).any():
        k = int(np.flatnonzero(steps <= 0)[0]) + 1
        raise ImitationError(
            f"{name}[{k}] = {times[k]} s is not greater than "
            f"{name}[{k - 1}] = {times[k - 1]} s"
        )


def _check_positive(value, name, unit=""):
    try:
        value = float(value)
    except (TypeError, ValueError):
        raise ImitationError(
            f"{name} must be a number, got {value!r}"
        ) from None
    if not (math.isfinite(value) and value > 0.0):
        raise ImitationError(f"{name} must be > 0{unit}, got {value}")
    return value


def _kernel_sums(sample_times, values, query_times, bandwidth):
    """Parzen numerator and denominator at every query time.

    With w(t', t) = K((t' - t) / h) (Eq. 8) scaled per query by a constant
    (the weight of its nearest sample, which cancels in every ratio), returns
    sum_t w(t', t) values[t] and sum_t w(t', t).

    Args:
        sample_times: Shape (T,), seconds, strictly increasing.
        values: Shape (T, c).
        query_times: Shape (K,), seconds, any order.
        bandwidth: h, seconds, > 0.

    Returns:
        (numerator (K, c), denominator (K,)); the denominator is >= 1.
    """
    order = np.argsort(query_times, kind="stable")
    queries = query_times[order]
    num_samples = sample_times.shape[0]
    # Distance from each query to its nearest sample.
    pos = np.searchsorted(sample_times, queries)
    left = sample_times[np.clip(pos - 1, 0, num_samples - 1)]
    right = sample_times[np.clip(pos, 0, num_samples - 1)]
    nearest = np.minimum(np.abs(queries - left), np.abs(queries - right))
    reach = _KERNEL_CUTOFF * bandwidth
    numerator = np.empty((queries.shape[0], values.shape[1]))
    denominator = np.empty(queries.shape[0])
    for start in range(0, queries.shape[0], _QUERY_BLOCK):
        block = slice(start, start + _QUERY_BLOCK)
        q, near = queries[block], nearest[block]
        lo = np.searchsorted(sample_times, np.min(q - near) - reach, "left")
        hi = np.searchsorted(sample_times, np.max(q + near) + reach, "right")
        u = (q[:, None] - sample_times[None, lo:hi]) / bandwidth
        # Eq. 8, K(u) = exp(-u^2 / 2), divided by K(nearest / h).
        weights = np.exp(-0.5 * (u * u - (near[:, None] / bandwidth) ** 2))
        numerator[block] = weights @ values[lo:hi]
        denominator[block] = weights.sum(axis=1)
    result_num = np.empty_like(numerator)
    result_den = np.empty_like(denominator)
    result_num[order] = numerator
    result_den[order] = denominator
    return result_num, result_den


def parzen_mean_variance(sample_times, samples, query_times, bandwidth):
    """Parzen-window mean and variance of aligned samples (Eq. 7-9).

    With K(x) = exp(-x^2 / 2) (Eq. 8) and w(t', t) = K((t' - t) / h):

        mu(t') = sum_d sum_t w(t', t) l(t, d) / sum_d sum_t w(t', t)  (Eq. 7)
        sigma^2(t') = sum_d sum_t w(t', t) (l(t, d) - mu(t))^2
                      / sum_d sum_t w(t', t)                          (Eq. 9)

    exactly as the paper writes them: in Eq. 9 each sample deviates from the
    mean at the sample's own time, mu(t), and the squared deviations are
    kernel-weighted at t'. Computed per dimension (diagonal covariance).

    Args:
        sample_times: Shape (T,), seconds, strictly increasing (the common,
            aligned time axis of the demonstrations).
        samples: Shape (D, T, d): D demonstrations, d dimensions.
        query_times: Shape (K,), seconds, the times t' to evaluate at.
        bandwidth: Parzen window size h, seconds, > 0.

    Returns:
        (mean, variance), each shape (K, d).

    Raises:
        ImitationError: Shapes disagree, a value is not finite, the sample
            times do not increase, or bandwidth <= 0.
    """
    bandwidth = _check_positive(bandwidth, "bandwidth", " s")
    sample_times = _float_array(sample_times, "sample_times")
    samples = _float_array(samples, "samples")
    query_times = _float_array(query_times, "query_times")
    if sample_times.ndim != 1 or sample_times.shape[0] < 1:
        raise ImitationError(
            f"sample_times must have shape (T,), T >= 1, got "
            f"{sample_times.shape}"
        )
    if samples.ndim != 3:
        raise ImitationError(
            f"samples must have shape (D, T, d), got {samples.shape}"
        )
    if samples.shape[0] < 1 or samples.shape[2] < 1:
        raise ImitationError(
            f"samples must have D >= 1 and d >= 1, got shape {samples.shape}"
        )
    if samples.shape[1] != sample_times.shape[0]:
        raise ImitationError(
            f"samples has {samples.shape[1]} samples per demonstration but "
            f"sample_times has {sample_times.shape[0]}"
        )
    if query_times.ndim != 1:
        raise ImitationError(
            f"query_times must have shape (K,), got {query_times.shape}"
        )
    _check_finite(sample_times, "sample_times")
    _check_finite(samples, "samples")
    _check_finite(query_times, "query_times")
    _check_increasing(sample_times, "sample_times")
    num_demos, _, dim = samples.shape
    # Every demonstration shares the time axis, so the double sums over
    # (d, t) in Eq. 7 and 9 become kernel sums over t of per-time sums
    # over d; the denominator is D times the kernel sum.
    total = samples.sum(axis=0)
    num, den = _kernel_sums(sample_times, total, sample_times, bandwidth)
    mean_at_samples = num / (num_demos * den[:, None])  # Eq. 7 at t
    deviation = ((samples - mean_at_samples) ** 2).sum(axis=0)
    num, den = _kernel_sums(
        sample_times,
        np.concatenate([total, deviation], axis=1),
        query_times,
        bandwidth,
    )
    scaled = num / (num_demos * den[:, None])
    return scaled[:, :dim], scaled[:, dim:]  # Eq. 7, Eq. 9 at t'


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
        times = _float_array(times, "times")
        means = _float_array(means, "means")
        variances = _float_array(variances, "variances")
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
        _check_finite(times, "times")
        _check_finite(means, "means")
        _check_finite(variances, "variances")
        _check_increasing(times, "times")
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
        t = _float_array(t, "t")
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

    def mean(self, t):
        """The mean at time `t`, clamped to [times[0], times[-1]].

        Args:
            t: A time in seconds, or an array of times, shape (N,).

        Returns:
            Shape (d,) for a scalar `t`, (N, d) for an array.
        """
        return self._evaluate(self._means, self._mean_slopes, t)

    def variance(self, t):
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
        duration = _check_positive(self.duration, "duration", " s")
        bandwidth = _check_positive(self.bandwidth, "bandwidth", " s")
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

    def save(self, path):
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
    def load(cls, path):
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
                    f"learned track has at most {MAX_GRID_POINTS}")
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


def _check_floor(value, name):
    try:
        value = float(value)
    except (TypeError, ValueError):
        raise ImitationError(
            f"{name} must be a number, got {value!r}"
        ) from None
    if not (math.isfinite(value) and value >= 0.0):
        raise ImitationError(f"{name} must be >= 0, got {value}")
    return value


# The learned tracks' grid: at most this many times, and this many Parzen
# weights (grid times x samples, one float each) in the kernel matrix.
MAX_GRID_POINTS = 100_000
MAX_KERNEL_ELEMENTS = 50_000_000


def _check_bandwidth_fits(bandwidth, times):
    """The Parzen window must be narrower than the task and wide enough to
    reach a sample from every time between two of them."""
    duration = float(times[-1] - times[0])
    if bandwidth > duration / 2:
        raise ImitationError(
            f"bandwidth {bandwidth:.6g} s is more than half the reference "
            f"demonstration ({duration:.6g} s): the window would average "
            f"the whole task into one mean")
    spacing = float(np.max(np.diff(times)))
    if bandwidth < spacing / 20:
        raise ImitationError(
            f"bandwidth {bandwidth:.6g} s is under a twentieth of the "
            f"largest sample spacing ({spacing:.6g} s): between samples the"
            f" Parzen window would hold no weight")


def learn_task(
    demos,
    bandwidth=0.2,
    align=True,
    relation_variance_floor=1e-5,
    joint_variance_floor=1e-4,
    gripper_variance_floor=1e-4,
    grid_step=None,
):
    """Learns a `TaskModel` from demonstrations (Sec. IV-B and IV-C).

    1. Validates the demonstrations (`check_compatible`).
    2. With `align=True` and more than one demonstration, maps all onto the
       medoid's time axis with DDTW (`alignment.align`, on speed-normalised
       shape features; see `drake_imitation.core.alignment`). With `align=False`
       the demonstrations must already share a time axis: the same number of
       samples and the same times measured from each one's first sample
       (within 1 us); they are not resampled (use
       `Demonstration.resampled` beforehand if needed). The reference is then
       demonstration 0.
    3. For every object the relation samples l = x_i - x_E, and the joint
       angles and gripper command, are smoothed into Parzen means and
       variances (Eq. 7-9) on the grid 0, step, ..., duration of model time
       (time from the reference's first sample).
    4. Each variance is raised to its floor: variance = max(variance, floor),
       so a relation all demonstrations agree on never becomes infinitely
       stiff.

    Args:
        demos: A non-empty sequence of `Demonstration`s with the same
            objects, all or none with joints (same m), all or none with a
            gripper command.
        bandwidth: Parzen window size h, seconds, > 0.
        align: Whether to time-align with DDTW first.
        relation_variance_floor: Minimum relation variance, m^2.
        joint_variance_floor: Minimum joint variance, rad^2.
        gripper_variance_floor: Minimum gripper-command variance.
        grid_step: Grid spacing of the learned tracks, seconds; None for
            min(bandwidth / 4, reference duration / (T - 1)). The grid
            spans [0, duration] in equal steps no longer than this.

    Returns:
        The `TaskModel`; `duration` is the reference's duration.

    Raises:
        DemonstrationError: The demonstrations are incompatible (the message
            names the demonstration index), or with `align=False` their time
            axes differ.
        ImitationError: bandwidth, grid_step or a floor is invalid; the
            bandwidth is wider than half the task or too narrow for the
            sample spacing; the grid would exceed `MAX_GRID_POINTS` or
            `MAX_KERNEL_ELEMENTS`.
    """
    bandwidth = _check_positive(bandwidth, "bandwidth", " s")
    floors = {
        name: _check_floor(value, name)
        for name, value in (
            ("relation_variance_floor", relation_variance_floor),
            ("joint_variance_floor", joint_variance_floor),
            ("gripper_variance_floor", gripper_variance_floor),
        )
    }
    if grid_step is not None:
        grid_step = _check_positive(grid_step, "grid_step", " s")
    demos = check_compatible(demos)
    if align and len(demos) > 1:
        demos = alignment.align(demos)
    elif not align:
        _check_common_time_axis(demos)
    reference = demos[0]
    times = reference.time - reference.time[0]
    duration = float(times[-1])
    _check_bandwidth_fits(bandwidth, times)
    if grid_step is None:
        grid_step = min(bandwidth / 4.0, duration / (len(times) - 1))
    num_steps = max(1, math.ceil(duration / grid_step - 1e-9))
    if num_steps + 1 > MAX_GRID_POINTS or (
            (num_steps + 1) * len(times) > MAX_KERNEL_ELEMENTS):
        raise ImitationError(
            f"the learned grid would have {num_steps + 1} times (duration "
            f"{duration:.6g} s in steps of {grid_step:.3g} s) against "
            f"{len(times)} samples; at most {MAX_GRID_POINTS} times and "
            f"{MAX_KERNEL_ELEMENTS} kernel weights: raise the bandwidth or "
            f"grid_step, or resample the demonstrations")
    grid = np.linspace(0.0, duration, num_steps + 1)

    names = reference.object_names
    channels = [
        np.stack([d.objects[n] - d.end_effector for d in demos]) for n in names
    ]
    if reference.joints is not None:
        channels.append(np.stack([d.joints for d in demos]))
    if reference.gripper is not None:
        channels.append(np.stack([d.gripper[:, None] for d in demos]))
    if channels:
        # One kernel matrix for every channel.
        means, variances = parzen_mean_variance(
            times, np.concatenate(channels, axis=2), grid, bandwidth
        )
    bounds = np.cumsum([0] + [c.shape[2] for c in channels])
    columns = iter(slice(a, b) for a, b in itertools.pairwise(bounds))

    def next_track(floor):
        cols = next(columns)
        return GaussianTrack(
            grid, means[:, cols], np.maximum(variances[:, cols], floor)
        )

    relations = {
        n: next_track(floors["relation_variance_floor"]) for n in names
    }
    joints = gripper = None
    if reference.joints is not None:
        joints = next_track(floors["joint_variance_floor"])
    if reference.gripper is not None:
        gripper = next_track(floors["gripper_variance_floor"])
    return TaskModel(
        duration=duration,
        relations=relations,
        joints=joints,
        gripper=gripper,
        bandwidth=bandwidth,
        num_demonstrations=len(demos),
    )


def _check_common_time_axis(demos):
    first = demos[0].time - demos[0].time[0]
    for k, demo in enumerate(demos[1:], start=1):
        times = demo.time - demo.time[0]
        if times.shape != first.shape:
            raise DemonstrationError(
                f"demonstration {k} has {times.shape[0]} samples but "
                f"demonstration 0 has {first.shape[0]}; with align=False all "
                "must share one time axis (align them, or resample with "
                "Demonstration.resampled)"
            )
        error = np.abs(times - first)
        if (error > 1e-6).any():
            i = int(np.argmax(error > 1e-6))
            raise DemonstrationError(
                f"demonstration {k}: time[{i}] is {times[i]} s after its "
                f"first sample but {first[i]} s in demonstration 0; with "
                "align=False all must share one time axis"
            )
