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
are numba-compiled functions on arrays in `kernels` (`mapped_information`,
`distance_information_arrays`, `cholesky_solve`, and `incremental_step`,
the whole step of `reproduction.IncrementalPolicy`): one definition, which
the functions here, taking any array-like, wrap.
"""

import numpy as np

from drake_imitation.core.kernels import (
    NOT_FINITE,
    SINGULAR,
    cholesky_solve,
    distance_information_arrays,
    mapped_information,
)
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
    jacobian,
    precision,
    weighted_displacement,
    damping,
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
        J,
        np.diag(P) if P.ndim == 1 else np.ascontiguousarray(P),
        np.asarray(weighted_displacement, dtype=float),
        float(damping),
        float(singular_value_floor),
    )


def distance_information(
    gradients, displacements, variances, damping, singular_value_floor=1e-3
):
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
        np.asarray(variances, dtype=float),
        float(damping),
        float(singular_value_floor),
    )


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
        np.asarray(eta, dtype=float),
        bool(covariance),
    )
    check_status(status, "solve_information: information or eta")
    return mean, inverse if covariance else None


def check_status(status, inputs):
    """Raises for a compiled solve's status: np.linalg.LinAlgError for
    SINGULAR, ImitationError naming `inputs` for NOT_FINITE."""
    if status == SINGULAR:
        raise np.linalg.LinAlgError(
            "the fused information is singular or not positive definite: "
            "some joint directions are unconstrained (add a rest prior)"
        )
    if status == NOT_FINITE:
        raise ImitationError(f"{inputs}: not finite (NaN or inf)")


def relations_hand_path(model, times, objects):
    """The hand path the learned relations ask for, in task space.

    Each relation l_i = x_i - x_E puts the end effector at x_i(t) -
    mean_i(t) with variance var_i(t) (diagonal); their product, per time
    and axis, is the information-weighted mean of those positions: the
    relations' own answer, before any arm, joint relation or obstacle.

    Args:
        model: A `TaskModel`.
        times: (T,) model times, seconds.
        objects: mapping relation name -> (T, 3) object positions at
            `times` (an object carried by the hand moves with it).

    Returns:
        (T, 3) end-effector positions, metres.
    """
    times = np.asarray(times, dtype=float)
    information = np.zeros((len(times), 3))
    weighted = np.zeros((len(times), 3))
    for name, track in model.relations.items():
        positions = np.asarray(objects[name], dtype=float)
        if positions.shape != (len(times), 3):
            raise ImitationError(
                f"objects[{name!r}] must have shape ({len(times)}, 3), got "
                f"{positions.shape}"
            )
        precision = 1.0 / np.maximum(track.variance(times), 1e-12)
        information += precision
        weighted += precision * (positions - track.mean(times))
    return weighted / information
