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
samples the slope term cancels). The variance is Eq. 9 over the residuals
of that line, so demonstrations that agree at their end, while moving,
have no spread there.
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


def _line_fits(weights, offsets, values):
    """Weighted least-squares lines y ~ a + b u, one per row of weights.

    Args:
        weights: Shape (n, W), >= 0, each row with a positive sum.
        offsets: Shape (n, W), u: sample time minus query time, in
            bandwidths.
        values: Shape (W, c) (shared by every row) or (n, W, c).

    Returns:
        (intercept (n, c), slope (n, c), sum of weights (n,), and the
        weighted residual sum of squares sum_w w (y - a - b u)^2 (n, c)).
    """
    s0 = weights.sum(axis=1)
    wu = weights * offsets
    s1 = wu.sum(axis=1)
    s2 = (wu * offsets).sum(axis=1)
    if values.ndim == 2:
        t0, t1 = weights @ values, wu @ values
        q = weights @ (values * values)
    else:
        t0 = np.einsum("nw,nwc->nc", weights, values)
        t1 = np.einsum("nw,nwc->nc", wu, values)
        q = np.einsum("nw,nwc->nc", weights, values * values)
    det = s0 * s2 - s1 * s1
    line = det > _MIN_RELATIVE_DETERMINANT * s0 * s2
    safe = np.where(line, det, 1.0)[:, None]
    constant = t0 / s0[:, None]
    intercept = np.where(
        line[:, None], (s2[:, None] * t0 - s1[:, None] * t1) / safe, constant
    )
    slope = np.where(
        line[:, None], (s0[:, None] * t1 - s1[:, None] * t0) / safe, 0.0
    )
    # sum w y^2 - beta^T X^T W y, the normal-equation form of the residual.
    residual = q - intercept * t0 - slope * t1
    return intercept, slope, s0, np.maximum(residual, 0.0)


def _offsets(sample_times, query_times, queries, lo, hi, bandwidth):
    return (
        sample_times[None, lo:hi] - query_times[queries][:, None]
    ) / bandwidth


def local_linear_mean_variance(sample_times, samples, query_times, bandwidth):
    """Local-linear mean and variance of aligned samples.

    With the Parzen weights w(t', t) = K((t - t') / h) of Eq. 8, at every
    query time t' the line a + b (t - t') minimising

        sum_d sum_t w(t', t) (l(t, d) - a - b (t - t'))^2

    gives the mean mu(t') = a, and the variance is Eq. 9 over the residuals
    of that line:

        sigma^2(t') = sum_d sum_t w(t', t) (l(t, d) - a - b (t - t'))^2
                      / sum_d sum_t w(t', t).

    Computed per dimension (diagonal covariance), in closed form from the
    kernel moments. Where the window holds a single sample time the line
    is undetermined and the fit is the Parzen one (Eq. 7-9 with the mean
    of the query's own time).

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
    num_demos, _, dim = samples.shape
    # Every demonstration shares the time axis, so the sum over d splits
    # into the per-time spread about the demonstrations' mean m(t) and D
    # times the line's residual of m(t): the line is fitted to m(t) alone.
    # m is centred on its overall mean so the normal-equation residual
    # subtracts numbers of the size of the motion, not of the coordinates.
    per_time = samples.mean(axis=0)
    centre = per_time.mean(axis=0)
    per_time = per_time - centre
    spread = ((samples - per_time - centre) ** 2).sum(axis=0)
    mean = np.empty((query_times.shape[0], dim))
    variance = np.empty((query_times.shape[0], dim))
    for queries, lo, hi, weights in kernel_weight_blocks(
        sample_times, query_times, bandwidth
    ):
        offsets = _offsets(
            sample_times, query_times, queries, lo, hi, bandwidth
        )
        intercept, _, s0, residual = _line_fits(
            weights, offsets, per_time[lo:hi]
        )
        mean[queries] = intercept + centre
        variance[queries] = (
            weights @ spread[lo:hi] / num_demos + residual
        ) / s0[:, None]
    return mean, variance


def local_linear_rotation_mean_variance(times, rotations, grid, bandwidth):
    """Local-linear mean and variance of aligned rotations on SO(3).

    At every query time t', in the tangent space at the Parzen (Karcher)
    mean M(t') (`parzen.kernel_mean_rotations`), each sample is
    delta(t, d) = log(R(t, d) M(t')^T) (left perturbation, axes of the
    reference frame). The local-linear fit of `local_linear_mean_variance`
    to those vectors gives the intercept a and

        mu(t') = exp(a) M(t'),
        sigma_a^2(t') = Eq. 9 over the residuals of that line, per axis.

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
    num_demos = rotations.shape[0]
    bases = kernel_mean_rotations(times, rotations, grid, bandwidth)
    means = np.empty_like(bases)
    variances = np.empty((grid.shape[0], 3))
    for queries, lo, hi, weights in kernel_weight_blocks(
        times, grid, bandwidth
    ):
        offsets = _offsets(times, grid, queries, lo, hi, bandwidth)
        base_inverse = np.swapaxes(bases[queries], -1, -2)
        # (n, W, D, 3): every sample of the window in each query's tangent.
        delta = log_map(
            np.swapaxes(rotations[:, lo:hi], 0, 1)[None]
            @ base_inverse[:, None, None]
        )
        per_time = delta.mean(axis=2)
        spread = ((delta - per_time[:, :, None]) ** 2).sum(axis=2)
        intercept, _, s0, residual = _line_fits(weights, offsets, per_time)
        means[queries] = exp_map(intercept) @ bases[queries]
        spread_sum = np.einsum("nw,nwc->nc", weights, spread)
        variances[queries] = (spread_sum / num_demos + residual) / s0[:, None]
    return means, variances
