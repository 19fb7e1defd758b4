"""Time alignment of demonstrations by derivative dynamic time warping
(Sec. IV-B).

Derivative DTW (Keogh and Pazzani, "Derivative Dynamic Time Warping", SIAM
SDM 2001) runs ordinary DTW on an estimate of each series' derivative rather
than on its values, so it matches the *shape* of two movements (where they
speed up, turn, stop) instead of their absolute positions, which differ from
one demonstration to the next because the objects were placed differently.

Plain DDTW compares per-sample derivatives, whose length is the local speed;
a demonstrator who moves faster in one part of a demonstration than in
another therefore biases it, and measurement noise, amplified by the
differencing, blurs it. `align` therefore (by default, `normalize=True`)
smooths the features slightly and warps "shape features": the derivative
estimate divided by its soft norm (direction of motion, ~0 at rest) plus the
normalised progress along the path (cumulative arc length / total), which
disambiguates straight stretches where the direction is constant. Both are
unchanged by a time warp. Measured on warped copies of a smooth 3-D signal
(speed ratios 0.7-1.6), plain DDTW recovers the warp to within 7-20 samples
of 300, the shape features to within one sample. On pick-and-place paths
with the objects moved by up to 2-10 cm and 1 mm noise, the misalignment
(as end-effector distance on a common path) is 51 mm with uniform time
scaling, 34-37 mm with plain DDTW, and 6-17 mm with the shape features.

The O(Ta * Tb) dynamic programme is dtaidistance's compiled C code; it is
required (a pure-Python fallback would be about 100 times slower).
"""

from collections.abc import Sequence

import numpy as np
from dtaidistance import dtw, dtw_ndim
from numpy.typing import ArrayLike
from scipy.ndimage import gaussian_filter1d

from drake_imitation.core.demonstration import (
    MAX_RESAMPLED_SAMPLES,
    Demonstration,
    as_float_array,
    check_compatible,
)
from drake_imitation.core.rotations import (
    matrix_to_quaternion,
    project_to_rotation,
    quaternion_to_matrix,
)
from drake_imitation.errors import DemonstrationError, ImitationError

#: Weight of the gripper command in the alignment features, metres per unit
#: of command: a full close (0 -> 1) counts like a 0.1 m end-effector move.
#: At a grasp or release the end effector nearly rests while the command
#: steps, so the derivative there points along the gripper axis, which no
#: other part of the motion does, and the grasp and release instants of all
#: demonstrations line up.
GRIPPER_FEATURE_SCALE = 0.1

#: Softness of the speed normalisation (`ddtw(..., normalize=True)`), as a
#: fraction of the series' RMS per-sample speed: derivative estimates much
#: slower than this shrink towards zero instead of becoming unit vectors.
NORMALIZATION_SOFTNESS = 0.1

#: Weight of the progress channel (cumulative arc length / total, in
#: [0, 1]) against the unit-length direction channels of the shape features.
PROGRESS_WEIGHT = 3.0

#: Standard deviation of the Gaussian smoothing of the alignment features
#: before differencing, seconds (5 samples at 100 Hz). Only the warping path
#: is computed from smoothed data; the averaged fields are not smoothed.
ALIGNMENT_SMOOTHING = 0.05


def _require_c_library():
    if dtw.dtw_cc is None:
        raise ImportError(
            "dtaidistance's compiled C library is not available, and "
            "drake_imitation needs it for time alignment (the pure-Python "
            "path is ~100x slower). Call dtaidistance.dtw.try_import_c("
            "verbose=True) to see why, and reinstall dtaidistance from a "
            "binary wheel or with a C compiler present."
        )


def _as_series(x, name):
    """Validates one series: numeric, 1-D or 2-D, finite, T >= 2.

    Returns:
        A float64 C-contiguous array of shape (T, d).
    """
    series = np.ascontiguousarray(as_float_array(x, name, error=ImitationError))
    if series.ndim == 1:
        series = series[:, None]
    if series.ndim != 2:
        raise ImitationError(
            f"{name} must have shape (T,) or (T, d), got {series.shape}"
        )
    if series.shape[0] < 2:
        raise ImitationError(
            f"{name} needs at least 2 samples, got {series.shape[0]}"
        )
    if series.shape[1] < 1:
        raise ImitationError(f"{name} has no columns")
    bad = ~np.isfinite(series)
    if bad.any():
        i, j = np.argwhere(bad)[0]
        raise ImitationError(f"{name}[{i}, {j}] is {series[i, j]}")
    return series


def derivative_estimate(x):
    """Keogh and Pazzani's derivative estimate of a series.

    For interior samples D[i] = ((x[i] - x[i-1]) + (x[i+1] - x[i-1]) / 2) / 2;
    the first and last estimates are copied from their neighbours. The unit
    is x's unit per *sample* (time stamps are not used). With T == 2 both
    estimates equal x[1] - x[0].

    Args:
        x: The series, shape (T, d) or (T,), T >= 2.

    Returns:
        The derivative estimate, same shape as `x`.

    Raises:
        ImitationError: `x` is not a finite numeric array of >= 2 samples.
    """
    one_dimensional = np.ndim(x) == 1
    x = _as_series(x, "x")
    result = np.empty_like(x)
    if x.shape[0] == 2:
        result[:] = x[1] - x[0]
    else:
        result[1:-1] = ((x[1:-1] - x[:-2]) + (x[2:] - x[:-2]) / 2.0) / 2.0
        result[0] = result[1]
        result[-1] = result[-2]
    return result[:, 0] if one_dimensional else result


def _dtw_path(a, b):
    """DTW path and distance of two validated (T, d) float64 series."""
    _require_c_library()
    if a.shape[1] == 1:
        # dtaidistance dispatches on the array rank: 1-D for d == 1.
        a, b = a[:, 0].copy(), b[:, 0].copy()
    path, distance = dtw.warping_path_fast(a, b, include_distance=True)
    if path[0] != (0, 0) or path[-1] != (len(a) - 1, len(b) - 1):
        raise RuntimeError(
            f"dtaidistance returned a path from {path[0]} to {path[-1]}, "
            f"expected (0, 0) to {(len(a) - 1, len(b) - 1)}"
        )
    return float(distance), path


def _dtw_distance(a, b):
    """DTW distance (no path, compact memory) of two (T, d) series."""
    _require_c_library()
    if a.shape[1] == 1:
        return float(dtw.distance_fast(a[:, 0].copy(), b[:, 0].copy()))
    return float(dtw_ndim.distance_fast(a, b))


def speed_normalized(derivative):
    """Divides each derivative estimate by its soft norm.

    D[i] / sqrt(||D[i]||^2 + eps^2) with eps = `NORMALIZATION_SOFTNESS`
    times the RMS of ||D[i]|| over the series: a unit vector along the
    direction of motion wherever the series moves, shrinking to zero where
    it rests. A time warp changes the per-sample speed of a series but not
    its direction.

    Args:
        derivative: Derivative estimates, shape (T, d).

    Returns:
        Shape (T, d), dimensionless. A constant series (all-zero
        derivative) is returned unchanged.
    """
    speed_sq = np.einsum("ij,ij->i", derivative, derivative)
    eps_sq = NORMALIZATION_SOFTNESS**2 * speed_sq.mean()
    if eps_sq == 0.0:
        return derivative.copy()
    return derivative / np.sqrt(speed_sq + eps_sq)[:, None]


def progress(series):
    """Normalised cumulative arc length of a series.

    Args:
        series: Shape (T, d).

    Returns:
        Shape (T,), from 0 to 1 (all zeros for a constant series).
    """
    steps = np.linalg.norm(np.diff(series, axis=0), axis=1)
    length = np.concatenate([[0.0], np.cumsum(steps)])
    if length[-1] == 0.0:
        return length
    return length / length[-1]


def shape_features(series):
    """The warp-invariant features DTW aligns with `normalize=True`.

    Args:
        series: Shape (T, d), T >= 2.

    Returns:
        Shape (T, d + 1): `speed_normalized(derivative_estimate(series))`
        and `PROGRESS_WEIGHT * progress(series)`; dimensionless.
    """
    series = _as_series(series, "series")
    return np.column_stack(
        [
            speed_normalized(derivative_estimate(series)),
            PROGRESS_WEIGHT * progress(series),
        ]
    )


def _warp_features(series, normalize):
    if normalize:
        return shape_features(series)
    return derivative_estimate(series)


def ddtw(
    a: ArrayLike, b: ArrayLike, *, normalize: bool = False
) -> tuple[float, list[tuple[int, int]]]:
    """Derivative dynamic time warping of two series.

    DTW (dtaidistance's C implementation, no window, no penalty) of the
    Keogh-Pazzani derivative estimates of `a` and `b`
    (`derivative_estimate`) or, with `normalize=True`, of their
    `shape_features` (speed-normalised derivative and progress; see the
    module docstring for why and how much better that aligns).

    Args:
        a: First series, shape (Ta, d) or (Ta,), Ta >= 2.
        b: Second series, shape (Tb, d) or (Tb,), Tb >= 2, same d.
        normalize: Whether to warp the shape features instead of the plain
            derivative estimates.

    Returns:
        (cost, path): `cost` is the DTW distance as dtaidistance defines it,
        sqrt(min over warping paths of sum over the path of
        ||Fa[i] - Fb[j]||^2), with Fa, Fb the derivative estimates (in the
        series' unit per sample) or the shape features (dimensionless).
        `path` is a list of (i, j) int pairs from (0, 0) to (Ta - 1, Tb - 1),
        each step increasing i, j or both by 1.

    Raises:
        ImitationError: An input is not a finite 1-D or 2-D numeric array of
            >= 2 samples, or the two have different d.
        ImportError: dtaidistance's C library is missing.
    """
    a = _as_series(a, "a")
    b = _as_series(b, "b")
    if a.shape[1] != b.shape[1]:
        raise ImitationError(
            f"a has {a.shape[1]} columns (d) but b has {b.shape[1]}"
        )
    return _dtw_path(_warp_features(a, normalize), _warp_features(b, normalize))


def alignment_features(demo):
    """The series that `align` warps: end effector and scaled gripper,
    smoothed.

    Args:
        demo: A `Demonstration`.

    Returns:
        Shape (T, 3) metres, or (T, 4) with the gripper command times
        `GRIPPER_FEATURE_SCALE` (metres per unit) as the last column; each
        column smoothed by a Gaussian of standard deviation
        `ALIGNMENT_SMOOTHING` seconds (in samples: that over the mean
        sample period).
    """
    features = np.array(demo.end_effector, dtype=np.float64)
    if demo.gripper is not None:
        features = np.column_stack(
            [features, GRIPPER_FEATURE_SCALE * demo.gripper]
        )
    period = demo.duration / (demo.num_samples - 1)
    return gaussian_filter1d(
        features, ALIGNMENT_SMOOTHING / period, axis=0, mode="nearest"
    )


def _medoid(derivatives):
    count = len(derivatives)
    if count <= 2:
        return 0
    costs = np.zeros((count, count))
    for k in range(count):
        for m in range(k + 1, count):
            costs[k, m] = costs[m, k] = _dtw_distance(
                derivatives[k], derivatives[m]
            )
    # argmin returns the lowest index among ties.
    return int(np.argmin(costs.sum(axis=1)))


def reference_index(demos, *, normalize=True):
    """The medoid demonstration: the default reference of `align`.

    The medoid has the smallest sum of DDTW costs (of `alignment_features`)
    to all other demonstrations; ties go to the lowest index. With 1 or 2
    demonstrations (where both have the same sum) it is 0.

    Args:
        demos: A non-empty sequence of compatible `Demonstration`s.
        normalize: Whether the costs are of shape features (see `ddtw`),
            as `align` uses by default.

    Returns:
        The index of the reference demonstration.

    Raises:
        DemonstrationError: The demonstrations are not compatible (see
            `check_compatible`).
    """
    demos = check_compatible(demos)
    if len(demos) <= 2:
        return 0
    return _medoid(
        [_warp_features(alignment_features(d), normalize) for d in demos]
    )


def _mean_over_path(values, starts, counts, matched):
    """Mean of values[matched] over the runs beginning at `starts`."""
    sums = np.add.reduceat(values[matched], starts, axis=0)
    return sums / counts.reshape((-1,) + (1,) * (values.ndim - 1))


def _mean_orientation_over_path(quaternions, starts, matched):
    """Chordal means of quaternions[matched] over the runs at `starts`.

    The mean of a run is the projection onto SO(3) of the sum of its
    rotation matrices: for the neighbouring samples a warping path matches
    it agrees with the Karcher mean to far below a microradian, and it
    costs O(T).

    Args:
        quaternions: Shape (T, 4), unit (w, x, y, z).
        starts: Shape (R,), the first path index of each run.
        matched: Shape (P,), the sample index at every path index.

    Returns:
        Shape (R, 4), unit quaternions, w >= 0.
    """
    rotations = quaternion_to_matrix(quaternions)[matched]
    sums = np.add.reduceat(rotations, starts, axis=0)
    return matrix_to_quaternion(project_to_rotation(sums))


def align(
    demos: Sequence[Demonstration],
    reference: int | None = None,
    *,
    normalize: bool = True,
) -> list[Demonstration]:
    """Maps every demonstration onto the reference's time axis by DDTW.

    The warped features are `alignment_features` (end effector plus the
    gripper command times `GRIPPER_FEATURE_SCALE`, lightly smoothed); by
    default their `shape_features` are warped, so that demonstrations
    performed at different local speeds are matched by the shape of the
    motion rather than by its per-sample speed (see the module docstring).
    With the path between the reference (index i) and a demonstration
    (index j), the aligned demonstration at reference sample i is the mean
    of that demonstration's samples matched to i, for every field (end
    effector, each object, joints, gripper; the orientations by their
    chordal mean, `_mean_orientation_over_path`).

    Args:
        demos: A non-empty sequence of compatible `Demonstration`s.
        reference: Index of the reference demonstration, or None for the
            medoid (`reference_index`).
        normalize: Whether to warp the shape features (True) or the plain
            Keogh-Pazzani derivative estimates (False).

    Returns:
        A list, in the order of `demos`, of `Demonstration`s whose `time` is
        the reference's `time`; the reference itself is returned unchanged
        (the same object).

    Raises:
        DemonstrationError: The demonstrations are not compatible (another
            set of objects, joints or gripper; the message names the index),
            or `reference` is not a valid index.
    """
    demos = check_compatible(demos)
    derivatives = [
        _warp_features(alignment_features(d), normalize) for d in demos
    ]
    if reference is None:
        reference = _medoid(derivatives)
    elif isinstance(reference, bool) or not isinstance(
        reference, (int, np.integer)
    ):
        raise DemonstrationError(
            f"reference must be an int index or None, got {reference!r}"
        )
    elif not 0 <= reference < len(demos):
        raise DemonstrationError(
            f"reference index {reference} is out of range for "
            f"{len(demos)} demonstrations"
        )
    reference = int(reference)
    ref = demos[reference]
    aligned = []
    for k, demo in enumerate(demos):
        if k == reference:
            aligned.append(ref)
            continue
        _, path = _dtw_path(derivatives[reference], derivatives[k])
        pairs = np.asarray(path, dtype=np.intp)
        ref_index, matched = pairs[:, 0], pairs[:, 1]
        # The path is monotone and visits every reference sample, so the
        # samples matched to reference sample i form one run.
        starts = np.flatnonzero(
            np.concatenate([[True], ref_index[1:] != ref_index[:-1]])
        )
        counts = np.diff(np.append(starts, len(ref_index)))

        def mean(values, starts=starts, counts=counts, matched=matched):
            return _mean_over_path(values, starts, counts, matched)

        aligned.append(
            Demonstration(
                ref.time,
                mean(demo.end_effector),
                {name: mean(x) for name, x in demo.objects.items()},
                joints=None if demo.joints is None else mean(demo.joints),
                gripper=(
                    None
                    if demo.gripper is None
                    else np.clip(mean(demo.gripper), 0.0, 1.0)
                ),
                orientation=(
                    None
                    if demo.orientation is None
                    else _mean_orientation_over_path(
                        demo.orientation, starts, matched
                    )
                ),
                object_orientations={
                    name: _mean_orientation_over_path(q, starts, matched)
                    for name, q in demo.object_orientations.items()
                },
            )
        )
    return aligned


def normalize_time(
    demos: Sequence[Demonstration], rate: float
) -> list[Demonstration]:
    """Resamples demonstrations onto one common time axis by uniform time
    scaling (the alignment without DDTW).

    With D the mean duration and N = round(D * rate) + 1 (at least 2),
    each demonstration is sampled (`Demonstration.resampled`: linear
    positions, slerp rotations) at N evenly spaced instants from its first
    to its last sample, and sample k gets the time k D / (N - 1): every
    demonstration then starts at 0 s, ends at D and shares one time axis,
    as `learn_task(..., align=False)` needs. A demonstration slower than
    the mean is sped up uniformly, a faster one slowed down.

    Args:
        demos: A non-empty sequence of compatible `Demonstration`s.
        rate: Samples per second of the common axis, Hz, > 0.

    Returns:
        The resampled demonstrations, in the order of `demos`.

    Raises:
        DemonstrationError: The demonstrations are not compatible, or
            `rate` is not a positive number or asks for more than
            `MAX_RESAMPLED_SAMPLES` samples.
    """
    demos = check_compatible(demos)
    if isinstance(rate, bool) or not isinstance(
        rate, (int, float, np.integer, np.floating)
    ):
        raise DemonstrationError(f"rate must be a number, got {rate!r}")
    if not (np.isfinite(rate) and rate > 0):
        raise DemonstrationError(f"rate must be > 0 Hz, got {rate}")
    duration = float(np.mean([d.duration for d in demos]))
    num_samples = max(2, round(duration * rate) + 1)
    if num_samples > MAX_RESAMPLED_SAMPLES:
        raise DemonstrationError(
            f"{rate:g} Hz over {duration:.6g} s makes {num_samples} samples; "
            f"at most {MAX_RESAMPLED_SAMPLES}: lower the rate"
        )
    phase = np.linspace(0.0, 1.0, num_samples)
    return [
        d.resampled(d.time[0] + phase * d.duration).retimed(phase * duration)
        for d in demos
    ]
