"""The Parzen-window estimator of Eq. 7-9: kernel-weighted means and
variances of aligned samples over time (of vectors, and of rotations on
SO(3)), and the array checks the learned tracks share."""

import math

import numpy as np

from drake_imitation.core.demonstration import (
    as_float_array,
    first_non_increasing,
)
from drake_imitation.core.rotations import log_map, weighted_mean_rotations
from drake_imitation.errors import (
    ImitationError,
)

# Kernel terms whose weight, relative to the largest weight of the same
# query, is below exp(-CUTOFF**2 / 2) = exp(-50) ~ 2e-22 are skipped: far
# below double precision, so the sums equal Eq. 7-9 to rounding.
_KERNEL_CUTOFF = 10.0


# Queries per block of the kernel matrix (bounds memory for long series).
_QUERY_BLOCK = 512


def float_array(value, name):
    return as_float_array(value, name, error=ImitationError)


def check_finite(array, name):
    bad = ~np.isfinite(array)
    if bad.any():
        index = tuple(int(i) for i in np.argwhere(bad)[0])
        where = ", ".join(str(i) for i in index)
        raise ImitationError(f"{name}[{where}] is {array[index]}")


def check_increasing(times, name):
    k = first_non_increasing(times)
    if k is not None:
        raise ImitationError(
            f"{name}[{k}] = {times[k]} s is not greater than "
            f"{name}[{k - 1}] = {times[k - 1]} s"
        )


def check_positive(value, name, unit=""):
    try:
        value = float(value)
    except (TypeError, ValueError):
        raise ImitationError(
            f"{name} must be a number, got {value!r}"
        ) from None
    if not (math.isfinite(value) and value > 0.0):
        raise ImitationError(f"{name} must be > 0{unit}, got {value}")
    return value


def kernel_weight_blocks(sample_times, query_times, bandwidth):
    """The Parzen weights w(t', t) = K((t' - t) / h) of Eq. 8, in blocks.

    Each query's weights are scaled by a constant (the inverse weight of
    its nearest sample, which cancels in every ratio of Eq. 7-9), and the
    samples farther than `_KERNEL_CUTOFF` bandwidths (plus the distance to
    the nearest sample) from every query of a block are left out.

    Args:
        sample_times: Shape (T,), seconds, strictly increasing.
        query_times: Shape (K,), seconds, any order.
        bandwidth: h, seconds, > 0.

    Yields:
        (queries, lo, hi, weights): `queries` an int index array (n,) into
        `query_times`, and `weights` shape (n, hi - lo), the weights of
        samples lo..hi-1 at those queries; the largest weight of each row
        is 1. Every query appears in exactly one block.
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
    for start in range(0, queries.shape[0], _QUERY_BLOCK):
        block = slice(start, start + _QUERY_BLOCK)
        q, near = queries[block], nearest[block]
        lo = np.searchsorted(sample_times, np.min(q - near) - reach, "left")
        hi = np.searchsorted(sample_times, np.max(q + near) + reach, "right")
        u = (q[:, None] - sample_times[None, lo:hi]) / bandwidth
        # Eq. 8, K(u) = exp(-u^2 / 2), divided by K(nearest / h).
        weights = np.exp(-0.5 * (u * u - (near[:, None] / bandwidth) ** 2))
        yield order[block], lo, hi, weights


def _checked_axes(times, times_name, queries, queries_name):
    """Sample times (T,), T >= 1, finite and strictly increasing, and query
    times (K,), finite, as float arrays."""
    times = float_array(times, times_name)
    queries = float_array(queries, queries_name)
    if times.ndim != 1 or times.shape[0] < 1:
        raise ImitationError(
            f"{times_name} must have shape (T,), T >= 1, got {times.shape}"
        )
    if queries.ndim != 1:
        raise ImitationError(
            f"{queries_name} must have shape (K,), got {queries.shape}"
        )
    check_finite(times, times_name)
    check_finite(queries, queries_name)
    check_increasing(times, times_name)
    return times, queries


def checked_samples(sample_times, samples, query_times, bandwidth):
    """The arguments of a vector estimator (`parzen_mean_variance`,
    `local_polynomial.local_polynomial_mean_variance`), as float arrays,
    validated.

    Raises:
        ImitationError: Shapes disagree, a value is not finite, the sample
            times do not increase, or bandwidth <= 0.
    """
    bandwidth = check_positive(bandwidth, "bandwidth", " s")
    sample_times, query_times = _checked_axes(
        sample_times, "sample_times", query_times, "query_times"
    )
    samples = float_array(samples, "samples")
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
    check_finite(samples, "samples")
    return sample_times, samples, query_times, bandwidth


def checked_rotations(times, rotations, grid, bandwidth):
    """The arguments of a rotation estimator
    (`parzen_rotation_mean_variance`,
    `local_polynomial.local_polynomial_rotation_mean_variance`), validated.

    Raises:
        ImitationError: Shapes disagree, a value is not finite, the times
            do not increase, or bandwidth <= 0.
    """
    bandwidth = check_positive(bandwidth, "bandwidth", " s")
    times, grid = _checked_axes(times, "times", grid, "grid")
    rotations = float_array(rotations, "rotations")
    if (
        rotations.ndim != 4
        or rotations.shape[0] < 1
        or rotations.shape[1] != times.shape[0]
        or rotations.shape[2:] != (3, 3)
    ):
        raise ImitationError(
            f"rotations must have shape (D, T, 3, 3) with D >= 1 and "
            f"T = {times.shape[0]}, got {rotations.shape}"
        )
    check_finite(rotations, "rotations")
    return times, rotations, grid, bandwidth


def kernel_sums(sample_times, values, query_times, bandwidth):
    """Parzen numerator and denominator at every query time.

    With the weights w(t', t) of `kernel_weight_blocks`, returns
    sum_t w(t', t) values[t] and sum_t w(t', t).

    Args:
        sample_times: Shape (T,), seconds, strictly increasing.
        values: Shape (T, c).
        query_times: Shape (K,), seconds, any order.
        bandwidth: h, seconds, > 0.

    Returns:
        (numerator (K, c), denominator (K,)); the denominator is >= 1.
    """
    numerator = np.empty((query_times.shape[0], values.shape[1]))
    denominator = np.empty(query_times.shape[0])
    for queries, lo, hi, weights in kernel_weight_blocks(
        sample_times, query_times, bandwidth
    ):
        numerator[queries] = weights @ values[lo:hi]
        denominator[queries] = weights.sum(axis=1)
    return numerator, denominator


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
    sample_times, samples, query_times, bandwidth = checked_samples(
        sample_times, samples, query_times, bandwidth
    )
    num_demos, _, dim = samples.shape
    # Every demonstration shares the time axis, so the double sums over
    # (d, t) in Eq. 7 and 9 become kernel sums over t of per-time sums
    # over d; the denominator is D times the kernel sum.
    total = samples.sum(axis=0)
    num, den = kernel_sums(sample_times, total, sample_times, bandwidth)
    mean_at_samples = num / (num_demos * den[:, None])  # Eq. 7 at t
    deviation = ((samples - mean_at_samples) ** 2).sum(axis=0)
    num, den = kernel_sums(
        sample_times,
        np.concatenate([total, deviation], axis=1),
        query_times,
        bandwidth,
    )
    scaled = num / (num_demos * den[:, None])
    return scaled[:, :dim], scaled[:, dim:]  # Eq. 7, Eq. 9 at t'


def kernel_mean_rotations(sample_times, rotations, query_times, bandwidth):
    """Karcher means (`weighted_mean_rotations`) of all R(t, d), weighted
    w(t', t), at every query time t'.

    Args:
        sample_times: Shape (T,), seconds, strictly increasing.
        rotations: Shape (D, T, 3, 3).
        query_times: Shape (K,), seconds.
        bandwidth: h, seconds, > 0.

    Returns:
        Shape (K, 3, 3).
    """
    num_demos = rotations.shape[0]
    means = np.empty((query_times.shape[0], 3, 3))
    for queries, lo, hi, weights in kernel_weight_blocks(
        sample_times, query_times, bandwidth
    ):
        # Sample (t, d) is row t * D + d; each has the weight w(t', t).
        samples = np.swapaxes(rotations[:, lo:hi], 0, 1).reshape(-1, 3, 3)
        means[queries] = weighted_mean_rotations(
            samples, np.repeat(weights, num_demos, axis=1)
        )
    return means


def parzen_rotation_mean_variance(times, rotations, grid, bandwidth):
    """Parzen-window mean and variance of aligned rotations (Eq. 7-9 on
    SO(3)).

    With the kernel weights w(t', t) of the positional estimator
    (`kernel_weight_blocks`, Eq. 8):

        mu(t') = the Karcher mean of every R(t, d) weighted w(t', t)
                 (`rotations.weighted_mean_rotations`)            (Eq. 7)
        sigma_a^2(t') = sum_d sum_t w(t', t) delta_a(t, d)^2
                        / sum_d sum_t w(t', t),
        delta(t, d) = log(R(t, d) mu(t)^T)                        (Eq. 9)

    per axis a of the reference frame (the tangent space is the left
    perturbation of `rotations`, so delta is in that frame's axes whatever
    the mean). As in Eq. 9 each sample deviates from the mean at its own
    time, mu(t).

    Args:
        times: Shape (T,), seconds, strictly increasing (the common,
            aligned time axis of the demonstrations).
        rotations: Shape (D, T, 3, 3): D demonstrations' rotation matrices.
        grid: Shape (K,), seconds, the times t' to evaluate at.
        bandwidth: Parzen window size h, seconds, > 0.

    Returns:
        (means, variances): shape (K, 3, 3) rotations and (K, 3) rad^2.

    Raises:
        ImitationError: Shapes disagree, a value is not finite, the times
            do not increase, or bandwidth <= 0.
    """
    times, rotations, grid, bandwidth = checked_rotations(
        times, rotations, grid, bandwidth
    )
    num_demos = rotations.shape[0]
    at_samples = kernel_mean_rotations(times, rotations, times, bandwidth)
    delta = log_map(rotations @ np.swapaxes(at_samples, -1, -2)[None])
    squares = (delta * delta).sum(axis=0)  # (T, 3), summed over demos
    num, den = kernel_sums(times, squares, grid, bandwidth)
    means = kernel_mean_rotations(times, rotations, grid, bandwidth)
    return means, num / (num_demos * den[:, None])
