"""Task-space relations mapped to joint space and fused (Eq. 12-16).

Each learned relation gives a Gaussian over the end effector's next
displacement in task space, N(Delta_i, Sigma_i). Damped least squares
(Buss and Kim, the paper's [5]) maps it to joint space through

    A = J^T (J J^T + lambda^2 I)^-1                       (Eq. 12, 13)

(the paper prints J(J J^T + lambda^2 I)^-1, which only type-checks as
J^T(...)), giving N(A Delta_i, A Sigma_i A^T). For an arm with more joints
than task dimensions that covariance has rank 3 and no inverse, so the
product of Gaussians (Eq. 15-16) is formed in information form with the
pseudo-inverse of the mapped covariance:

    Lambda_i = A^+T Sigma_i^-1 A^+,   eta_i = A^+T Sigma_i^-1 Delta_i,

with A^+ = U diag((s^2 + lambda^2) / s) V^T = (I + lambda^2 (J J^T)^-1) J
from the SVD J = U diag(s) V^T.
For a square, non-singular J this is exactly Eq. 15-16; otherwise it is the
same Gaussian restricted to the directions the relation constrains. A weak
"rest" prior (joint displacement zero, variance `rest_variance`) makes the
fused information invertible when the relations leave joint directions free
(the null space of a redundant arm with joint constraints switched off).

Pure numpy, no pydrake. The formulas the controller runs at every update
are numba-compiled functions on arrays (`mapped_information`,
`distance_information_arrays`, `cholesky_solve`, and `incremental_step`,
the whole step of `reproduction.IncrementalPolicy`): one definition, which
the functions taking any array-like wrap. `incremental_step` lives here
because it calls the others: numba's on-disk cache of a compiled function
is checked against its own file only, so a compiled function that called
another module's would keep running that module's old code after an edit
(a test checks that none does).

numba compiles each function at its first call: about 15 s in all on a new
checkout or after an edit, then it loads them from its on-disk cache
(`__pycache__`, or `NUMBA_CACHE_DIR`) in about 0.2 s. Each module compiles
its functions when it is imported (`_compile_ahead`), on small arrays of
the types the package passes, so that no timed run (a simulation, the
planner's budget, the bench) times the compiler; a test checks that a
simulation compiles nothing more.
"""

import numpy as np
from numba import njit

from drake_imitation.errors import ImitationError


def damped_least_squares(jacobian, damping):
    """The damped least-squares map A = J^T (J J^T + lambda^2 I)^-1 (Eq. 12).

    Args:
        jacobian: (k, m) task Jacobian J.
        damping: lambda >= 0.

    Returns:
        (m, k) matrix A; A @ Delta is the joint displacement for a task
        displacement Delta. As lambda -> 0 it tends to the pseudo-inverse.
    """
    J = np.asarray(jacobian, dtype=float)
    k = J.shape[0]
    return J.T @ np.linalg.inv(J @ J.T + damping**2 * np.eye(k))


def joint_gaussian(jacobian, displacement, covariance, damping):
    """A task-space Gaussian mapped to joint space, literally Eq. 12-13.

    Args:
        jacobian: (k, m) J.
        displacement: (k,) task-space displacement Delta_i (Eq. 11).
        covariance: (k, k) Sigma_i.
        damping: lambda.

    Returns:
        (mean (m,), covariance (m, m)) of the joint displacement. The
        covariance is singular when m > k.
    """
    A = damped_least_squares(jacobian, damping)
    return A @ displacement, A @ np.asarray(covariance) @ A.T


def task_information(
    jacobian, precision, weighted_displacement, damping,
    singular_value_floor=1e-3,
):
    """Joint-space information of a task-space Gaussian (Eq. 12-13).

    Relations that act on the same point (they share J) combine in task space
    first: `precision` = sum_i Sigma_i^-1 and `weighted_displacement` =
    sum_i Sigma_i^-1 Delta_i. Mapping the sum equals summing the mapped
    relations, so the controller maps once per point, not once per relation.

    Args:
        jacobian: (k, m) J.
        precision: (k,) diagonal or (k, k) full task-space information.
        weighted_displacement: (k,) information vector Sigma^-1 Delta.
        damping: lambda of the damped least squares.
        singular_value_floor: singular values of J below this count as
            this in the damping term, so a singular J gives a finite
            information.

    Returns:
        (Lambda (m, m), eta (m,)): information matrix and vector in joint
        space, Lambda = A^+T Sigma^-1 A^+ and eta = A^+T Sigma^-1 Delta.
    """
    J = np.ascontiguousarray(jacobian, dtype=float)
    P = np.asarray(precision, dtype=float)
    return mapped_information(
        J, np.diag(P) if P.ndim == 1 else np.ascontiguousarray(P),
        np.asarray(weighted_displacement, dtype=float), float(damping),
        float(singular_value_floor))


@njit(cache=True, error_model="numpy")
def mapped_information(J, P, w, damping, singular_value_floor):
    """`task_information` on arrays: J (k, m), P (k, k), w (k,) (compiled;
    the controller's step calls it)."""
    # A^+ = U diag((s^2 + lambda^2)/s) V^T = N J with N = U diag(1 +
    # lambda^2 / s^2) U^T, and (s^2, U) the eigen-decomposition of the small
    # J J^T: cheaper than an SVD of J. Squared singular values below floor^2
    # are raised to it, so a singular J stays finite.
    eigenvalues, U = np.linalg.eigh(J @ J.T)
    scale = 1.0 + damping**2 / np.maximum(eigenvalues,
                                         singular_value_floor**2)
    NJ = ((U * scale) @ U.T) @ J  # A^+
    return NJ.T @ (P @ NJ), NJ.T @ w


def distance_information(gradients, displacements, variances, damping,
                         singular_value_floor=1e-3):
    """The summed joint-space information of Gaussians on distances (the
    whole-body obstacle constraints, Eq. 17-18, which act on a point's
    distance to an obstacle only), all at once.

    Constraint i asks its distance to change by `displacements[i]`, with
    variance `variances[i]`; `gradients[i]` = J_i^T n_i is the distance's
    gradient in q. Damped least squares in one dimension (Eq. 12-13) gives
    A^+ = c g^T with c = 1 + lambda^2 / max(|g|^2, floor^2), so

        Lambda = sum_i c_i^2 g_i g_i^T / var_i,
        eta = sum_i c_i displacement_i g_i / var_i,

    equal to `task_information` of the normal-projected Jacobian n n^T J
    with precision 1 / var_i (a test checks it), without its two null
    directions.

    Args:
        gradients: (k, m) g_i.
        displacements: (k,) wanted change of each distance, metres.
        variances: (k,) m^2.
        damping: lambda.
        singular_value_floor: see `task_information`.

    Returns:
        (Lambda (m, m), eta (m,)).
    """
    return distance_information_arrays(
        np.ascontiguousarray(gradients, dtype=float),
        np.asarray(displacements, dtype=float),
        np.asarray(variances, dtype=float), float(damping),
        float(singular_value_floor))


@njit(cache=True, error_model="numpy")
def distance_information_arrays(g, displacements, variances, damping,
                                singular_value_floor):
    """`distance_information` on arrays (compiled; the controller's step
    calls it)."""
    squared = (g * g).sum(axis=1)
    c = 1.0 + damping**2 / np.maximum(squared, singular_value_floor**2)
    weight = c / variances
    return g.T @ ((weight * c)[:, None] * g), g.T @ (weight * displacements)


def fuse(information_terms, rest_variance=np.inf):
    """The product of joint-space Gaussians in information form (Eq. 15-16).

    Args:
        information_terms: iterable of (Lambda (m, m), eta (m,)) pairs, one
            per constraint (task relations, joint relation, obstacles).
        rest_variance: variance of a zero-displacement prior added to every
            joint; np.inf adds none (then the terms must be full rank).

    Returns:
        (mean displacement (m,), covariance Sigma_hat (m, m)). The next
        configuration is q_t + mean (Eq. 15), Sigma_hat is Eq. 16.

    Raises:
        np.linalg.LinAlgError: if the fused information is singular.
    """
    terms = list(information_terms)
    Lambda = sum(L for L, _ in terms)
    eta = sum(e for _, e in terms)
    if np.isfinite(rest_variance):
        Lambda = Lambda + np.eye(len(eta)) / rest_variance
    return solve_information(Lambda, eta)


def solve_information(information, eta, covariance=True):
    """Mean and covariance of a Gaussian in information form.

    Args:
        information: (m, m) symmetric positive definite Lambda.
        eta: (m,) information vector.
        covariance: Also compute Lambda^-1 (else None is returned for it).

    Returns:
        (Lambda^-1 eta, Lambda^-1 or None), by a Cholesky factorisation.

    Raises:
        np.linalg.LinAlgError: if Lambda is not positive definite.
    """
    mean, inverse, status = cholesky_solve(
        np.ascontiguousarray(information, dtype=float),
        np.asarray(eta, dtype=float), bool(covariance))
    check_status(status, "solve_information: information or eta")
    return mean, inverse if covariance else None


SOLVED, SINGULAR, NOT_FINITE = 0, 1, 2  # what the compiled solves return


def check_status(status, inputs):
    """Raises for a compiled solve's status: np.linalg.LinAlgError for
    SINGULAR, ImitationError naming `inputs` for NOT_FINITE."""
    if status == SINGULAR:
        raise np.linalg.LinAlgError(
            "the fused information is singular or not positive definite: "
            "some joint directions are unconstrained (add a rest prior)")
    if status == NOT_FINITE:
        raise ImitationError(f"{inputs}: not finite (NaN or inf)")


@njit(cache=True, error_model="numpy")
def cholesky_solve(information, eta, covariance):
    """`solve_information` on arrays (compiled; the step calls it): (mean,
    Lambda^-1 or a (0, 0) array, SOLVED, SINGULAR if Lambda is not positive
    definite, or NOT_FINITE). Lambda's lower triangle is read: it is
    symmetric."""
    m = len(eta)
    if not (np.all(np.isfinite(information)) and np.all(np.isfinite(eta))):
        return np.zeros(m), np.zeros((0, 0)), NOT_FINITE
    try:
        L = np.linalg.cholesky(information)
    except Exception:  # not positive definite
        return np.zeros(m), np.zeros((0, 0)), SINGULAR
    # A Cholesky factor of a numerically singular matrix can succeed with a
    # pivot at rounding level: reject a pivot ratio below 1e-7 (condition
    # number above 1e14), where the solution would be rounding noise.
    pivots = np.diag(L)
    if pivots.min() <= 1e-7 * pivots.max():
        return np.zeros(m), np.zeros((0, 0)), SINGULAR
    mean = np.linalg.solve(L.T, np.linalg.solve(L, eta))
    if not covariance:
        return mean, np.zeros((0, 0)), SOLVED
    inverse_factor = np.linalg.inv(L)
    return mean, inverse_factor.T @ inverse_factor, SOLVED


@njit(cache=True, error_model="numpy")
def incremental_step(row, q, x_E, J, objects, free, task_precision,
                     task_weighted, information, eta, gradients, pushes,
                     variances, damping, singular_value_floor,
                     rest_precision, joint_constraints, reach, lower, upper,
                     covariance):
    """`reproduction.IncrementalPolicy.step` on arrays (compiled: it runs
    at 1 kHz in the controller): (q_next, Sigma_hat or a (0, 0) array,
    status: SOLVED, SINGULAR or NOT_FINITE).

    `row` is the learned table at t + 1 (relation means, variances, joint
    means, variances); `task_precision`, `task_weighted` (3,) and
    `information`, `eta` are Gaussians already summed in task and joint
    space, which the relations, the distance constraints, the rest prior
    and the joint relation join.
    """
    n, m = len(objects), len(q)
    n3 = 3 * n
    if not (np.isfinite(row).all() and np.isfinite(q).all()
            and np.isfinite(x_E).all() and np.isfinite(J).all()
            and np.isfinite(objects).all()
            and np.isfinite(task_precision).all()
            and np.isfinite(task_weighted).all()
            and np.isfinite(information).all() and np.isfinite(eta).all()
            and np.isfinite(gradients).all() and np.isfinite(pushes).all()
            and np.isfinite(variances).all()):
        return q.copy(), np.zeros((0, 0)), NOT_FINITE
    information, eta = information.copy(), eta.copy()
    # Eq. 11: the end-effector displacement each relation asks for, summed
    # in task space with its precision (a held object's relation asks
    # nothing: it moves with the end effector).
    task_precision = task_precision.copy()
    task_weighted = task_weighted.copy()
    for i in range(n):
        if free[i]:
            for a in range(3):
                precision = 1.0 / row[n3 + 3 * i + a]
                task_precision[a] += precision
                task_weighted[a] += precision * (
                    objects[i, a] - x_E[a] - row[3 * i + a])
    if n or task_precision.any():  # Eq. 12-13
        L, e = mapped_information(J, np.diag(task_precision), task_weighted,
                                  damping, singular_value_floor)
        information = information + L
        eta = eta + e
    if len(gradients):  # the whole-body obstacle constraints
        L, e = distance_information_arrays(
            gradients, pushes, variances, damping, singular_value_floor)
        information = information + L
        eta = eta + e
    for j in range(m):
        information[j, j] += rest_precision
    if joint_constraints:  # Eq. 14: the joint relation, in joint space
        for j in range(m):
            precision = 1.0 / row[2 * n3 + m + j]
            information[j, j] += precision
            eta[j] += precision * (row[2 * n3 + j] - q[j])
    step, sigma, status = cholesky_solve(  # Eq. 15-16
        information, eta, covariance)
    q_next = np.minimum(np.maximum(q + np.minimum(np.maximum(
        step, -reach), reach), lower), upper)
    return q_next, sigma, status


def _compile_ahead():
    """Compiles this module's functions for the arrays the package passes
    (writable, C-ordered float64; see the module docstring)."""
    m, n = 2, 1
    J, w = np.eye(3)[:, :m].copy(), np.ones(3)
    mapped_information(np.ones((3, m)), np.eye(3), w, 0.1, 1e-3)
    distance_information_arrays(np.ones((1, m)), np.ones(1), np.ones(1), 0.1,
                                1e-3)
    cholesky_solve(np.eye(m), np.ones(m), True)
    incremental_step(  # row: n relation means, variances, m joint ones
        np.ones(6 * n + 2 * m), np.zeros(m), np.zeros(3), J, np.zeros((n, 3)),
        np.ones(1, dtype=bool), np.zeros(3), np.zeros(3), np.zeros((m, m)),
        np.zeros(m), np.ones((1, m)), np.ones(1), np.ones(1), 0.1, 1e-3, 1.0,
        True, np.ones(m), -np.ones(m), np.ones(m), True)


_compile_ahead()
