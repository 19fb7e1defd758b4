"""Rotations in 3-D: quaternions, the exponential map of SO(3), geodesic
interpolation, and the kernel-weighted mean and variance of rotations that
the orientation tracks are learned with (`parzen.
parzen_rotation_mean_variance` applies them over time, Eq. 7-9 on SO(3)).

Conventions (every function of this module):

- A quaternion is (w, x, y, z), w the scalar part. Quaternions are
  normalised on input; on output they are unit and have w >= 0.
- A rotation vector (3,) is axis times angle, radians; `exp_map` turns it
  into a rotation matrix, `log_map` back (angle in [0, pi]).
- Tangent space: LEFT perturbation. A rotation R near a reference R_mean is
  written R = exp(delta) R_mean, so delta = log(R R_mean^T) is expressed in
  the axes of the frame the rotations are measured in (the world, or the
  object's frame), not in the rotating body's own axes. The variance of a
  rotation track is per axis of that frame: demonstrations that keep the
  tool upright but turn it freely about the vertical show as a loose z axis
  and tight x and y axes of the "world" track. Because delta is in the
  fixed frame's axes whatever R_mean is, deviations taken at different
  means can be averaged together (as Eq. 9 does over time).

Everything is vectorised over leading axes ("...").
"""

import math

import numpy as np

#: The Karcher mean stops when its step is below this, radians.
MEAN_TOLERANCE = 1e-10
#: ... or after this many iterations.
MEAN_MAX_ITERATIONS = 20

# Below this angle (rad) the exponential and logarithm use their Taylor
# series (the closed forms divide by the angle).
_SMALL_ANGLE = 1e-6
# Quaternions whose norm is this close to 1 count as unit already.
_UNIT_TOLERANCE = 1e-14


def quaternion_to_matrix(quaternions):
    """Rotation matrices of quaternions (w, x, y, z), normalised here.

    Args:
        quaternions: Shape (..., 4), non-zero.

    Returns:
        Shape (..., 3, 3).
    """
    q = np.asarray(quaternions, dtype=np.float64)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    w, x, y, z = np.moveaxis(q, -1, 0)
    out = np.empty(q.shape[:-1] + (3, 3))
    out[..., 0, 0] = 1 - 2 * (y * y + z * z)
    out[..., 0, 1] = 2 * (x * y - z * w)
    out[..., 0, 2] = 2 * (x * z + y * w)
    out[..., 1, 0] = 2 * (x * y + z * w)
    out[..., 1, 1] = 1 - 2 * (x * x + z * z)
    out[..., 1, 2] = 2 * (y * z - x * w)
    out[..., 2, 0] = 2 * (x * z - y * w)
    out[..., 2, 1] = 2 * (y * z + x * w)
    out[..., 2, 2] = 1 - 2 * (x * x + y * y)
    return out


def matrix_to_quaternion(rotations):
    """Unit quaternions (w, x, y, z), w >= 0, of rotation matrices.

    Shepperd's method: of the four algebraically equivalent formulas the
    one with the largest square root is used, so it is accurate for every
    rotation (also near pi, where the trace formula loses all digits).

    Args:
        rotations: Shape (..., 3, 3), rotation matrices.

    Returns:
        Shape (..., 4).
    """
    m = np.asarray(rotations, dtype=np.float64)
    if m.shape == (3, 3):  # one matrix (a solver's step): floats are faster
        return _one_matrix_to_quaternion(m.tolist())
    m00, m11, m22 = m[..., 0, 0], m[..., 1, 1], m[..., 2, 2]
    # 4 q_i^2 for i = w, x, y, z.
    squares = np.stack(
        [
            1 + m00 + m11 + m22,
            1 + m00 - m11 - m22,
            1 - m00 + m11 - m22,
            1 - m00 - m11 + m22,
        ],
        axis=-1,
    )
    best = np.argmax(squares, axis=-1)
    # Per candidate: 4 q_best q_j for j = w, x, y, z.
    zyx = m[..., 2, 1] - m[..., 1, 2]
    xzy = m[..., 0, 2] - m[..., 2, 0]
    yxz = m[..., 1, 0] - m[..., 0, 1]
    xy = m[..., 0, 1] + m[..., 1, 0]
    xz = m[..., 0, 2] + m[..., 2, 0]
    yz = m[..., 1, 2] + m[..., 2, 1]
    candidates = np.stack(
        [
            np.stack([squares[..., 0], zyx, xzy, yxz], axis=-1),
            np.stack([zyx, squares[..., 1], xy, xz], axis=-1),
            np.stack([xzy, xy, squares[..., 2], yz], axis=-1),
            np.stack([yxz, xz, yz, squares[..., 3]], axis=-1),
        ],
        axis=-2,
    )
    q = np.take_along_axis(candidates, best[..., None, None], axis=-2)[
        ..., 0, :
    ]
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    return np.where(q[..., :1] < 0, -q, q)


def _one_matrix_to_quaternion(m):
    """`matrix_to_quaternion` of one matrix (nested lists), the same
    formulas in Python floats."""
    (m00, m01, m02), (m10, m11, m12), (m20, m21, m22) = m
    squares = (
        1 + m00 + m11 + m22,
        1 + m00 - m11 - m22,
        1 - m00 + m11 - m22,
        1 - m00 - m11 + m22,
    )
    zyx, xzy, yxz = m21 - m12, m02 - m20, m10 - m01
    xy, xz, yz = m01 + m10, m02 + m20, m12 + m21
    best = max(range(4), key=squares.__getitem__)
    q = (
        (squares[0], zyx, xzy, yxz),
        (zyx, squares[1], xy, xz),
        (xzy, xy, squares[2], yz),
        (yxz, xz, yz, squares[3]),
    )[best]
    norm = math.sqrt(sum(c * c for c in q))
    sign = -1.0 if q[0] < 0 else 1.0
    return np.array([sign * c / norm for c in q])


def unit_quaternions(quaternions):
    """Quaternions divided by their norms.

    Quaternions already of unit norm to rounding (within 1e-14) are
    returned bit for bit, so normalising twice (a file saved and loaded)
    changes nothing.

    Args:
        quaternions: Shape (..., 4), non-zero.

    Returns:
        Shape (..., 4), a new array.
    """
    q = np.array(quaternions, dtype=np.float64)
    norms = np.linalg.norm(q, axis=-1, keepdims=True)
    return np.where(np.abs(norms - 1.0) > _UNIT_TOLERANCE, q / norms, q)


def canonical_quaternions(quaternions):
    """Quaternions normalised to unit length (`unit_quaternions`) with
    w >= 0.

    Args:
        quaternions: Shape (..., 4), non-zero.

    Returns:
        Shape (..., 4): the same rotations.
    """
    q = unit_quaternions(quaternions)
    return np.where(q[..., :1] < 0, -q, q)


def _skew(v):
    out = np.zeros(v.shape[:-1] + (3, 3))
    out[..., 0, 1], out[..., 0, 2] = -v[..., 2], v[..., 1]
    out[..., 1, 0], out[..., 1, 2] = v[..., 2], -v[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -v[..., 1], v[..., 0]
    return out


def exp_map(rotation_vectors):
    """Rotation matrices of rotation vectors (Rodrigues' formula).

    Args:
        rotation_vectors: Shape (..., 3), axis times angle, radians.

    Returns:
        Shape (..., 3, 3). Near 0 the coefficients use their Taylor series.
    """
    v = np.asarray(rotation_vectors, dtype=np.float64)
    theta_sq = np.einsum("...i,...i->...", v, v)
    theta = np.sqrt(theta_sq)
    small = theta < _SMALL_ANGLE
    safe = np.where(small, 1.0, theta)
    a = np.where(small, 1.0 - theta_sq / 6.0, np.sin(safe) / safe)
    b = np.where(
        small, 0.5 - theta_sq / 24.0, (1.0 - np.cos(safe)) / (safe * safe)
    )
    k = _skew(v)
    return (
        np.eye(3)
        + a[..., None, None] * k
        + b[..., None, None] * np.einsum("...ij,...jk->...ik", k, k)
    )


def quaternion_log(quaternions):
    """Rotation vectors of quaternions (w, x, y, z) (normalised here).

    The angle is 2 atan2(|v|, |w|), in [0, pi]: accurate near 0 and near pi.

    Args:
        quaternions: Shape (..., 4), non-zero.

    Returns:
        Shape (..., 3), radians.
    """
    if np.shape(quaternions) == (4,):  # one (a solver's step)
        return _one_quaternion_log(np.asarray(quaternions, float).tolist())
    q = canonical_quaternions(quaternions)
    w, v = q[..., 0], q[..., 1:]
    s = np.linalg.norm(v, axis=-1)
    small = s < _SMALL_ANGLE
    safe = np.where(small, 1.0, s)
    near_one = np.where(small, w, 1.0)  # w ~ 1 where s is small
    # angle / s = 2 atan2(s, w) / s; for small s, 2 / w (1 - s^2 / (3 w^2)).
    ratio = np.where(
        small,
        2.0 / near_one * (1.0 - s * s / (3.0 * near_one * near_one)),
        2.0 * np.arctan2(s, w) / safe,
    )
    return ratio[..., None] * v


def _one_quaternion_log(q):
    """`quaternion_log` of one quaternion (a list), the same formulas in
    Python floats."""
    norm = math.sqrt(sum(c * c for c in q))
    if abs(norm - 1.0) > _UNIT_TOLERANCE:
        q = [c / norm for c in q]
    if q[0] < 0:
        q = [-c for c in q]
    w, v = q[0], q[1:]
    s = math.sqrt(sum(c * c for c in v))
    if s < _SMALL_ANGLE:
        ratio = 2.0 / w * (1.0 - s * s / (3.0 * w * w))
    else:
        ratio = 2.0 * math.atan2(s, w) / s
    return np.array([ratio * c for c in v])


def log_map(rotations):
    """Rotation vectors of rotation matrices, angle in [0, pi].

    Through the quaternion (`matrix_to_quaternion`, `quaternion_log`), so it
    is accurate near 0 and near pi (at exactly pi the axis's sign is
    arbitrary).

    Args:
        rotations: Shape (..., 3, 3).

    Returns:
        Shape (..., 3), radians.
    """
    return quaternion_log(matrix_to_quaternion(rotations))


def geodesic_angle(rotations_a, rotations_b):
    """Angle of the rotation from `rotations_a` to `rotations_b`.

    Args:
        rotations_a: Shape (..., 3, 3).
        rotations_b: Shape (..., 3, 3), broadcast against `rotations_a`.

    Returns:
        Shape (...), radians in [0, pi].
    """
    a, b = np.asarray(rotations_a), np.asarray(rotations_b)
    relative = np.einsum("...ji,...jk->...ik", a, b)  # A^T B
    return np.linalg.norm(log_map(relative), axis=-1)


def project_to_rotation(matrices):
    """The nearest rotation (Frobenius norm) to each 3x3 matrix, by SVD.

    Args:
        matrices: Shape (..., 3, 3), for instance a weighted sum of
            rotations (then this is their chordal mean).

    Returns:
        Shape (..., 3, 3): U diag(1, 1, det(U V^T)) V^T.
    """
    u, _, vt = np.linalg.svd(np.asarray(matrices, dtype=np.float64))
    det = np.linalg.det(u @ vt)
    u[..., :, 2] *= det[..., None]
    return u @ vt


def interpolate_rotations(times, rotations, new_times):
    """Rotations sampled at `times`, interpolated at `new_times` by slerp.

    Between neighbouring samples R_k, R_{k+1} the rotation is
    exp(s log(R_{k+1} R_k^T)) R_k with s the fraction of the interval (the
    geodesic, the same as quaternion slerp); outside [times[0], times[-1]]
    it is held at the first or last sample.

    Args:
        times: Shape (T,), seconds, strictly increasing, T >= 1.
        rotations: Shape (T, 3, 3).
        new_times: Shape (N,), seconds.

    Returns:
        Shape (N, 3, 3).
    """
    times = np.asarray(times, dtype=np.float64)
    rotations = np.asarray(rotations, dtype=np.float64)
    new_times = np.asarray(new_times, dtype=np.float64)
    if times.shape[0] == 1:
        return np.repeat(rotations, new_times.shape[0], axis=0)
    k = np.clip(np.searchsorted(times, new_times, side="right") - 1, 0, None)
    k = np.minimum(k, times.shape[0] - 2)
    s = np.clip((new_times - times[k]) / (times[k + 1] - times[k]), 0.0, 1.0)
    steps = log_map(rotations[1:] @ np.swapaxes(rotations[:-1], -1, -2))
    return exp_map(s[:, None] * steps[k]) @ rotations[k]


def quaternion_multiply(a, b):
    """Hamilton products a b of quaternions (w, x, y, z).

    The rotation of a b is R(a) R(b).

    Args:
        a: Shape (..., 4).
        b: Shape (..., 4), broadcast against `a`.

    Returns:
        The broadcast shape (..., 4) (not normalised, sign as computed).
    """
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    aw, ax, ay, az = (a[..., i] for i in range(4))
    bw, bx, by, bz = (b[..., i] for i in range(4))
    return np.stack(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ],
        axis=-1,
    )


def quaternion_exp(rotation_vectors):
    """Unit quaternions of rotation vectors: (cos(a / 2), sin(a / 2) u).

    Args:
        rotation_vectors: Shape (..., 3), axis u times angle a, radians.

    Returns:
        Shape (..., 4) (w < 0 for angles above pi).
    """
    v = np.asarray(rotation_vectors, dtype=np.float64)
    theta_sq = np.einsum("...i,...i->...", v, v)
    half = 0.5 * np.sqrt(theta_sq)
    small = half < 0.5 * _SMALL_ANGLE
    safe = np.where(small, 1.0, half)
    # sin(a / 2) / a
    ratio = np.where(small, 0.5 - theta_sq / 48.0, 0.5 * np.sin(safe) / safe)
    return np.concatenate([np.cos(half)[..., None], ratio[..., None] * v], -1)


def _karcher_means(quaternions, weights, start):
    """Iterated tangent-space means of many weightings at once.

    Args:
        quaternions: Shape (n, 4), the rotations, unit.
        weights: Shape (K, n), >= 0, each row with a positive sum.
        start: Shape (K, 4), the first guesses, unit.

    Returns:
        Shape (K, 4), unit, w >= 0.
    """
    weights = weights / weights.sum(axis=1, keepdims=True)
    means = start
    conjugate = np.array([1.0, -1.0, -1.0, -1.0])
    for _ in range(MEAN_MAX_ITERATIONS):
        # delta[k, i] = log(R_i M_k^T), in the reference frame's axes.
        delta = quaternion_log(
            quaternion_multiply(quaternions[None], (means * conjugate)[:, None])
        )
        step = np.einsum("kn,kni->ki", weights, delta)
        means = canonical_quaternions(
            quaternion_multiply(quaternion_exp(step), means)
        )
        if np.max(np.linalg.norm(step, axis=1)) < MEAN_TOLERANCE:
            break
    return means


def weighted_mean_rotations(rotations, weights):
    """Kernel-weighted means on SO(3) of one set of rotations, many
    weightings at once.

    Row k of the result is the Karcher mean of `rotations` with the weights
    `weights[k]`: the rotation M with sum_i w_i log(R_i M^T) = 0, found by
    iterating M <- exp(sum_i w_i log(R_i M^T) / sum_i w_i) M (in
    quaternions) from the weighted chordal mean (the projection of
    sum_i w_i R_i onto SO(3), `project_to_rotation`), until every step is
    below `MEAN_TOLERANCE` rad or after `MEAN_MAX_ITERATIONS` iterations.
    For rotations about one common axis it is the rotation by the weighted
    mean angle (for a spread below pi).

    Args:
        rotations: Shape (n, 3, 3), n >= 1.
        weights: Shape (K, n), >= 0, each row with a positive sum.

    Returns:
        Shape (K, 3, 3).
    """
    rotations = np.asarray(rotations, dtype=np.float64)
    weights = np.asarray(weights, dtype=np.float64)
    start = project_to_rotation(np.einsum("kn,nij->kij", weights, rotations))
    means = _karcher_means(
        matrix_to_quaternion(rotations),
        weights,
        matrix_to_quaternion(start),
    )
    return quaternion_to_matrix(means)


def weighted_mean_rotation(rotations, weights=None):
    """Kernel-weighted mean of rotations on SO(3) (the Karcher mean).

    See `weighted_mean_rotations`.

    Args:
        rotations: Shape (n, 3, 3), n >= 1.
        weights: Shape (n,), >= 0 with a positive sum, or None for equal
            weights.

    Returns:
        Shape (3, 3).
    """
    rotations = np.asarray(rotations, dtype=np.float64)
    if weights is None:
        weights = np.ones(rotations.shape[0])
    weights = np.asarray(weights, dtype=np.float64)
    return weighted_mean_rotations(rotations, weights[None])[0]
