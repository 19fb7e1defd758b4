"""Local polynomial kernel regression: the Parzen weights of Eq. 8 in a
weighted straight-line (degree 1) or parabola (degree 2) fit at every
query time, of vectors and of rotations on SO(3).

The Parzen mean of Eq. 7 is a locally *constant* fit. Where the window is
one-sided, at the two ends of the time axis, it averages only samples
before (or after) the query, and a motion that is still moving there is
estimated about velocity x h behind where every demonstration actually
ends. A weighted line through the same samples has no such lag: its
intercept is exact for any linear trend, at the ends included, and in the
interior it equals the Parzen mean to first order (for evenly spaced
samples the slope term cancels). The variance is a line fitted the same
way to the squared residuals about the mean, so demonstrations that agree
at their end, while moving, have no spread there.

What a line leaves is the curvature bias that every kernel smoother of
width h has, about h^2 f''/2: in the interior it rounds the path as the
Parzen mean does, and at an end it is -0.4 h^2 f'' for a one-sided
Gaussian window, so a hand decelerating into its goal is estimated a
little past it. A parabola (degree 2) removes that term too, at the cost
of a larger variance of the estimate where the samples are noisy; the
variance's own fit stays a line (a parabola there follows the noise of
the squared residuals). `learning.ESTIMATORS` names both.
"""

import numpy as np

from drake_imitation.core.parzen import (
    checked_rotations,
    checked_samples,
    kernel_mean_rotations,
    kernel_weight_blocks,
)
from drake_imitation.core.rotations import exp_map, log_map

# Below this ratio of the moment matrix's determinant to the product of
# its diagonal (1 for orthogonal powers, 0 for dependent ones), the window
# holds (numerically) too few sample times for a polynomial of the degree
# asked: there the fit drops a degree, down to the constant one of Eq. 7-9.
_MIN_DETERMINANT_RATIO = 1e-9


# The degree of the variance's fit, whatever the mean's.
_VARIANCE_DEGREE = 1


def _window_intercepts(weights, offsets, values, degree):
    """Weighted least-squares polynomials y ~ a + b u + c u^2 ... of
    `degree`, one per row of weights; their intercepts a.

    Args:
        weights: Shape (n, W), >= 0, each row with a positive sum.
        offsets: Shape (n, W), u: sample time minus query time, in
            bandwidths.
        values: Shape (W, c) (shared by every row) or (n, W, c).
        degree: 0 (the weighted mean), 1 (a line) or 2.

    Returns:
        The intercepts a, shape (n, c).
    """
    powers = offsets[..., None] ** np.arange(degree + 1)  # (n, W, p)
    weighted = np.swapaxes(weights[..., None] * powers, 1, 2)  # (n, p, W)
    moments = weighted @ powers  # (n, p, p)
    right = weighted @ values  # (n, p, c), values shared or per row
    if degree == 0:
        return right[:, 0] / moments[:, 0]
    diagonal = np.prod(np.diagonal(moments, axis1=1, axis2=2), axis=1)
    solvable = np.linalg.det(moments) > _MIN_DETERMINANT_RATIO * diagonal
    intercepts = np.empty((weights.shape[0], right.shape[2]))
    safe = np.where(solvable[:, None, None], moments, np.eye(degree + 1))
    intercepts[:] = np.linalg.solve(safe, right)[:, 0]
    if not solvable.all():
        rows = ~solvable
        intercepts[rows] = _window_intercepts(
            weights[rows],
            offsets[rows],
            values if values.ndim == 2 else values[rows],
            degree - 1,
        )
    return intercepts


def _offsets(sample_times, query_times, queries, lo, hi, bandwidth):
    return (
        sample_times[None, lo:hi] - query_times[queries][:, None]
    ) / bandwidth


def polynomial_intercepts(sample_times, values, query_times, bandwidth, degree):
    """The intercepts a(t') of the weighted polynomials a + b (t - t') + ...
    of `degree` fitted to values(t) with the Parzen weights w(t', t) of
    Eq. 8.

    Args:
        sample_times: Shape (T,), seconds, strictly increasing.
        values: Shape (T, c).
        query_times: Shape (K,), seconds.
        bandwidth: h, seconds, > 0.
        degree: 1 (a line) or 2 (a parabola).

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
            weights, offsets, values[lo:hi], degree
        )
    return intercepts + centre


def local_polynomial_mean_variance(
    sample_times, samples, query_times, bandwidth, degree=1
):
    """Local-linear (or local-quadratic) mean and variance of aligned
    samples.

    Eq. 7 and Eq. 9 are kernel-weighted averages, locally constant fits.
    Here each is a local polynomial fit instead: with the Parzen weights
    w(t', t) = K((t - t') / h) of Eq. 8, at every query time t' the
    polynomial a + b (t - t') (+ c (t - t')^2 for degree 2) minimising

        sum_d sum_t w(t', t) (y(t, d) - a - b (t - t') - ...)^2

    has the intercept a = mu(t') for y = l, the samples (the mean). The
    variance sigma^2(t') is the intercept of the same fit, always a line
    (degree 1), to y = (l(t, d) - mu(t))^2, the squared residuals about
    the mean at each sample's own time as in Eq. 9: a line has no lag at
    the ends, and a parabola would follow the noise of squared residuals
    (the local-linear variance function of Fan and Yao, 1998). A negative
    intercept, possible where the spread falls to zero at an end, is 0.
    Computed per dimension (diagonal covariance), from the kernel
    moments. Where the window holds too few sample times for the
    degree the fit drops a degree, down to the constant one of Eq. 7-9.

    Args:
        sample_times: Shape (T,), seconds, strictly increasing (the common,
            aligned time axis of the demonstrations).
        samples: Shape (D, T, d): D demonstrations, d dimensions.
        query_times: Shape (K,), seconds, the times t' to evaluate at.
        bandwidth: Kernel width h, seconds, > 0.
        degree: 1 (local-linear) or 2 (local-quadratic).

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
    at_samples = polynomial_intercepts(
        sample_times, per_time, sample_times, bandwidth, degree
    )
    squares = ((samples - at_samples) ** 2).mean(axis=0)
    if degree == _VARIANCE_DEGREE:  # one kernel pass for both
        fits = polynomial_intercepts(
            sample_times,
            np.concatenate([per_time, squares], axis=1),
            query_times,
            bandwidth,
            degree,
        )
        mean, variance = fits[:, :dim], fits[:, dim:]
    else:
        mean = polynomial_intercepts(
            sample_times, per_time, query_times, bandwidth, degree
        )
        variance = polynomial_intercepts(
            sample_times, squares, query_times, bandwidth, _VARIANCE_DEGREE
        )
    return mean, np.maximum(variance, 0.0)


def _rotation_intercepts(times, rotations, query_times, bandwidth, degree):
    """The local polynomial mean rotations at the query times: the
    intercept of the weighted fit in the tangent space at the Parzen
    mean."""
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
            exp_map(_window_intercepts(weights, offsets, delta, degree))
            @ (bases[queries])
        )
    return means


def local_polynomial_rotation_mean_variance(
    times, rotations, grid, bandwidth, degree=1
):
    """Local-linear (or local-quadratic) mean and variance of aligned
    rotations on SO(3).

    At every query time t', in the tangent space at the Parzen (Karcher)
    mean M(t') (`parzen.kernel_mean_rotations`), each sample is
    delta(t, d) = log(R(t, d) M(t')^T) (left perturbation, axes of the
    reference frame); the intercept a of the weighted polynomial fitted to
    them as in `local_polynomial_mean_variance` gives mu(t') =
    exp(a) M(t'). The variance is the intercept of the line (degree 1, as
    in `local_polynomial_mean_variance`) fitted to the squared residuals
    log(R(t, d) mu(t)^T)^2 per axis, about the mean at each sample's own
    time (Eq. 9; a negative intercept is 0).

    Args:
        times: Shape (T,), seconds, strictly increasing (the common,
            aligned time axis of the demonstrations).
        rotations: Shape (D, T, 3, 3): D demonstrations' rotation matrices.
        grid: Shape (K,), seconds, the times t' to evaluate at.
        bandwidth: Kernel width h, seconds, > 0.
        degree: 1 (local-linear) or 2 (local-quadratic).

    Returns:
        (means, variances): shape (K, 3, 3) rotations and (K, 3) rad^2.

    Raises:
        ImitationError: Shapes disagree, a value is not finite, the times
            do not increase, or bandwidth <= 0.
    """
    times, rotations, grid, bandwidth = checked_rotations(
        times, rotations, grid, bandwidth
    )
    at_samples = _rotation_intercepts(
        times, rotations, times, bandwidth, degree
    )
    residuals = log_map(rotations @ np.swapaxes(at_samples, -1, -2)[None])
    squares = (residuals * residuals).mean(axis=0)
    variances = polynomial_intercepts(
        times, squares, grid, bandwidth, _VARIANCE_DEGREE
    )
    means = _rotation_intercepts(times, rotations, grid, bandwidth, degree)
    return means, np.maximum(variances, 0.0)
