"""Local-linear kernel regression: the Parzen weights of Eq. 8 in a
weighted straight-line fit at every query time, of vectors and of
rotations on SO(3).

The Parzen mean of Eq. 7 is a locally *constant* fit. Where the window is
one-sided, at the two ends of the time axis, it averages only samples
before (or after) the query, and a motion that is still moving there is
estimated about velocity x h behind where every demonstration actually
ends. A weighted line through the same samples has no such lag: its
intercept is exact for any linear trend, at the ends included, and in the
interior it equals the Parzen mean to first order (for evenly spaced
samples the slope term cancels). The variance is fitted the same way to
the squared residuals about that mean, so demonstrations that agree at
their end, while moving, have no spread there.
"""

import numpy as np

from drake_imitation.core.parzen import (
    checked_rotations,
    checked_samples,
    kernel_mean_rotations,
    kernel_weight_blocks,
)
from drake_imitation.core.rotations import exp_map, log_map

# Below this relative determinant, det / (S0 S2) = 1 - S1^2 / (S0 S2), the
# window holds (numerically) one sample time and no slope can be fitted;
# there the fit is the locally constant one, Eq. 7 itself.
_MIN_RELATIVE_DETERMINANT = 1e-9


def _window_intercepts(weights, offsets, values):
    """Weighted least-squares lines y ~ a + b u, one per row of weights.

    Args:
        weights: Shape (n, W), >= 0, each row with a positive sum.
        offsets: Shape (n, W), u: sample time minus query time, in
            bandwidths.
        values: Shape (W, c) (shared by every row) or (n, W, c).

    Returns:
        The intercepts a, shape (n, c).
    """
    s0 = weights.sum(axis=1)
    wu = weights * offsets
    s1 = wu.sum(axis=1)
    s2 = (wu * offsets).sum(axis=1)
    if values.ndim == 2:
        t0, t1 = weights @ values, wu @ values
    else:
        t0 = np.einsum("nw,nwc->nc", weights, values)
        t1 = np.einsum("nw,nwc->nc", wu, values)
    det = s0 * s2 - s1 * s1
    line = det > _MIN_RELATIVE_DETERMINANT * s0 * s2
    safe = np.where(line, det, 1.0)[:, None]
    constant = t0 / s0[:, None]
    intercept = np.where(
        line[:, None], (s2[:, None] * t0 - s1[:, None] * t1) / safe, constant
    )
    return intercept


def _offsets(sample_times, query_times, queries, lo, hi, bandwidth):
    return (
        sample_times[None, lo:hi] - query_times[queries][:, None]
    ) / bandwidth


def line_intercepts(sample_times, values, query_times, bandwidth):
    """The intercepts a(t') of the weighted lines a + b (t - t') fitted to
    values(t) with the Parzen weights w(t', t) of Eq. 8.

    Args:
        sample_times: Shape (T,), seconds, strictly increasing.
        values: Shape (T, c).
        query_times: Shape (K,), seconds.
        bandwidth: h, seconds, > 0.

    Returns:
        Shape (K, c).
    """
    # Centred on their mean so the normal equations subtract numbers of
    # the size of the variation, not of the coordinates.
    centre = values.mean(axis=0)
    values = values - centre
    intercepts = np.empty((query_times.shape[0], values.shape[1]))
    for queries, lo, hi, weights in kernel_weight_blocks(
        sample_times, query_times, bandwidth
    ):
        offsets = _offsets(
            sample_times, query_times, queries, lo, hi, bandwidth
        )
        intercepts[queries] = _window_intercepts(
            weights, offsets, values[lo:hi]
        )
    return intercepts + centre


def local_linear_mean_variance(sample_times, samples, query_times, bandwidth):
    """Local-linear mean and variance of aligned samples.

    Eq. 7 and Eq. 9 are kernel-weighted averages, locally constant fits.
    Here each is a locally linear fit instead: with the Parzen weights
    w(t', t) = K((t - t') / h) of Eq. 8, at every query time t' the line
    a + b (t - t') minimising

        sum_d sum_t w(t', t) (y(t, d) - a - b (t - t'))^2

    has the intercept a = mu(t') for y = l, the samples (the mean), and
    a = sigma^2(t') for y = (l(t, d) - mu(t))^2, the squared residuals
    about the mean at each sample's own time as in Eq. 9 (the variance;
    a negative intercept, possible where the spread falls to zero at an
    end, is 0). Computed per dimension (diagonal covariance), in closed
    form from the kernel moments. Where the window holds a single sample
    time no line is determined and the fit is the constant one, Eq. 7-9.

    Args:
        sample_times: Shape (T,), seconds, strictly increasing (the common,
            aligned time axis of the demonstrations).
        samples: Shape (D, T, d): D demonstrations, d dimensions.
        query_times: Shape (K,), seconds, the times t' to evaluate at.
        bandwidth: Kernel width h, seconds, > 0.

    Returns:
        (mean, variance), each shape (K, d).

    Raises:
        ImitationError: Shapes disagree, a value is not finite, the sample
            times do not increase, or bandwidth <= 0.
    """
    sample_times, samples, query_times, bandwidth = checked_samples(
        sample_times, samples, query_times, bandwidth
    )
    dim = samples.shape[2]
    # Every demonstration shares the time axis, so the sum over d makes
    # the fit one of the per-time averages over the demonstrations.
    per_time = samples.mean(axis=0)
    at_samples = line_intercepts(
        sample_times, per_time, sample_times, bandwidth
    )
    squares = ((samples - at_samples) ** 2).mean(axis=0)
    fits = line_intercepts(
        sample_times,
        np.concatenate([per_time, squares], axis=1),
        query_times,
        bandwidth,
    )
    return fits[:, :dim], np.maximum(fits[:, dim:], 0.0)


def _rotation_intercepts(times, rotations, query_times, bandwidth):
    """The local-linear mean rotations at the query times: the intercept
    of the weighted line fit in the tangent space at the Parzen mean."""
    bases = kernel_mean_rotations(times, rotations, query_times, bandwidth)
    means = np.empty_like(bases)
    for queries, lo, hi, weights in kernel_weight_blocks(
        times, query_times, bandwidth
    ):
        offsets = _offsets(times, query_times, queries, lo, hi, bandwidth)
        base_inverse = np.swapaxes(bases[queries], -1, -2)
        # (n, W, 3): every window time's mean over the demonstrations of
        # log(R(t, d) M(t')^T), in each query's tangent space.
        delta = log_map(
            np.swapaxes(rotations[:, lo:hi], 0, 1)[None]
            @ base_inverse[:, None, None]
        ).mean(axis=2)
        means[queries] = (
            exp_map(_window_intercepts(weights, offsets, delta))
            @ (bases[queries])
        )
    return means


def local_linear_rotation_mean_variance(times, rotations, grid, bandwidth):
    """Local-linear mean and variance of aligned rotations on SO(3).

    At every query time t', in the tangent space at the Parzen (Karcher)
    mean M(t') (`parzen.kernel_mean_rotations`), each sample is
    delta(t, d) = log(R(t, d) M(t')^T) (left perturbation, axes of the
    reference frame); the intercept a of the weighted line fitted to them
    as in `local_linear_mean_variance` gives mu(t') = exp(a) M(t'). The
    variance is the intercept of the line fitted to the squared residuals
    log(R(t, d) mu(t)^T)^2 per axis, about the mean at each sample's own
    time (Eq. 9; a negative intercept is 0).

    Args:
        times: Shape (T,), seconds, strictly increasing (the common,
            aligned time axis of the demonstrations).
        rotations: Shape (D, T, 3, 3): D demonstrations' rotation matrices.
        grid: Shape (K,), seconds, the times t' to evaluate at.
        bandwidth: Kernel width h, seconds, > 0.

    Returns:
        (means, variances): shape (K, 3, 3) rotations and (K, 3) rad^2.

    Raises:
        ImitationError: Shapes disagree, a value is not finite, the times
            do not increase, or bandwidth <= 0.
    """
    times, rotations, grid, bandwidth = checked_rotations(
        times, rotations, grid, bandwidth
    )
    at_samples = _rotation_intercepts(times, rotations, times, bandwidth)
    residuals = log_map(rotations @ np.swapaxes(at_samples, -1, -2)[None])
    squares = (residuals * residuals).mean(axis=0)
    variances = line_intercepts(times, squares, grid, bandwidth)
    means = _rotation_intercepts(times, rotations, grid, bandwidth)
    return means, np.maximum(variances, 0.0)
