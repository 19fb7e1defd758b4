"""The Parzen-window estimator of Eq. 7-9: kernel-weighted means and
variances of aligned samples over time, and the array checks the learned
tracks share."""

import math

import numpy as np

from drake_imitation.core.demonstration import (
    as_float_array,
)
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
    steps = np.diff(times)
    if (steps <= 0).any():
        k = int(np.flatnonzero(steps <= 0)[0]) + 1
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
    bandwidth = check_positive(bandwidth, "bandwidth", " s")
    sample_times = float_array(sample_times, "sample_times")
    samples = float_array(samples, "samples")
    query_times = float_array(query_times, "query_times")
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
    check_finite(sample_times, "sample_times")
    check_finite(samples, "samples")
    check_finite(query_times, "query_times")
    check_increasing(sample_times, "sample_times")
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
