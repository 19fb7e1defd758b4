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

with A^+ = U diag((s^2 + lambda^2) / s) V^T from the SVD J = U diag(s) V^T.
For a square, non-singular J this is exactly Eq. 15-16; otherwise it is the
same Gaussian restricted to the directions the relation constrains. A weak
"rest" prior (joint displacement zero, variance `rest_variance`) makes the
fused information invertible when the relations leave joint directions free
(the null space of a redundant arm with joint constraints switched off).

Pure numpy; no pydrake.
"""

import numpy as np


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
        singular_value_floor: singular values of J below this are raised to
            it, so a singular J gives a large but finite information.

    Returns:
        (Lambda (m, m), eta (m,)): information matrix and vector in joint
        space, Lambda = A^+T Sigma^-1 A^+ and eta = A^+T Sigma^-1 Delta.
    """
    J = np.asarray(jacobian, dtype=float)
    U, s, Vt = np.linalg.svd(J, full_matrices=False)
    s = np.maximum(s, singular_value_floor)
    # Rows of B = A^+ = U diag((s^2 + lambda^2) / s) V^T, written as
    # B = (U * d) @ Vt; then Lambda = B^T P B and eta = B^T w.
    B = (U * ((s * s + damping**2) / s)) @ Vt
    P = np.asarray(precision, dtype=float)
    PB = P[:, None] * B if P.ndim == 1 else P @ B
    return B.T @ PB, B.T @ np.asarray(weighted_displacement, dtype=float)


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
    covariance = np.linalg.inv(Lambda)
    return covariance @ eta, covariance
