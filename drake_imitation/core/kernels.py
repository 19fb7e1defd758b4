"""Every numba-compiled function of the package, in one module.

The formulas that run at every controller update (1 kHz) are compiled:
the incremental step of Eq. 11-16 with the distance constraints
(`incremental_step`, which calls `mapped_information`,
`distance_information_arrays` and `cholesky_solve`), the learned table's
row at a time (`interpolate_row`, `interpolate_row_into`), the objects'
frames of the orientation tracks (`quaternion_matrices`,
`select_frames`), Eq. 18's Gaussians (`distance_gaussian_arrays`), the
obstacle source's choice and arrays of constraints (`closest_in_reach`,
`constraint_arrays`) and the whole-body distance gradients
(`gradients_along_normals`). On 3 x 7 arrays numpy's per-call overhead
was most of each update. So it was in the marker tracker's every frame
(`core.capture`): a pose's reprojection error and covariance
(`pinhole_rms`, `pose_covariance`) and the edge refinement's sample
points (`edge_samples`), each the same arithmetic as the numpy or OpenCV
code it replaced (the sample points to the last bit); and, with numbers
of their own, every marker's two IPPE poses and all a detection reports
of them (`ippe_square`, `marker_estimates`, in place of OpenCV's
solvePnPGeneric: the same closed form, within 1e-10), a compound fit's
Levenberg-Marquardt (`lm_pose`, in place of OpenCV's solvePnPRefineLM:
the same minimum, converged further) and the Kalman filters' steps
(`kalman_predict`, `kalman_update`). The functions that take any
array-like (`fusion.task_information`, `obstacles.distance_gaussians`,
`PlantKinematics.distance_gradients`, ...) wrap these.

They live together because numba's on-disk cache of a compiled function
is checked against its own file only: a compiled function calling one of
another module would keep running that function's old code after an edit.

Nothing is compiled at import. numba compiles each function at its first
call (some 12-17 s of CPU for `warmup`'s and 35 s for `warmup_capture`'s
on a new checkout or after an edit of this file, then well under a second
from its cache in `__pycache__` or `NUMBA_CACHE_DIR`). `warmup()`
compiles ahead the functions a simulation runs, and `warmup_capture()`
the marker tracker's, for the array types the package passes, so that
no timed run (a simulation, the planner's budget, the bench) times the
compiler: `simulate` and `bench` call them first (`simulate` the
tracker's only for a scenario that captures with markers or video).

numba's build time grows with the code it generates, and a compiled
function that calls another builds the callee's code again inside its
own: so small loops stand here where numpy array expressions would read
shorter (the same operations in the same order, so the same numbers),
and the triangular solves are written out rather than np.linalg's LU
solves, which took numba some 5 s each to build.
"""

import collections

import numpy as np
from numba import njit

SOLVED, SINGULAR, NOT_FINITE = 0, 1, 2  # what the compiled solves return


@njit(cache=True, error_model="numpy")
def _all_finite(a):
    """np.isfinite(a).all() of a float array, without the boolean array
    (a loop: numba builds it faster than the ufunc and its reduction)."""
    for x in a.flat:
        if not np.isfinite(x):
            return False
    return True


@njit(cache=True, error_model="numpy")
def mapped_information(J, P, w, damping, singular_value_floor):
    """`task_information` on arrays: J (k, m), P (k, k), w (k,) (compiled;
    the controller's step calls it)."""
    # A^+ = U diag((s^2 + lambda^2)/s) V^T = N J with N = U diag(1 +
    # lambda^2 / s^2) U^T, and (s^2, U) the eigen-decomposition of the small
    # J J^T: cheaper than an SVD of J. Squared singular values below floor^2
    # are raised to it, so a singular J stays finite.
    eigenvalues, U = np.linalg.eigh(J @ J.T)
    scaled = np.empty(U.shape)  # U * (1 + lambda^2 / max(s^2, floor^2))
    for j in range(len(eigenvalues)):
        scale = 1.0 + damping**2 / max(eigenvalues[j], singular_value_floor**2)
        for i in range(len(eigenvalues)):
            scaled[i, j] = U[i, j] * scale
    NJ = (scaled @ U.T) @ J  # A^+
    return NJ.T @ (P @ NJ), NJ.T @ w


@njit(cache=True, error_model="numpy")
def distance_information_arrays(
    g, displacements, variances, damping, singular_value_floor
):
    """`distance_information` on arrays (compiled; the controller's step
    calls it)."""
    # Each row's squared norm summed in a loop: the same additions in the
    # same order as (g * g).sum(axis=1), whose compiled form alone took
    # numba some 2 s to build.
    squared = np.empty(len(g))
    for i in range(len(g)):
        total = 0.0
        for j in range(g.shape[1]):
            total += g[i, j] * g[i, j]
        squared[i] = total
    weighted = np.empty((len(g), g.shape[1]))  # (weight * c)[:, None] * g
    weighted_pushes = np.empty(len(g))  # weight * displacements
    for i in range(len(g)):
        c = 1.0 + damping**2 / max(squared[i], singular_value_floor**2)
        weight = c / variances[i]
        for j in range(g.shape[1]):
            weighted[i, j] = (weight * c) * g[i, j]
        weighted_pushes[i] = weight * displacements[i]
    return g.T @ weighted, g.T @ weighted_pushes


@njit(cache=True, error_model="numpy")
def cholesky_solve(information, eta, covariance):
    """`solve_information` on arrays (compiled; the step calls it): (mean,
    Lambda^-1 or a (0, 0) array, SOLVED, SINGULAR if Lambda is not positive
    definite, or NOT_FINITE). Lambda's lower triangle is read: it is
    symmetric."""
    m = len(eta)
    if not (_all_finite(information) and _all_finite(eta)):
        return np.zeros(m), np.zeros((0, 0)), NOT_FINITE
    try:
        L = np.linalg.cholesky(information)
    except Exception:  # not positive definite
        return np.zeros(m), np.zeros((0, 0)), SINGULAR
    # A Cholesky factor of a numerically singular matrix can succeed with a
    # pivot at rounding level: reject a pivot ratio below 1e-7 (condition
    # number above 1e14), where the solution would be rounding noise.
    smallest, largest = np.inf, -np.inf  # of the pivots, np.diag(L)
    for i in range(m):
        smallest, largest = min(smallest, L[i, i]), max(largest, L[i, i])
    if smallest <= 1e-7 * largest:
        return np.zeros(m), np.zeros((0, 0)), SINGULAR
    # L L^T mean = eta by forward then back substitution, and L^-1 by
    # forward substitution on the identity: written out, since numba
    # builds np.linalg.solve and inv (LU factorisations with pivoting,
    # which a triangular factor does not need) in some 5 s each.
    y = np.empty(m)
    for i in range(m):
        total = eta[i]
        for j in range(i):
            total -= L[i, j] * y[j]
        y[i] = total / L[i, i]
    mean = np.empty(m)
    for i in range(m - 1, -1, -1):
        total = y[i]
        for j in range(i + 1, m):
            total -= L[j, i] * mean[j]
        mean[i] = total / L[i, i]
    if not covariance:
        return mean, np.zeros((0, 0)), SOLVED
    inverse_factor = np.zeros((m, m))
    for c in range(m):
        inverse_factor[c, c] = 1.0 / L[c, c]
        for i in range(c + 1, m):
            total = 0.0
            for j in range(c, i):
                total -= L[i, j] * inverse_factor[j, c]
            inverse_factor[i, c] = total / L[i, i]
    covariance_matrix = np.empty((m, m))  # L^-T L^-1, L^-1 lower
    for i in range(m):
        for j in range(i + 1):
            total = 0.0
            for k in range(i, m):
                total += inverse_factor[k, i] * inverse_factor[k, j]
            covariance_matrix[i, j] = covariance_matrix[j, i] = total
    return mean, covariance_matrix, SOLVED


# The compiled step's inputs, grouped and named (numba takes namedtuples
# of arrays as typed structures).
Learned = collections.namedtuple(
    "Learned",
    [
        "relation_means",
        "relation_variances",
        "joint_means",
        "joint_variances",
        "orientation_means",
        "orientation_variances",
    ],
)
Learned.__doc__ = """The learned Gaussians at one time: (n, 3) relation means
and variances, (m,) joint means and variances ((0,) without joint
constraints), (k, 4) orientation means as quaternions (w, x, y, z; not
necessarily unit: rows of a linearly interpolated table) and (k, 3) their
tangent-space variances ((0, 4) and (0, 3) without orientation)."""
Arm = collections.namedtuple(
    "Arm", ["q", "end_effector", "jacobian", "rotation", "angular_jacobian"]
)
Arm.__doc__ = """The arm now: (m,) q, (3,) x_E, (3, m) J, (3, 3) R_WE and
(3, m) angular Jacobian J_w (both unused without orientation tracks)."""
Orientations = collections.namedtuple(
    "Orientations", ["frames", "free", "axes"]
)
Orientations.__doc__ = """What the orientation tracks are relative to: (k,
3, 3) R_WF, the world rotation of each track's frame (identity for "world",
the object's rotation for an object's track); (k,) False for a track whose
object the robot holds (it then constrains nothing); (k, 3) 1.0 for an axis
that constrains, 0.0 for one never tight."""
Prior = collections.namedtuple(
    "Prior", ["task_precision", "task_weighted", "information", "eta"]
)
Prior.__doc__ = """Gaussians already summed, which the relations join: in
task space (3,) precisions and precision-weighted displacements, in joint
space an (m, m) information matrix and its (m,) vector."""
Distances = collections.namedtuple(
    "Distances", ["gradients", "pushes", "variances"]
)
Distances.__doc__ = """The whole-body obstacle constraints: (k, m) distance
gradients, (k,) wanted distance changes, (k,) variances."""
StepSettings = collections.namedtuple(
    "StepSettings",
    [
        "damping",
        "singular_value_floor",
        "rest_precision",
        "joint_constraints",
        "lower",
        "upper",
    ],
)
StepSettings.__doc__ = """A policy's fixed settings: lambda, the mapped
singular-value floor, the rest prior's precision, whether the joint
relation is used, (m,) joint limits."""


@njit(cache=True, error_model="numpy")
def quaternion_matrix(quaternion):
    """(3, 3) rotation of a quaternion (w, x, y, z), normalised first."""
    total = 0.0  # (quaternion * quaternion).sum(), in its order
    for i in range(4):
        total += quaternion[i] * quaternion[i]
    norm = np.sqrt(total)
    w, x = quaternion[0] / norm, quaternion[1] / norm
    y, z = quaternion[2] / norm, quaternion[3] / norm
    R = np.empty((3, 3))
    R[0, 0] = 1 - 2 * (y * y + z * z)
    R[0, 1] = 2 * (x * y - w * z)
    R[0, 2] = 2 * (x * z + w * y)
    R[1, 0] = 2 * (x * y + w * z)
    R[1, 1] = 1 - 2 * (x * x + z * z)
    R[1, 2] = 2 * (y * z - w * x)
    R[2, 0] = 2 * (x * z - w * y)
    R[2, 1] = 2 * (y * z + w * x)
    R[2, 2] = 1 - 2 * (x * x + y * y)
    return R


@njit(cache=True, error_model="numpy")
def quaternion_matrices(quaternions):
    """(n, 3, 3) rotations of (n, 4) quaternions (w, x, y, z), each
    normalised first (the controller reads the objects' at every
    update)."""
    out = np.empty((len(quaternions), 3, 3))
    for i in range(len(quaternions)):
        R = quaternion_matrix(quaternions[i])
        for a in range(3):  # (element by element: see `select_frames`)
            for b in range(3):
                out[i, a, b] = R[a, b]
    return out


@njit(cache=True, error_model="numpy")
def select_frames(rotations, free, tracks, objects_of, frames, track_free):
    """frames[tracks[j]] = rotations[objects_of[j]] and track_free[tracks[j]]
    = free[objects_of[j]], in place: the orientation tracks relative to an
    object take its rotation and whether it is free (the policy's step, at
    every update)."""
    for j in range(len(tracks)):
        for a in range(3):  # (element by element: numba builds an array
            for b in range(3):  # assignment in seconds)
                frames[tracks[j], a, b] = rotations[objects_of[j], a, b]
        track_free[tracks[j]] = free[objects_of[j]]


@njit(cache=True, error_model="numpy")
def rotation_log(R):
    """The rotation vector (3,) of a rotation matrix: axis times angle in
    [0, pi], stable near 0 and near pi."""
    # Scalar arithmetic throughout (numba builds it faster than the same
    # operations on small arrays).
    cosine = min(max((R[0, 0] + R[1, 1] + R[2, 2] - 1.0) / 2.0, -1.0), 1.0)
    angle = np.arccos(cosine)
    s0, s1, s2 = R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]
    if angle < 1e-6:  # sin(angle) ~ angle: the skew part is 2 angle axis
        return np.array([0.5 * s0, 0.5 * s1, 0.5 * s2])
    if angle < np.pi - 1e-3:
        f = angle / (2.0 * np.sin(angle))
        return np.array([f * s0, f * s1, f * s2])
    # Near pi the skew part vanishes: the axis from the symmetric part,
    # B = (R + I) / (1 - cos) = 2 a a^T (1 - cos) + 2 cos I ~ 2 a a^T, its
    # column of the largest diagonal element (the first of equals).
    d = 1.0 - cosine
    j = 0
    for i in (1, 2):
        if (R[i, i] + 1.0) / d > (R[j, j] + 1.0) / d:
            j = i
    norm = np.sqrt(max((R[j, j] + 1.0) / d, 1e-300))
    a0 = ((R[0, j] + (1.0 if j == 0 else 0.0)) / d) / norm
    a1 = ((R[1, j] + (1.0 if j == 1 else 0.0)) / d) / norm
    a2 = ((R[2, j] + (1.0 if j == 2 else 0.0)) / d) / norm
    if (a0 * s0 + a1 * s1) + a2 * s2 < 0.0:
        a0, a1, a2 = -a0, -a1, -a2
    return np.array([angle * a0, angle * a1, angle * a2])


@njit(cache=True, error_model="numpy")
def orientation_arrays(means, variances, frames, free, axes, R_WE, turn_cap):
    """The orientation tracks' Gaussians on the end effector's rotation,
    summed in world axes: (P (3, 3), P e (3,)).

    Track i asks R_WE to become R_WF R_FE (its mean), with variance
    `variances[i]` in the frame F's axes (left perturbation, R = exp(d)
    R_mean). In world axes its error is e = log(R_WF R_FE R_WE^T), of
    which a step asks at most `turn_cap` radians, and its precision
    R_WF diag(axes / variance) R_WF^T."""
    # Scalar loops on 3 x 3 blocks: numpy's temporaries cost more than the
    # arithmetic here (the controller runs this at every update).
    P, w = np.zeros((3, 3)), np.zeros(3)
    G, E = np.empty((3, 3)), np.empty((3, 3))
    for i in range(len(means)):
        if not free[i]:
            continue
        F = frames[i]
        qw, qx, qy, qz = means[i]
        norm = 1.0 / (qw * qw + qx * qx + qy * qy + qz * qz)
        # G = R_WF R_FE, the target; E = G R_WE^T.
        R00 = 1.0 - 2.0 * (qy * qy + qz * qz) * norm
        R01 = 2.0 * (qx * qy - qw * qz) * norm
        R02 = 2.0 * (qx * qz + qw * qy) * norm
        R10 = 2.0 * (qx * qy + qw * qz) * norm
        R11 = 1.0 - 2.0 * (qx * qx + qz * qz) * norm
        R12 = 2.0 * (qy * qz - qw * qx) * norm
        R20 = 2.0 * (qx * qz - qw * qy) * norm
        R21 = 2.0 * (qy * qz + qw * qx) * norm
        R22 = 1.0 - 2.0 * (qx * qx + qy * qy) * norm
        for a in range(3):
            G[a, 0] = F[a, 0] * R00 + F[a, 1] * R10 + F[a, 2] * R20
            G[a, 1] = F[a, 0] * R01 + F[a, 1] * R11 + F[a, 2] * R21
            G[a, 2] = F[a, 0] * R02 + F[a, 1] * R12 + F[a, 2] * R22
        for a in range(3):
            for b in range(3):
                E[a, b] = (
                    G[a, 0] * R_WE[b, 0]
                    + G[a, 1] * R_WE[b, 1]
                    + G[a, 2] * R_WE[b, 2]
                )
        error = rotation_log(E)
        angle = np.sqrt(error[0] ** 2 + error[1] ** 2 + error[2] ** 2)
        if angle > turn_cap:
            error = error * (turn_cap / angle)
        p0 = axes[i, 0] / variances[i, 0]
        p1 = axes[i, 1] / variances[i, 1]
        p2 = axes[i, 2] / variances[i, 2]
        for a in range(3):
            for b in range(3):
                s = (
                    F[a, 0] * p0 * F[b, 0]
                    + F[a, 1] * p1 * F[b, 1]
                    + F[a, 2] * p2 * F[b, 2]
                )
                P[a, b] += s
                w[a] += s * error[b]
    return P, w


@njit(cache=True, error_model="numpy")
def incremental_step(
    learned,
    arm,
    objects,
    free,
    prior,
    distances,
    orientations,
    settings,
    reach,
    displacement_cap,
    turn_cap,
    covariance,
):
    """`reproduction.IncrementalPolicy.step` on arrays (compiled: it runs
    at 1 kHz in the controller): (q_next, Sigma_hat or a (0, 0) array,
    status: SOLVED, SINGULAR or NOT_FINITE).

    Args:
        learned: The `Learned` Gaussians at t + 1.
        arm: The `Arm` now.
        objects: (n, 3) object positions, in the relations' order.
        free: (n,) False for an object the robot holds.
        prior: The `Prior` Gaussians the relations join.
        distances: The `Distances` constraints.
        orientations: The orientation tracks' `Orientations`.
        settings: The policy's `StepSettings`.
        reach: (m,) the most each joint may move in this step.
        displacement_cap: The most the end effector is asked to move in
            this step, metres (inf: no cap).
        turn_cap: The most each orientation track asks the end effector
            to turn in this step, radians (inf: no cap).
        covariance: Whether to compute Sigma_hat.

    The groups may come as plain tuples in their named types' order, as
    the policy passes them: numba's dispatcher types a tuple of arrays in
    C, a namedtuple in Python (some 10 us of every call).
    """
    learned, arm, prior = Learned(*learned), Arm(*arm), Prior(*prior)
    distances, settings = Distances(*distances), StepSettings(*settings)
    orientations = Orientations(*orientations)
    q, x_E, J = arm.q, arm.end_effector, arm.jacobian
    n, m = len(objects), len(q)
    if not (
        _all_finite(learned.relation_means)
        and _all_finite(learned.relation_variances)
        and _all_finite(learned.joint_means)
        and _all_finite(learned.joint_variances)
        and _all_finite(q)
        and _all_finite(x_E)
        and _all_finite(J)
        and _all_finite(objects)
        and _all_finite(prior.task_precision)
        and _all_finite(prior.task_weighted)
        and _all_finite(prior.information)
        and _all_finite(prior.eta)
        and _all_finite(distances.gradients)
        and _all_finite(distances.pushes)
        and _all_finite(distances.variances)
        and _all_finite(learned.orientation_means)
        and _all_finite(learned.orientation_variances)
        and _all_finite(arm.rotation)
        and _all_finite(arm.angular_jacobian)
        and _all_finite(orientations.frames)
    ):
        return q.copy(), np.zeros((0, 0)), NOT_FINITE
    information, eta = prior.information.copy(), prior.eta.copy()
    # Eq. 11: the end-effector displacement each relation asks for, summed
    # in task space with its precision (a held object's relation asks
    # nothing: it moves with the end effector).
    task_precision = prior.task_precision.copy()
    task_weighted = prior.task_weighted.copy()
    for i in range(n):
        if free[i]:
            for a in range(3):
                precision = 1.0 / learned.relation_variances[i, a]
                task_precision[a] += precision
                task_weighted[a] += precision * (
                    objects[i, a] - x_E[a] - learned.relation_means[i, a]
                )
    # The end effector's wanted displacement (the relations' precision-
    # weighted mean) is capped: a far target is approached at a bounded
    # speed, and the step keeps room for the orientation and the joints
    # (scaling a whole far-reaching step down would scale their
    # corrections down with it).
    wanted = 0.0
    for a in range(3):
        if task_precision[a] > 0.0:
            wanted += (task_weighted[a] / task_precision[a]) ** 2
    wanted = np.sqrt(wanted)
    if wanted > displacement_cap:
        scale = displacement_cap / wanted
        for a in range(3):
            task_weighted[a] *= scale
    # (Element by element below, where numpy's array expressions would do:
    # the same operations, in a fraction of numba's compile time.)
    P = np.zeros((0, 0))
    if len(learned.orientation_means):  # the angular rows
        P, w = orientation_arrays(
            learned.orientation_means,
            learned.orientation_variances,
            orientations.frames,
            orientations.free,
            orientations.axes,
            arm.rotation,
            turn_cap,
        )
    turning = False
    for a in range(len(P)):
        for b in range(len(P)):
            turning = turning or P[a, b] != 0.0
    if turning:
        # Eq. 12-13 on the end effector's 6-D task: position and rotation
        # rows in one damped least squares.
        J6, P6, w6 = np.empty((6, m)), np.zeros((6, 6)), np.empty(6)
        for a in range(3):
            for j in range(m):
                J6[a, j] = J[a, j]
                J6[3 + a, j] = arm.angular_jacobian[a, j]
            P6[a, a] = task_precision[a]
            for b in range(3):
                P6[3 + a, 3 + b] = P[a, b]
            w6[a], w6[3 + a] = task_weighted[a], w[a]
        L, e = mapped_information(
            J6, P6, w6, settings.damping, settings.singular_value_floor
        )
        _add_information(information, eta, L, e)
    elif n or task_precision.any():  # Eq. 12-13
        task_diagonal = np.zeros((3, 3))
        for a in range(3):
            task_diagonal[a, a] = task_precision[a]
        L, e = mapped_information(
            J,
            task_diagonal,
            task_weighted,
            settings.damping,
            settings.singular_value_floor,
        )
        _add_information(information, eta, L, e)
    if len(distances.gradients):  # the whole-body obstacle constraints
        L, e = distance_information_arrays(
            distances.gradients,
            distances.pushes,
            distances.variances,
            settings.damping,
            settings.singular_value_floor,
        )
        _add_information(information, eta, L, e)
    for j in range(m):
        information[j, j] += settings.rest_precision
    if settings.joint_constraints:  # Eq. 14: the joint relation
        for j in range(m):
            precision = 1.0 / learned.joint_variances[j]
            information[j, j] += precision
            eta[j] += precision * (learned.joint_means[j] - q[j])
    step, sigma, status = cholesky_solve(  # Eq. 15-16
        information, eta, covariance
    )
    # The velocity limit scales the whole step (clipping each joint alone
    # would turn it: the end effector would leave its path and its
    # orientation), then the joint limits clip.
    over = -np.inf  # np.max: a NaN ratio wins
    for j in range(m):
        ratio = abs(step[j]) / max(reach[j], 1e-300)
        if ratio > over or ratio != ratio:
            over = ratio
    if over > 1.0:
        for j in range(m):
            step[j] = step[j] / over
    q_next = np.empty(m)
    for j in range(m):  # np.minimum(np.maximum(q + step, lower), upper)
        value = q[j] + step[j]  # (a NaN stays NaN; the limits are numbers)
        if value < settings.lower[j]:
            value = settings.lower[j]
        if value > settings.upper[j]:
            value = settings.upper[j]
        q_next[j] = value
    return q_next, sigma, status


@njit(cache=True, error_model="numpy")
def _add_information(information, eta, L, e):
    """information += L and eta += e, in place."""
    for i in range(len(eta)):
        eta[i] += e[i]
        for j in range(len(eta)):
            information[i, j] += L[i, j]


@njit(cache=True, error_model="numpy")
def distance_gaussian_arrays(d, alphas, betas, length_scales):
    """`obstacles.distance_gaussians` on (k,) arrays (the controller calls
    it at every update)."""
    exponent = np.minimum((np.maximum(d, 0.0) / length_scales) ** 2, 700.0)
    return np.maximum(alphas - d, 0.0), betas * np.exp(exponent)


@njit(cache=True, error_model="numpy")
def interpolate_row(grid, table, t):
    """The row of `table` (one per time of `grid`) at time t, linearly
    interpolated, t clamped to the grid."""
    out = np.empty(table.shape[1])
    interpolate_row_into(grid, table, t, out)
    return out


@njit(cache=True, error_model="numpy")
def interpolate_row_into(grid, table, t, out):
    """`interpolate_row` written into `out` (the policy's step keeps one
    row and views of it, instead of slicing a new row at every update)."""
    lo, hi = 0, len(grid)  # np.searchsorted(grid, t), written out
    while lo < hi:
        mid = (lo + hi) // 2
        if grid[mid] < t:
            lo = mid + 1
        else:
            hi = mid
    i = min(max(lo, 1), len(grid) - 1)
    w = min(max((t - grid[i - 1]) / (grid[i] - grid[i - 1]), 0.0), 1.0)
    for j in range(table.shape[1]):
        out[j] = (1.0 - w) * table[i - 1, j] + w * table[i, j]


@njit(cache=True, error_model="numpy")
def closest_in_reach(distances, slots, alphas):
    """Indices of the closest candidate of each slot (the candidates sorted
    by slot) among those within their alpha, in slot order."""
    chosen = []
    i = 0
    while i < len(slots):
        best = -1
        j = i
        while j < len(slots) and slots[j] == slots[i]:
            if distances[j] <= alphas[j] and (
                best < 0 or distances[j] < distances[best]
            ):
                best = j
            j += 1
        if best >= 0:
            chosen.append(best)
        i = j
    return np.array(chosen, dtype=np.int64)


@njit(cache=True, error_model="numpy")
def constraint_arrays(
    chosen,
    distances,
    robot_is_A,
    nhat_BA_W,
    on_obstacle,
    obstacles,
    R_WO,
    p_WO,
    parameters,
):
    """The output's arrays for the chosen candidates: (points, normals,
    distances, alphas, betas, length scales).

    The normal from the obstacle to the robot is SceneGraph's nhat_BA_W or
    its opposite, by which side the robot is; the robot's point is the
    obstacle's witness (`on_obstacle`, in the obstacle's frame, whose pose
    is R_WO, p_WO) plus d along it (SceneGraph's p_WCa - p_WCb = d
    nhat_BA_W)."""
    k = len(chosen)
    points, normals = np.empty((k, 3)), np.empty((k, 3))
    chosen_distances, alphas = np.empty(k), np.empty(k)
    betas, length_scales = np.empty(k), np.empty(k)
    for i in range(k):  # (element by element: see `select_frames`)
        o = obstacles[chosen[i]]
        d = distances[chosen[i]]
        for a in range(3):
            n = nhat_BA_W[i, a]
            normals[i, a] = n if robot_is_A[i] else -n
        r = R_WO[o] @ on_obstacle[i]
        for a in range(3):
            points[i, a] = (r[a] + p_WO[o, a]) + d * normals[i, a]
        chosen_distances[i] = d
        alphas[i] = parameters[0, o]
        betas[i] = parameters[1, o]
        length_scales[i] = parameters[2, o]
    return points, normals, chosen_distances, alphas, betas, length_scales


@njit(cache=True, error_model="numpy")
def gradients_along_normals(p_WE, J_v, J_w, points, normals, masks):
    """n_i^T (v_j + w_j x (p_i - p_E)) = n_i^T v_j + ((p_i - p_E) x n_i)
    . w_j for every point i and joint j, times the joint masks (compiled:
    the controller calls it at every update)."""
    k, m = masks.shape
    out = np.empty((k, m))
    for i in range(k):
        n = normals[i]
        r = points[i] - p_WE
        r_x_n = np.array(
            [
                r[1] * n[2] - r[2] * n[1],
                r[2] * n[0] - r[0] * n[2],
                r[0] * n[1] - r[1] * n[0],
            ]
        )
        for j in range(m):
            out[i, j] = masks[i, j] * (
                n[0] * J_v[0, j]
                + n[1] * J_v[1, j]
                + n[2] * J_v[2, j]
                + r_x_n[0] * J_w[0, j]
                + r_x_n[1] * J_w[1, j]
                + r_x_n[2] * J_w[2, j]
            )
    return out


@njit(cache=True, error_model="numpy")
def pinhole_rms(K, R, t, points, pixels):
    """RMS distance (pixels) of `pixels` (n, 2) from the projections of
    `points` (n, 3) at the pose (R, t) through K without distortion
    (`cv2.projectPoints` with zero distortion; compiled: the marker
    tracker's fits call it for every pose)."""
    total = 0.0
    n = points.shape[0]
    for i in range(n):
        X = R[0, 0] * points[i, 0] + R[0, 1] * points[i, 1]
        X += R[0, 2] * points[i, 2] + t[0]
        Y = R[1, 0] * points[i, 0] + R[1, 1] * points[i, 1]
        Y += R[1, 2] * points[i, 2] + t[1]
        Z = R[2, 0] * points[i, 0] + R[2, 1] * points[i, 1]
        Z += R[2, 2] * points[i, 2] + t[2]
        z = 1.0 / Z if Z != 0.0 else 1.0
        du = K[0, 0] * (X * z) + K[0, 2] - pixels[i, 0]
        dv = K[1, 1] * (Y * z) + K[1, 2] - pixels[i, 1]
        total += du * du + dv * dv
    return np.sqrt(total / n)


@njit(cache=True, error_model="numpy")
def pose_covariance(K, R, t, points, sigma):
    """(6, 6) covariance of (rotation, translation) of the pose (R, t) of
    `points` (n, 3) from an isotropic pixel noise `sigma`: sigma^2
    (J^T J + 1e-12 I)^-1, symmetrised, J = `markers.projection_jacobian`
    (compiled: every marker detection and compound fit has one)."""
    n = points.shape[0]
    fx, fy = K[0, 0], K[1, 1]
    J = np.empty((2 * n, 6))
    for i in range(n):
        r0 = R[0, 0] * points[i, 0] + R[0, 1] * points[i, 1]
        r0 += R[0, 2] * points[i, 2]
        r1 = R[1, 0] * points[i, 0] + R[1, 1] * points[i, 1]
        r1 += R[1, 2] * points[i, 2]
        r2 = R[2, 0] * points[i, 0] + R[2, 1] * points[i, 1]
        r2 += R[2, 2] * points[i, 2]
        x, y, z = r0 + t[0], r1 + t[1], r2 + t[2]
        a, b = fx / z, -fx * x / z**2  # d(u) / d(x, z)
        c, d = fy / z, -fy * y / z**2  # d(v) / d(y, z)
        # d(R c)/dw = -[R c]x: columns (0, r2, -r1), (-r2, 0, r0), (r1, -r0, 0)
        J[2 * i, 0] = -(b * -r1)
        J[2 * i, 1] = -(a * -r2 + b * r0)
        J[2 * i, 2] = -(a * r1)
        J[2 * i, 3], J[2 * i, 4], J[2 * i, 5] = a, 0.0, b
        J[2 * i + 1, 0] = -(c * r2 + d * -r1)
        J[2 * i + 1, 1] = -(d * r0)
        J[2 * i + 1, 2] = -(c * -r0)
        J[2 * i + 1, 3], J[2 * i + 1, 4], J[2 * i + 1, 5] = 0.0, c, d
    info = J.T @ J
    for k in range(6):
        info[k, k] += 1e-12
    cov = sigma**2 * np.linalg.inv(info)
    return 0.5 * (cov + cov.T)


#: What `lm_pose` found of a refined pose.
DIVERGED, DUPLICATE, NEW = 0, 1, 2


@njit(cache=True, error_model="numpy")
def _rotation_exp(w0, w1, w2):
    """(3, 3) exp([w]x) of a rotation vector (Rodrigues' formula)."""
    theta = np.sqrt(w0 * w0 + w1 * w1 + w2 * w2)
    R = np.eye(3)
    if theta < 1e-300:
        return R
    x, y, z = w0 / theta, w1 / theta, w2 / theta
    c, s = np.cos(theta), np.sin(theta)
    c1 = 1.0 - c
    R[0, 0] = c + c1 * x * x
    R[0, 1] = c1 * x * y - s * z
    R[0, 2] = c1 * x * z + s * y
    R[1, 0] = c1 * x * y + s * z
    R[1, 1] = c + c1 * y * y
    R[1, 2] = c1 * y * z - s * x
    R[2, 0] = c1 * x * z - s * y
    R[2, 1] = c1 * y * z + s * x
    R[2, 2] = c + c1 * z * z
    return R


@njit(cache=True, error_model="numpy")
def _residuals_jacobian(K, R, t, points, pixels, J, r):
    """Fills r (2n,) with the pinhole projections of `points` at (R, t)
    minus `pixels`, and J (2n, 6) with their derivatives in the
    perturbation (exp([w]) R, t + dp) (`pose_covariance`'s); returns the
    squared error, or inf if a point is not in front of the camera."""
    fx, fy, cx, cy = K[0, 0], K[1, 1], K[0, 2], K[1, 2]
    total = 0.0
    for i in range(points.shape[0]):
        r0 = R[0, 0] * points[i, 0] + R[0, 1] * points[i, 1]
        r0 += R[0, 2] * points[i, 2]
        r1 = R[1, 0] * points[i, 0] + R[1, 1] * points[i, 1]
        r1 += R[1, 2] * points[i, 2]
        r2 = R[2, 0] * points[i, 0] + R[2, 1] * points[i, 1]
        r2 += R[2, 2] * points[i, 2]
        x, y, z = r0 + t[0], r1 + t[1], r2 + t[2]
        if not z > 0.0:
            return np.inf
        a, b = fx / z, -fx * x / z**2
        c, d = fy / z, -fy * y / z**2
        J[2 * i, 0] = b * r1
        J[2 * i, 1] = a * r2 - b * r0
        J[2 * i, 2] = -(a * r1)
        J[2 * i, 3], J[2 * i, 4], J[2 * i, 5] = a, 0.0, b
        J[2 * i + 1, 0] = -(c * r2) + d * r1
        J[2 * i + 1, 1] = -(d * r0)
        J[2 * i + 1, 2] = c * r0
        J[2 * i + 1, 3], J[2 * i + 1, 4], J[2 * i + 1, 5] = 0.0, c, d
        du = fx * x / z + cx - pixels[i, 0]
        dv = fy * y / z + cy - pixels[i, 1]
        r[2 * i], r[2 * i + 1] = du, dv
        total += du * du + dv * dv
    return total


@njit(cache=True, error_model="numpy")
def lm_pose(K, X0, points, pixels, max_distance, fitted, max_iterations):
    """Levenberg-Marquardt of the pinhole reprojection error of `points`
    (n, 3) seen at `pixels` (n, 2) from the pose X0 (4, 4), in the
    perturbation (exp([w]) R, t + dp) (compiled: `fit_compound_pose`'s
    refinement from each start, in place of OpenCV's solvePnPRefineLM,
    which converges to the same minimum at many times the cost of its
    call and Rodrigues conversions).

    Stops when a step changes the pose by less than 1e-10 (rad, m) or the
    error by less than a relative 1e-15, or after `max_iterations`.

    Returns (status, X (4, 4), rms px): DIVERGED (not
    finite, behind the camera or farther than `max_distance`), DUPLICATE
    (within 1e-3 rad and 1e-4 m of a pose of `fitted` (k, 4, 4)) or NEW."""
    n = points.shape[0]
    R = X0[:3, :3].copy()
    t = X0[:3, 3].copy()
    J = np.empty((2 * n, 6))
    r = np.empty(2 * n)
    J_new = np.empty((2 * n, 6))
    r_new = np.empty(2 * n)
    X = np.eye(4)
    error = _residuals_jacobian(K, R, t, points, pixels, J, r)
    if not np.isfinite(error):
        return DIVERGED, X, np.inf
    damping = 1e-3
    A = np.empty((6, 6))
    g = np.empty(6)
    for _ in range(max_iterations):
        H = J.T @ J
        grad = J.T @ r
        scale = 0.0
        for k in range(6):
            scale = max(scale, H[k, k])
        accepted = False
        for _attempt in range(10):
            for i in range(6):
                for j in range(6):
                    A[i, j] = H[i, j]
                A[i, i] += damping * max(H[i, i], 1e-12 * scale + 1e-300)
                g[i] = -grad[i]
            step = np.linalg.solve(A, g)
            R_new = _rotation_exp(step[0], step[1], step[2]) @ R
            t_new = t + step[3:]
            error_new = _residuals_jacobian(
                K, R_new, t_new, points, pixels, J_new, r_new
            )
            if error_new <= error:
                accepted = True
                break
            damping *= 10.0
        if not accepted:
            break
        change = 0.0
        for k in range(6):
            change = max(change, abs(step[k]))
        improvement = error - error_new
        R, t, error = R_new, t_new, error_new
        J[:, :] = J_new
        r[:] = r_new
        damping = max(damping / 10.0, 1e-12)
        if change < 1e-10 or improvement <= 1e-15 * error:
            break
    X[:3, :3] = R
    X[:3, 3] = t
    if not (np.all(np.isfinite(R)) and np.all(np.isfinite(t))):
        return DIVERGED, X, np.inf
    distance = np.sqrt(t[0] ** 2 + t[1] ** 2 + t[2] ** 2)
    if t[2] <= 0 or distance > max_distance:
        return DIVERGED, X, np.inf
    for k in range(fitted.shape[0]):
        trace = 0.0
        for i in range(3):
            for j in range(3):
                trace += R[i, j] * fitted[k, i, j]
        cosine = min(1.0, max(-1.0, (trace - 1.0) / 2.0))
        d0 = t[0] - fitted[k, 0, 3]
        d1 = t[1] - fitted[k, 1, 3]
        d2 = t[2] - fitted[k, 2, 3]
        if np.arccos(cosine) < 1e-3 and np.sqrt(d0**2 + d1**2 + d2**2) < 1e-4:
            return DUPLICATE, X, np.inf
    return NEW, X, np.sqrt(error / n)


@njit(cache=True, error_model="numpy")
def edge_samples(quad, inner_cells, a, u):
    """The sample points of `MarkerDetector.refine_edges`' intensity
    profiles across the sides of the quads (n, 4, 2), in the numpy
    version's arithmetic to the last bit (compiled: numpy's per-call
    overhead on these small arrays cost a millisecond a frame).

    Returns (points (n * 4 * len(a), len(u), 2) float32, base (n, 4,
    len(a), 2) the profiles' centres on the sides, normal (n, 4, 2) the
    sides' outward normals, s (n, 4, len(u)) the offsets along them,
    clear (n, 4, len(a)) whether a profile stays clear of the neighbouring
    sides, cell (n,) the border cell's smallest width, box (4,) the
    smallest and largest x and y of the points)."""
    n, na, ns = quad.shape[0], a.shape[0], u.shape[0]
    normal = np.empty((n, 4, 2))
    half = np.empty((n, 4))
    cell = np.empty(n)
    for m in range(n):
        # numpy's mean over the 4 corners: summed in order, then / 4.
        c0 = quad[m, 0, 0] + quad[m, 1, 0]
        c0 = (c0 + quad[m, 2, 0]) + quad[m, 3, 0]
        c0 = c0 / 4.0
        c1 = quad[m, 0, 1] + quad[m, 1, 1]
        c1 = (c1 + quad[m, 2, 1]) + quad[m, 3, 1]
        c1 = c1 / 4.0
        for k in range(4):
            j = (k + 1) % 4
            e0 = quad[m, j, 0] - quad[m, k, 0]
            e1 = quad[m, j, 1] - quad[m, k, 1]
            length = max(np.sqrt(e0 * e0 + e1 * e1), 1e-9)
            n0, n1 = e1 / length, -(e0 / length)
            m0 = 0.5 * (quad[m, k, 0] + quad[m, j, 0]) - c0
            m1 = 0.5 * (quad[m, k, 1] + quad[m, j, 1]) - c1
            if n0 * m0 + n1 * m1 < 0:
                n0, n1 = -n0, -n1
            normal[m, k, 0], normal[m, k, 1] = n0, n1
        for k in range(4):
            n0, n1 = normal[m, k, 0], normal[m, k, 1]
            own = n0 * quad[m, k, 0] + n1 * quad[m, k, 1]
            deepest = -np.inf
            for j in range(4):
                depth = -(n0 * quad[m, j, 0] + n1 * quad[m, j, 1]) + own
                deepest = max(deepest, depth)
            across = deepest / inner_cells
            half[m, k] = min(3.0, 0.8 * across)
            cell[m] = across if k == 0 else min(cell[m], across)
    s = np.empty((n, 4, ns))
    base = np.empty((n, 4, na, 2))
    clear = np.ones((n, 4, na), dtype=np.bool_)
    points = np.empty((n * 4 * na, ns, 2), dtype=np.float32)
    box = np.array([np.inf, np.inf, -np.inf, -np.inf])
    for m in range(n):
        for k in range(4):
            j = (k + 1) % 4
            for b in range(ns):
                s[m, k, b] = u[b] * half[m, k]
            for i in range(na):
                for d in range(2):
                    base[m, k, i, d] = quad[m, k, d] + a[i] * (
                        quad[m, j, d] - quad[m, k, d]
                    )
            # Profiles that would reach the neighbouring sides.
            for nb in ((k + 3) % 4, (k + 1) % 4):
                q0, q1 = normal[m, nb, 0], normal[m, nb, 1]
                own = q0 * quad[m, nb, 0] + q1 * quad[m, nb, 1]
                for i in range(na):
                    dot = q0 * base[m, k, i, 0] + q1 * base[m, k, i, 1]
                    dist = -dot + own
                    if not dist > 1.5 * half[m, k] + 0.5:
                        clear[m, k, i] = False
            for i in range(na):
                row = (m * 4 + k) * na + i
                for b in range(ns):
                    for d in range(2):
                        v = np.float32(
                            base[m, k, i, d] + s[m, k, b] * normal[m, k, d]
                        )
                        points[row, b, d] = v
                        box[d] = min(box[d], v)
                        box[2 + d] = max(box[2 + d], v)
    return points, base, normal, s, clear, cell, box


@njit(cache=True, error_model="numpy")
def refine_edges_once(grey, quad, inner_cells, a, u):
    """One iteration of `markers.MarkerDetector.refine_edges` on the
    uint8 image `grey` (H, W): (corners (n, 4, 2), ok (n,)) (compiled:
    with numpy and cv2.remap its small arrays cost more than OpenCV's
    whole detection of a frame).

    The profiles across each side at `edge_samples`' points are sampled
    bilinearly (the image's border replicated; cv2.remap's INTER_LINEAR,
    but without its 1/32-pixel quantisation of the sample points); the
    edge point of a profile is the centroid of its positive gradient, a
    weighted total-least-squares line goes through each side's edge
    points (the weight a profile's gradient sum, where above 20 and clear
    of the neighbouring sides), and adjacent lines intersect in the new
    corners. ok: every side had 4 weighted profiles, the lines intersect
    (|det| > 1e-3), the corners are finite and the border cell is at
    least 1.5 px wide."""
    n, na, ns = quad.shape[0], a.shape[0], u.shape[0]
    points, base, normal, s, clear, cell, _ = edge_samples(
        quad, inner_cells, a, u
    )
    height, width = grey.shape
    centre = np.empty((n, 4, 2))
    direction = np.empty((n, 4, 2))
    ok = np.ones(n, dtype=np.bool_)
    profile = np.empty(ns)
    edge = np.empty((na, 2))
    weight = np.empty(na)
    for m in range(n):
        for k in range(4):
            used = 0
            total = 0.0
            for i in range(na):
                row = (m * 4 + k) * na + i
                for b in range(ns):
                    x = np.float64(points[row, b, 0])
                    y = np.float64(points[row, b, 1])
                    fx, fy = np.floor(x), np.floor(y)
                    ax, ay = x - fx, y - fy
                    x0 = min(max(int(fx), 0), width - 1)
                    x1 = min(max(int(fx) + 1, 0), width - 1)
                    y0 = min(max(int(fy), 0), height - 1)
                    y1 = min(max(int(fy) + 1, 0), height - 1)
                    top = (1.0 - ax) * grey[y0, x0] + ax * grey[y0, x1]
                    bottom = (1.0 - ax) * grey[y1, x0] + ax * grey[y1, x1]
                    profile[b] = (1.0 - ay) * top + ay * bottom
                w = 0.0
                moment = 0.0
                for b in range(ns - 1):
                    g = max(profile[b + 1] - profile[b], 0.0)
                    w += g
                    moment += g * 0.5 * (s[m, k, b + 1] + s[m, k, b])
                off = moment / max(w, 1e-9)
                edge[i, 0] = base[m, k, i, 0] + off * normal[m, k, 0]
                edge[i, 1] = base[m, k, i, 1] + off * normal[m, k, 1]
                weight[i] = w if (w > 20.0 and clear[m, k, i]) else 0.0
                if weight[i] > 0:
                    used += 1
                total += weight[i]
            if used < 4:
                ok[m] = False
            total = max(total, 1e-9)
            c0 = c1 = 0.0
            for i in range(na):
                c0 += weight[i] / total * edge[i, 0]
                c1 += weight[i] / total * edge[i, 1]
            sxx = sxy = syy = 0.0
            for i in range(na):
                d0, d1 = edge[i, 0] - c0, edge[i, 1] - c1
                wi = weight[i] / total
                sxx += wi * d0 * d0
                sxy += wi * d0 * d1
                syy += wi * d1 * d1
            # The eigenvector of the larger eigenvalue of [[sxx, sxy],
            # [sxy, syy]]: the line's direction.
            half = 0.5 * (sxx - syy)
            root = np.sqrt(half * half + sxy * sxy)
            if root == 0.0:
                e0, e1 = 1.0, 0.0
            elif half >= 0.0:
                e0, e1 = half + root, sxy
            else:
                e0, e1 = sxy, root - half
            norm = np.sqrt(e0 * e0 + e1 * e1)
            centre[m, k, 0], centre[m, k, 1] = c0, c1
            direction[m, k, 0], direction[m, k, 1] = e0 / norm, e1 / norm
    new = np.empty((n, 4, 2))
    for m in range(n):
        for k in range(4):
            # Corner k: the intersection of side k - 1 and side k.
            p = (k + 3) % 4
            d10, d11 = direction[m, p, 0], direction[m, p, 1]
            d20, d21 = direction[m, k, 0], direction[m, k, 1]
            det = d10 * (-d21) - (-d20) * d11
            if not abs(det) > 1e-3:
                ok[m] = False
                det = 1.0
            r0 = centre[m, k, 0] - centre[m, p, 0]
            r1 = centre[m, k, 1] - centre[m, p, 1]
            u1 = (r0 * (-d21) - (-d20) * r1) / det
            new[m, k, 0] = centre[m, p, 0] + u1 * d10
            new[m, k, 1] = centre[m, p, 1] + u1 * d11
            if not (np.isfinite(new[m, k, 0]) and np.isfinite(new[m, k, 1])):
                ok[m] = False
        if not cell[m] >= 1.5:
            ok[m] = False
    return new, ok


@njit(cache=True, error_model="numpy")
def refined_edges(grey, corners, inner_cells, a, u, iterations):
    """`markers.MarkerDetector.refine_edges`, compiled: `iterations` of
    `refine_edges_once` on (n, 4, 2) corners; a marker whose refinement
    failed once, or whose corners moved by more than its smallest side
    over `inner_cells` (or 3 px), keeps its input corners."""
    n = corners.shape[0]
    quad = corners.copy()
    good = np.ones(n, dtype=np.bool_)
    for _ in range(iterations):
        new, ok = refine_edges_once(grey, quad, inner_cells, a, u)
        for m in range(n):
            good[m] = good[m] and ok[m]
            if good[m]:
                quad[m] = new[m]
    out = corners.copy()
    for m in range(n):
        side = np.inf
        moved = 0.0
        for k in range(4):
            j = (k + 1) % 4
            e0 = corners[m, j, 0] - corners[m, k, 0]
            e1 = corners[m, j, 1] - corners[m, k, 1]
            side = min(side, np.sqrt(e0 * e0 + e1 * e1))
            for d in range(2):
                moved = max(moved, abs(quad[m, k, d] - corners[m, k, d]))
        if good[m] and moved <= max(3.0, side / inner_cells):
            out[m] = quad[m]
    return out


@njit(cache=True, error_model="numpy")
def _square_corners(half):
    """(4, 3) a square marker's corners of half side `half` in its frame,
    OpenCV's order (`markers.marker_object_points`)."""
    points = np.zeros((4, 3))
    points[0, 0], points[0, 1] = -half, half
    points[1, 0], points[1, 1] = half, half
    points[2, 0], points[2, 1] = half, -half
    points[3, 0], points[3, 1] = -half, -half
    return points


@njit(cache=True, error_model="numpy")
def _square_homography(K, quad, half):
    """(3, 3) H, H[2, 2] = 1, from the plane of a square marker of half
    side `half` (its corners (-h, h), (h, h), (h, -h), (-h, -h),
    `markers.marker_object_points`) to the normalized image points K^-1
    of its pixels `quad` (4, 2): the unit square's projective map onto
    four points in closed form (Heckbert 1989), after the affine map of
    the marker's square onto the unit square."""
    x, y = np.empty(4), np.empty(4)
    for i in range(4):
        y[i] = (quad[i, 1] - K[1, 2]) / K[1, 1]
        x[i] = (quad[i, 0] - K[0, 2] - K[0, 1] * y[i]) / K[0, 0]
    dx1, dx2 = x[1] - x[2], x[3] - x[2]
    dy1, dy2 = y[1] - y[2], y[3] - y[2]
    dx3, dy3 = x[0] - x[1] + x[2] - x[3], y[0] - y[1] + y[2] - y[3]
    det = dx1 * dy2 - dx2 * dy1
    g = (dx3 * dy2 - dx2 * dy3) / det
    k = (dx1 * dy3 - dx3 * dy1) / det
    # U maps the unit square's (s, t, 1) to the image: (0, 0) -> corner
    # 0, (1, 0) -> 1, (1, 1) -> 2, (0, 1) -> 3.
    U = np.empty((3, 3))
    U[0, 0], U[1, 0] = x[1] - x[0] + g * x[1], y[1] - y[0] + g * y[1]
    U[0, 1], U[1, 1] = x[3] - x[0] + k * x[3], y[3] - y[0] + k * y[3]
    U[0, 2], U[1, 2] = x[0], y[0]
    U[2, 0], U[2, 1], U[2, 2] = g, k, 1.0
    # (X, Y) of the marker -> (s, t) = ((X + h) / 2h, (h - Y) / 2h).
    a = 0.5 / half
    H = np.empty((3, 3))
    for r in range(3):
        H[r, 0] = a * U[r, 0]
        H[r, 1] = -a * U[r, 1]
        H[r, 2] = 0.5 * (U[r, 0] + U[r, 1]) + U[r, 2]
    w = H[2, 2]
    for r in range(3):
        for c in range(3):
            H[r, c] /= w
    return H


@njit(cache=True, error_model="numpy")
def ippe_square(K, quad, length):
    """The two poses of a square marker of side `length` (m) whose
    corners are seen at `quad` (4, 2) pixels, OpenCV's order, through K
    without distortion: Infinitesimal Plane-based Pose Estimation (Collins
    and Bartoli 2014), the closed form `cv2.solvePnPGeneric` computes with
    SOLVEPNP_IPPE_SQUARE (compiled: every marker of every frame has one).

    The homography H of the marker's plane (`_square_homography`) is
    linearised at the marker's centre: its image v = H (0, 0) and its
    Jacobian J there. With R_v the rotation of the optical axis onto the
    ray through v, B = [I | -v] R_v[:, :2] and A = B^-1 J, A / gamma (gamma
    A's larger singular value) is the top-left 2 x 2 block of R_v^T R;
    orthonormality fixes its third row but for one sign, whence two
    rotations. Each one's translation is the least-squares fit of the four
    corners' normalized image points, linear in t.

    Returns:
        (X (2, 4, 4), rms (2,) pixels), the poses X_CM sorted by their
        `pinhole_rms` (the better first); a pose that is not finite or
        puts the marker behind the camera has rms inf.
    """
    half = 0.5 * length
    H = _square_homography(K, quad, half)
    v0, v1 = H[0, 2], H[1, 2]
    j00, j01 = H[0, 0] - H[2, 0] * v0, H[0, 1] - H[2, 1] * v0
    j10, j11 = H[1, 0] - H[2, 0] * v1, H[1, 1] - H[2, 1] * v1
    norm = np.sqrt(v0 * v0 + v1 * v1 + 1.0)
    ax, ay, az = v0 / norm, v1 / norm, 1.0 / norm
    d = 1.0 / (1.0 + az)  # az > 0: v is a finite image point
    Rv = np.empty((3, 3))
    Rv[0, 0], Rv[0, 1], Rv[0, 2] = 1.0 - ax * ax * d, -ax * ay * d, ax
    Rv[1, 0], Rv[1, 1], Rv[1, 2] = -ax * ay * d, 1.0 - ay * ay * d, ay
    Rv[2, 0], Rv[2, 1], Rv[2, 2] = -ax, -ay, 1.0 - (ax * ax + ay * ay) * d
    b00, b01 = Rv[0, 0] - v0 * Rv[2, 0], Rv[0, 1] - v0 * Rv[2, 1]
    b10, b11 = Rv[1, 0] - v1 * Rv[2, 0], Rv[1, 1] - v1 * Rv[2, 1]
    det = b00 * b11 - b01 * b10
    a00, a01 = (b11 * j00 - b01 * j10) / det, (b11 * j01 - b01 * j11) / det
    a10, a11 = (b00 * j10 - b10 * j00) / det, (b00 * j11 - b10 * j01) / det
    s00, s11 = a00 * a00 + a01 * a01, a10 * a10 + a11 * a11
    s01 = a00 * a10 + a01 * a11
    gamma = np.sqrt(
        0.5 * (s00 + s11 + np.sqrt((s00 - s11) ** 2 + 4.0 * s01 * s01))
    )
    r00, r01, r10, r11 = a00 / gamma, a01 / gamma, a10 / gamma, a11 / gamma
    c0 = np.sqrt(max(0.0, 1.0 - r00 * r00 - r10 * r10))
    c1 = np.sqrt(max(0.0, 1.0 - r01 * r01 - r11 * r11))
    if r00 * r01 + r10 * r11 > 0.0:  # the columns are orthogonal
        c1 = -c1
    points = _square_corners(half)
    X = np.zeros((2, 4, 4))
    rms = np.empty(2)
    M = np.empty((3, 3))
    for k in range(2):
        sign = 1.0 if k == 0 else -1.0
        M[0, 0], M[1, 0], M[2, 0] = r00, r10, sign * c0
        M[0, 1], M[1, 1], M[2, 1] = r01, r11, sign * c1
        M[0, 2] = M[1, 0] * M[2, 1] - M[2, 0] * M[1, 1]
        M[1, 2] = M[2, 0] * M[0, 1] - M[0, 0] * M[2, 1]
        M[2, 2] = M[0, 0] * M[1, 1] - M[1, 0] * M[0, 1]
        for r in range(3):
            for c in range(3):
                X[k, r, c] = (
                    Rv[r, 0] * M[0, c] + Rv[r, 1] * M[1, c] + Rv[r, 2] * M[2, c]
                )
        # t from [1 0 -x; 0 1 -y] t = (x q2 - q0, y q2 - q1), q = R p, for
        # the corners' normalized points (x, y): its normal equations.
        sx = sy = sxy = e0 = e1 = e2 = 0.0
        for i in range(4):
            yi = (quad[i, 1] - K[1, 2]) / K[1, 1]
            xi = (quad[i, 0] - K[0, 2] - K[0, 1] * yi) / K[0, 0]
            q0 = X[k, 0, 0] * points[i, 0] + X[k, 0, 1] * points[i, 1]
            q1 = X[k, 1, 0] * points[i, 0] + X[k, 1, 1] * points[i, 1]
            q2 = X[k, 2, 0] * points[i, 0] + X[k, 2, 1] * points[i, 1]
            f0, f1 = xi * q2 - q0, yi * q2 - q1
            sx += xi
            sy += yi
            sxy += xi * xi + yi * yi
            e0 += f0
            e1 += f1
            e2 -= xi * f0 + yi * f1
        t2 = (e2 + 0.25 * (sx * e0 + sy * e1)) / (
            sxy - 0.25 * (sx * sx + sy * sy)
        )
        X[k, 0, 3] = 0.25 * (e0 + sx * t2)
        X[k, 1, 3] = 0.25 * (e1 + sy * t2)
        X[k, 2, 3] = t2
        X[k, 3, 3] = 1.0
        rms[k] = np.inf
        if _all_finite(X[k]) and t2 > 0.0:
            rms[k] = pinhole_rms(K, X[k, :3, :3], X[k, :3, 3], points, quad)
    if rms[1] < rms[0]:
        rms[0], rms[1] = rms[1], rms[0]
        best = X[1].copy()
        X[1] = X[0]
        X[0] = best
    return X, rms


@njit(cache=True, error_model="numpy")
def marker_estimates(K, corners, lengths, sigma_px, full_area_px):
    """What `markers.MarkerDetector.detect` reports of each of n markers
    seen in one pinhole image, in one call: `ippe_square`'s poses and, of
    the better one, the view's cosine, the apparent area, the visibility
    min(1, area / full_area_px) max(0, cosine) and `pose_covariance` at
    sigma max(sigma_px, rms).

    Args:
        K: (3, 3) camera matrix. corners: (n, 4, 2) pixels, OpenCV's
            order. lengths: (n,) the markers' sides (m).

    Returns:
        (X (n, 2, 4, 4), rms (n, 2), rvec (n, 3), cos_view (n,), area (n,),
        visibility (n,), covariance (n, 6, 6)); a marker with no usable
        pose has rms[m, 0] inf (and the rest of its row unset).
    """
    n = corners.shape[0]
    X = np.empty((n, 2, 4, 4))
    rms = np.empty((n, 2))
    rvec, cos_view = np.zeros((n, 3)), np.zeros(n)
    area, visibility = np.zeros(n), np.zeros(n)
    covariance = np.zeros((n, 6, 6))
    for m in range(n):
        X[m], rms[m] = ippe_square(K, corners[m], lengths[m])
        if not rms[m, 0] < np.inf:
            continue
        R, t = X[m, 0, :3, :3], X[m, 0, :3, 3]
        distance = np.sqrt(t[0] * t[0] + t[1] * t[1] + t[2] * t[2])
        cos_view[m] = -(R[0, 2] * t[0] + R[1, 2] * t[1] + R[2, 2] * t[2]) / (
            distance
        )
        q = corners[m]
        area[m] = 0.5 * abs(
            (q[0, 0] - q[2, 0]) * (q[1, 1] - q[3, 1])
            - (q[1, 0] - q[3, 0]) * (q[0, 1] - q[2, 1])
        )
        visibility[m] = min(1.0, area[m] / full_area_px) * max(0.0, cos_view[m])
        R = np.ascontiguousarray(R)
        covariance[m] = pose_covariance(
            K,
            R,
            t.copy(),
            _square_corners(0.5 * lengths[m]),
            max(sigma_px, rms[m, 0]),
        )
        rvec[m] = rotation_log(R)
    return X, rms, rvec, cos_view, area, visibility, covariance


@njit(cache=True, error_model="numpy")
def kalman_predict(x, P, F, Q, q, max_position_variance):
    """(x, P) of `kalman.PositionKalmanFilter.predict`: x' = F x,
    P' = F P F^T + q Q, symmetrised, its position variances capped at
    `max_position_variance` (the correlations scaled alike) (compiled:
    every compound's filter predicts at every frame)."""
    x_new = F @ x
    P_new = F @ P @ F.T + q * Q
    P_new = 0.5 * (P_new + P_new.T)
    s = np.ones(6)
    capped = False
    for k in range(3):
        d = np.sqrt(max(P_new[k, k], 1e-300))
        s[k] = min(1.0, np.sqrt(max_position_variance) / d)
        capped = capped or s[k] < 1.0
    if capped:
        for i in range(6):
            for j in range(6):
                P_new[i, j] *= s[i] * s[j]
    return x_new, P_new


#: What `kalman_update` did with a measurement.
KALMAN_USED, KALMAN_GATED, KALMAN_BAD_MEASUREMENT = 0, 1, 2


@njit(cache=True, error_model="numpy")
def kalman_update(x, P, z, R, gate, max_gain):
    """One position measurement z (3,) with covariance R (3, 3) fused
    into the filter state (x (6,), P (6, 6)) as
    `kalman.PositionKalmanFilter.update` does (gain limited to
    `max_gain`, Joseph form; compiled: every measured compound updates
    at every frame).

    Returns (status, x, P, R symmetrised): KALMAN_BAD_MEASUREMENT (z or R
    not finite, R not positive definite; x and P unchanged), KALMAN_GATED
    (Mahalanobis distance above `gate`, inf for no gate; unchanged) or
    KALMAN_USED."""
    for i in range(3):
        if not np.isfinite(z[i]):
            return KALMAN_BAD_MEASUREMENT, x, P, R
        for j in range(3):
            if not np.isfinite(R[i, j]):
                return KALMAN_BAD_MEASUREMENT, x, P, R
    R = 0.5 * (R + R.T)
    if np.linalg.eigvalsh(R)[0] <= 0:
        return KALMAN_BAD_MEASUREMENT, x, P, R
    innovation = z - x[:3]
    S = P[:3, :3] + R
    S = 0.5 * (S + S.T)
    if np.isfinite(gate):
        d2 = innovation @ np.linalg.solve(S, innovation)
        if d2 > gate * gate:
            return KALMAN_GATED, x, P, R
    G = np.linalg.solve(S, np.ascontiguousarray(P[:, :3].T)).T.copy()
    largest = np.max(np.abs(np.linalg.eigvals(G[:3].copy())))
    if largest > max_gain:
        G *= max_gain / largest
    x_new = x + G @ innovation
    A = np.eye(6)
    A[:, :3] -= G
    P_new = A @ P @ A.T + G @ R @ G.T
    return KALMAN_USED, x_new, 0.5 * (P_new + P_new.T), R


#: What `region_box` found.
REGION_BOUNDED, REGION_UNBOUNDED, REGION_NOT_FINITE = 0, 1, 2


@njit(cache=True, error_model="numpy")
def region_box(
    p, P, X_CW, K, width, height, points, R, turn_rad, sigmas, margin
):
    """The pixel box of `regions.predicted_region` (its module docstring
    gives the formula), compiled: the tracker plans every compound's
    region at every frame.

    R (3, 3) is the last measured rotation, or a (0, 0) array for none.
    Returns (status, (x0, y0, x1, y1)): REGION_BOUNDED, REGION_UNBOUNDED
    (a corner's ball reaches the camera's plane) or REGION_NOT_FINITE (p
    or P holds NaN or infinity)."""
    box = np.zeros(4, dtype=np.int64)
    if not (np.all(np.isfinite(p)) and np.all(np.isfinite(P))):
        return REGION_NOT_FINITE, box
    S = 0.5 * (P + P.T)
    spread = np.sqrt(max(0.0, np.linalg.eigvalsh(S)[-1]))
    n = points.shape[0]
    if R.shape[0] == 0:
        largest = 0.0
        for i in range(n):
            d = np.sqrt(
                points[i, 0] ** 2 + points[i, 1] ** 2 + points[i, 2] ** 2
            )
            largest = max(largest, d)
        centres = p.reshape(1, 3).copy()
        radii = np.array([largest + sigmas * spread])
    else:
        centres = np.empty((n, 3))
        radii = np.empty(n)
        for i in range(n):
            d = np.sqrt(
                points[i, 0] ** 2 + points[i, 1] ** 2 + points[i, 2] ** 2
            )
            for k in range(3):
                centres[i, k] = p[k] + (
                    R[k, 0] * points[i, 0]
                    + R[k, 1] * points[i, 1]
                    + R[k, 2] * points[i, 2]
                )
            radii[i] = sigmas * spread + turn_rad * d
    focal = max(K[0, 0], K[1, 1])
    u_low = v_low = np.inf
    u_high = v_high = -np.inf
    for i in range(centres.shape[0]):
        q = np.empty(3)
        for k in range(3):
            q[k] = (
                X_CW[k, 0] * centres[i, 0]
                + X_CW[k, 1] * centres[i, 1]
                + X_CW[k, 2] * centres[i, 2]
                + X_CW[k, 3]
            )
        z, r = q[2], radii[i]
        if z <= r + 1e-6:
            return REGION_UNBOUNDED, box
        u = (K[0, 0] * q[0] + K[0, 1] * q[1]) / z + K[0, 2]
        v = K[1, 1] * q[1] / z + K[1, 2]
        half = focal * r / (z - r) + margin
        u_low, u_high = min(u_low, u - half), max(u_high, u + half)
        v_low, v_high = min(v_low, v - half), max(v_high, v + half)
    box[0] = int(min(max(np.floor(u_low), 0.0), float(width)))
    box[1] = int(min(max(np.floor(v_low), 0.0), float(height)))
    box[2] = int(min(max(np.ceil(u_high) + 1.0, 0.0), float(width)))
    box[3] = int(min(max(np.ceil(v_high) + 1.0, 0.0), float(height)))
    return REGION_BOUNDED, box


@njit(cache=True, error_model="numpy")
def column_medians(points):
    """(m,) the median of each column of `points` (n, m), n > 0
    (`np.median(points, axis=0)`, compiled: the tracker's joint points
    take one per frame and joint)."""
    out = np.empty(points.shape[1])
    for k in range(points.shape[1]):
        out[k] = np.median(points[:, k].copy())
    return out


@njit(cache=True, error_model="numpy")
def _quaternion(m):
    """Unit quaternion (w, x, y, z), w >= 0, of a (3, 3) rotation."""
    q = np.empty(4)
    tr = m[0, 0] + m[1, 1] + m[2, 2]
    if tr > 0:
        s = 2.0 * np.sqrt(tr + 1.0)
        q[0] = 0.25 * s
        q[1] = (m[2, 1] - m[1, 2]) / s
        q[2] = (m[0, 2] - m[2, 0]) / s
        q[3] = (m[1, 0] - m[0, 1]) / s
    else:
        i = 0
        if m[1, 1] > m[i, i]:
            i = 1
        if m[2, 2] > m[i, i]:
            i = 2
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * np.sqrt(max(1.0 + m[i, i] - m[j, j] - m[k, k], 1e-300))
        q[0] = (m[k, j] - m[j, k]) / s
        q[1 + i] = 0.25 * s
        q[1 + j] = (m[j, i] + m[i, j]) / s
        q[1 + k] = (m[k, i] + m[i, k]) / s
    q /= np.sqrt(q[0] ** 2 + q[1] ** 2 + q[2] ** 2 + q[3] ** 2)
    return q if q[0] >= 0 else -q


@njit(cache=True, error_model="numpy")
def slerp(R0, R1, s):
    """The rotation a fraction s in [0, 1] of the way from R0 to R1
    (3, 3), along the geodesic (`compounds.slerp` wraps it)."""
    q0, q1 = _quaternion(R0), _quaternion(R1)
    dot = q0 @ q1
    if dot < 0:
        q1, dot = -q1, -dot
    dot = min(dot, 1.0)
    theta = np.arccos(dot)
    if theta < 1e-9:
        return quaternion_matrix((1 - s) * q0 + s * q1)
    q = (np.sin((1 - s) * theta) * q0 + np.sin(s * theta) * q1) / np.sin(theta)
    return quaternion_matrix(q)


@njit(cache=True, error_model="numpy")
def fused_pose(X_WM, X_MS, weights, covariances, has_covariance):
    """`compounds.fuse_compound`'s interpolation, compiled (every
    compound at every frame): markers k (X_WM (k, 4, 4), X_MS (k, 4, 4)
    the inverse of its X_SM, normalised weights (k,), most visible
    first) folded in one by one, positions linearly and rotations by
    slerp, each with its share of the accumulated weight; the (6, 6)
    covariance sum_k w_k^2 A_k C_k A_k^T (A_k the marker-to-body adjoint)
    if `has_covariance`. Returns (X_WS (4, 4), covariance (6, 6))."""
    X = np.eye(4)
    cov = np.zeros((6, 6))
    R = np.empty((3, 3))
    p = np.empty(3)
    total = 0.0
    for k in range(X_WM.shape[0]):
        X_WS = X_WM[k] @ X_MS[k]
        w = weights[k]
        if k == 0:
            R = X_WS[:3, :3].copy()
            p = X_WS[:3, 3].copy()
        else:
            share = w / (total + w)
            R = slerp(R, X_WS[:3, :3].copy(), share)
            p = (1 - share) * p + share * X_WS[:3, 3]
        total += w
        if has_covariance:
            r = np.empty(3)
            for i in range(3):
                r[i] = (
                    X_WM[k, i, 0] * X_MS[k, 0, 3]
                    + X_WM[k, i, 1] * X_MS[k, 1, 3]
                    + X_WM[k, i, 2] * X_MS[k, 2, 3]
                )
            A = np.eye(6)
            A[3, 1], A[3, 2] = r[2], -r[1]
            A[4, 0], A[4, 2] = -r[2], r[0]
            A[5, 0], A[5, 1] = r[1], -r[0]
            cov += w**2 * (A @ covariances[k] @ A.T)
    X[:3, :3] = R
    X[:3, 3] = p
    return X, cov


@njit(cache=True, error_model="numpy")
def fit_surprise(
    X_CS,
    covariance,
    misfit,
    p_pred,
    S_pred,
    R_last,
    turn_scale,
    joint_p,
    joint_P,
):
    """-2 log posterior (up to a constant) of one compound fit
    (`tracking.CompoundTracker._fit`), compiled: `misfit` plus the squared
    Mahalanobis distance of its position (X_CS (4, 4), its covariance
    (6, 6)) from the prediction p_pred with covariance S_pred (the fit's
    position covariance added here), plus its turn from R_last in units
    of `turn_scale` squared, plus, if joint_p has 3 entries, the squared
    Mahalanobis distance from the joint point (joint_P plus the fit's
    position covariance)."""
    p = X_CS[:3, 3].copy()
    C = np.ascontiguousarray(covariance[3:, 3:])
    d = p - p_pred
    score = misfit + d @ np.linalg.solve(S_pred + C, d)
    trace = 0.0
    for i in range(3):
        for j in range(3):
            trace += R_last[i, j] * X_CS[i, j]
    turn = np.arccos(min(1.0, max(-1.0, (trace - 1.0) / 2.0))) / turn_scale
    score += turn * turn
    if joint_p.shape[0] == 3:
        dj = p - joint_p
        score += dj @ np.linalg.solve(joint_P + C, dj)
    return score


@njit(cache=True, error_model="numpy")
def information_fusion(z, R, p, P):
    """Two Gaussian estimates of one point, (z, R) and (p, P) (3,) and
    (3, 3), fused in information form: (x, C) with C = (R^-1 + P^-1)^-1
    symmetrised and x = C (R^-1 z + P^-1 p) (compiled: the tracker fuses a
    joint child's markers with its parent's joint point at every frame)."""
    info_z, info_p = np.linalg.inv(R), np.linalg.inv(P)
    C = np.linalg.inv(info_z + info_p)
    C = 0.5 * (C + C.T)
    return C @ (info_z @ z + info_p @ p), C


@njit(cache=True, error_model="numpy")
def joint_point(X_WP, covariance, point, extra):
    """(position (3,), covariance (3, 3)) in the world of a point fixed in
    a body (`point` in its frame) whose pose is X_WP (4, 4) with the
    (6, 6) (rotation, translation) covariance `covariance`, plus `extra`
    (3, 3) (compiled: the tracker's joint prior at every frame)."""
    r = np.empty(3)
    for i in range(3):
        r[i] = (
            X_WP[i, 0] * point[0]
            + X_WP[i, 1] * point[1]
            + X_WP[i, 2] * point[2]
        )
    A = np.zeros((3, 6))
    # -[r]x, then the identity.
    A[0, 1], A[0, 2] = r[2], -r[1]
    A[1, 0], A[1, 2] = -r[2], r[0]
    A[2, 0], A[2, 1] = r[1], -r[0]
    A[0, 3] = A[1, 4] = A[2, 5] = 1.0
    P = A @ covariance @ A.T + extra
    return r + X_WP[:3, 3], 0.5 * (P + P.T)


def warmup():
    """Compiles the functions a simulation runs (the controller's, the
    obstacles', the posture IK's; `warmup_capture` compiles the marker
    tracker's) for the arrays the package passes (writable, C-ordered
    float64, int64 indices, bool masks)."""
    m, n = 2, 1
    J, w = np.eye(3)[:, :m].copy(), np.ones(3)
    mapped_information(np.ones((3, m)), np.eye(3), w, 0.1, 1e-3)
    distance_information_arrays(
        np.ones((1, m)), np.ones(1), np.ones(1), 0.1, 1e-3
    )
    cholesky_solve(np.eye(m), np.ones(m), True)
    k = 1
    row = np.ones(6 * n + 2 * m + 7 * k)  # as IncrementalPolicy slices it
    incremental_step(  # plain tuples, as `IncrementalPolicy` passes
        (
            row[: 3 * n].reshape(n, 3),
            row[3 * n : 6 * n].reshape(n, 3),
            row[6 * n : 6 * n + m],
            row[6 * n + m : 6 * n + 2 * m],
            row[6 * n + 2 * m : 6 * n + 2 * m + 4 * k].reshape(k, 4),
            row[6 * n + 2 * m + 4 * k :].reshape(k, 3),
        ),
        (np.zeros(m), np.zeros(3), J, np.eye(3), J.copy()),
        np.zeros((n, 3)),
        np.ones(n, dtype=bool),
        (np.zeros(3), np.zeros(3), np.zeros((m, m)), np.zeros(m)),
        (np.ones((1, m)), np.ones(1), np.ones(1)),
        (np.ones((k, 3, 3)), np.ones(k, dtype=bool), np.ones((k, 3))),
        (0.1, 1e-3, 1.0, True, -np.ones(m), np.ones(m)),
        np.ones(m),
        1.0,
        1.0,
        True,
    )
    rotation_log(np.eye(3))
    select_frames(
        np.ones((1, 3, 3)),
        np.ones(1, dtype=bool),
        np.zeros(1, dtype=np.int64),
        np.zeros(1, dtype=np.int64),
        np.ones((1, 3, 3)),
        np.ones(1, dtype=bool),
    )
    quaternion_matrix(np.array([1.0, 0.0, 0.0, 0.0]))
    quaternion_matrices(np.ones((1, 4)))
    orientation_arrays(
        np.ones((1, 4)),
        np.ones((1, 3)),
        np.ones((1, 3, 3)),
        np.ones(1, dtype=bool),
        np.ones((1, 3)),
        np.eye(3),
        1.0,
    )
    interpolate_row(np.array([0.0, 1.0]), np.ones((2, 3)), 0.5)
    interpolate_row_into(np.array([0.0, 1.0]), np.ones((2, 3)), 0.5, w)
    distance_gaussian_arrays(*np.ones((4, 1)))
    closest_in_reach(np.ones(1), np.zeros(1, dtype=np.int64), np.ones(1))
    constraint_arrays(
        np.zeros(1, dtype=np.int64),
        np.ones(1),
        np.ones(1, dtype=bool),
        np.ones((1, 3)),
        np.ones((1, 3)),
        np.zeros(1, dtype=np.int64),
        np.ones((1, 3, 3)),
        np.ones((1, 3)),
        np.ones((3, 1)),
    )
    gradients_along_normals(
        np.zeros(3),
        np.ones((3, 2)),
        np.ones((3, 2)),
        np.ones((1, 3)),
        np.ones((1, 3)),
        np.ones((1, 2)),
    )


def warmup_capture():
    """Compiles the marker tracker's functions (`core.capture`; the runs
    that capture with markers or video need them), as `warmup`."""
    K, R, t = np.eye(3), np.eye(3), np.ones(3)
    pinhole_rms(K, R, t, np.ones((4, 3)), np.ones((4, 2)))
    pose_covariance(K, R, t, np.ones((4, 3)), 1.0)
    quad = np.array([[[0.0, 9.0], [9.0, 9.0], [9.0, 0.0], [0.0, 0.0]]])
    a, u = np.linspace(0.05, 0.95, 16), np.linspace(-1.0, 1.0, 9)
    edge_samples(quad, 4.0, a, u)
    refined_edges(np.zeros((9, 9), dtype=np.uint8), quad, 4.0, a, u, 1)
    ippe_square(K, quad[0] + 1.0, 0.04)
    marker_estimates(K, quad + 1.0, np.ones(1), 0.3, 1600.0)
    lm_pose(
        K,
        np.eye(4) + 0.0,
        np.ones((4, 3)),
        np.ones((4, 2)),
        1.0,
        np.ones((0, 4, 4)),
        1,
    )
    x, P6 = np.zeros(6), np.eye(6)
    F6 = np.eye(6)
    F6.flags.writeable = False  # as `kalman.transition` keeps them
    kalman_predict(x, P6, F6, F6, 1.0, 1.0)
    kalman_update(x, P6, t, R, np.inf, 0.8)
    column_medians(np.ones((3, 3)))
    refine_edges_once(np.zeros((9, 9), dtype=np.uint8), quad, 4.0, a, u)
    information_fusion(t, R, t, R)
    joint_point(np.eye(4), np.eye(6), t, R)
    for joint_p in (t, np.zeros(0)):
        fit_surprise(
            np.eye(4), np.eye(6), 0.0, t, R, R, 1.0, joint_p, np.eye(3)
        )
    slerp(np.eye(3), np.eye(3), 0.5)
    fused_pose(
        np.ones((2, 4, 4)),
        np.ones((2, 4, 4)),
        np.ones(2),
        np.ones((2, 6, 6)),
        True,
    )
    for rotation in (R, np.zeros((0, 0))):
        region_box(
            t,
            R,
            np.eye(4),
            K,
            640,
            480,
            np.ones((4, 3)),
            rotation,
            0.1,
            3.0,
            8.0,
        )
