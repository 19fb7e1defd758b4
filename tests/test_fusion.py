"""The math of Sec. V: damped least squares, the mapping of task-space
relations to joint space (Eq. 12-13), their product (Eq. 15-16) and the
obstacle constraint (Eq. 17-18), checked against closed forms."""

import numpy as np
import pytest

from drake_imitation.core.fusion import (
    damped_least_squares,
    fuse,
    joint_gaussian,
    relations_hand_path,
    task_information,
)
from drake_imitation.core.obstacles import (
    Obstacle,
    clearance_constraint,
    obstacle_constraint,
)
from drake_imitation.core.relations import GaussianTrack, TaskModel
from drake_imitation.errors import ImitationError


def _well_conditioned(rng, k, m, low=0.5, high=2.0):
    """A random (k, m) matrix with singular values in [low, high]."""
    U, _ = np.linalg.qr(rng.normal(size=(k, k)))
    V, _ = np.linalg.qr(rng.normal(size=(m, m)))
    s = rng.uniform(low, high, size=min(k, m))
    S = np.zeros((k, m))
    S[np.arange(len(s)), np.arange(len(s))] = s
    return U @ S @ V.T


# ---------------------------------------------------------------- Eq. 12


def test_damped_least_squares_tends_to_pseudo_inverse():
    rng = np.random.default_rng(1)
    J = rng.normal(size=(3, 7))
    pinv = np.linalg.pinv(J)
    lams = [1e-1, 1e-2, 1e-3, 1e-4, 1e-5, 1e-6]
    errors = [
        np.linalg.norm(damped_least_squares(J, lam) - pinv) for lam in lams
    ]
    assert all(b < a for a, b in zip(errors, errors[1:], strict=False)), errors
    # The error is O(lambda^2): tiny at 1e-6.
    assert errors[-1] < 1e-9 * np.linalg.norm(pinv)
    np.testing.assert_allclose(
        damped_least_squares(J, 1e-6), pinv, rtol=0, atol=1e-9
    )


def test_damped_least_squares_equals_formula_by_hand():
    rng = np.random.default_rng(2)
    J = rng.normal(size=(3, 7))
    lam = 0.3
    by_hand = J.T @ np.linalg.inv(J @ J.T + lam**2 * np.eye(3))
    A = damped_least_squares(J, lam)
    assert A.shape == (7, 3)
    np.testing.assert_allclose(A, by_hand, rtol=1e-12, atol=1e-14)


def test_damped_least_squares_square_undamped_is_inverse():
    rng = np.random.default_rng(3)
    J = _well_conditioned(rng, 3, 3)
    np.testing.assert_allclose(
        damped_least_squares(J, 0.0),
        np.linalg.inv(J),
        rtol=1e-10,
        atol=1e-12,
    )


def test_joint_gaussian_is_eq_12_13():
    rng = np.random.default_rng(4)
    J = rng.normal(size=(3, 7))
    lam = 0.2
    delta = rng.normal(size=3)
    sigma = np.diag(rng.uniform(0.01, 1.0, 3))
    A = J.T @ np.linalg.inv(J @ J.T + lam**2 * np.eye(3))
    mean, cov = joint_gaussian(J, delta, sigma, lam)
    np.testing.assert_allclose(mean, A @ delta, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(cov, A @ sigma @ A.T, rtol=1e-12, atol=1e-14)
    # m > k: rank 3, no inverse (the reason for the information form).
    assert np.linalg.matrix_rank(cov) == 3


# ------------------------------------------------ Eq. 15-16, 3 joints


def _three_joint_problem(seed, num_relations=3):
    rng = np.random.default_rng(seed)
    J = _well_conditioned(rng, 3, 3)
    lam = 0.15
    sigmas = rng.uniform(0.01, 1.0, size=(num_relations, 3))
    deltas = rng.normal(scale=0.1, size=(num_relations, 3))
    sigma_r = rng.uniform(0.05, 2.0, size=3)
    delta_r = rng.normal(scale=0.2, size=3)
    return J, lam, sigmas, deltas, sigma_r, delta_r


def _paper_eq_15_16(J, lam, sigmas, deltas, sigma_r, delta_r):
    """Eq. 12-16 written out literally, with explicit inverses."""
    A = J.T @ np.linalg.inv(J @ J.T + lam**2 * np.eye(3))
    info = np.linalg.inv(np.diag(sigma_r))
    vec = np.linalg.inv(np.diag(sigma_r)) @ delta_r  # Eq. 14 term
    for sigma, delta in zip(sigmas, deltas, strict=True):
        delta_t = A @ delta  # Eq. 12
        sigma_t = A @ np.diag(sigma) @ A.T  # Eq. 13
        info = info + np.linalg.inv(sigma_t)
        vec = vec + np.linalg.inv(sigma_t) @ delta_t
    sigma_hat = np.linalg.inv(info)  # Eq. 16
    return sigma_hat @ vec, sigma_hat  # Eq. 15 minus q_t


@pytest.mark.parametrize("seed", [10, 11, 12])
def test_three_joint_fusion_equals_eq_15_16(seed):
    J, lam, sigmas, deltas, sigma_r, delta_r = _three_joint_problem(seed)
    expected_step, expected_cov = _paper_eq_15_16(
        J, lam, sigmas, deltas, sigma_r, delta_r
    )
    precisions = 1.0 / sigmas
    task = task_information(
        J, precisions.sum(axis=0), (precisions * deltas).sum(axis=0), lam
    )
    joint = (np.diag(1.0 / sigma_r), delta_r / sigma_r)
    step, cov = fuse([task, joint], rest_variance=np.inf)
    np.testing.assert_allclose(step, expected_step, rtol=1e-9, atol=0)
    np.testing.assert_allclose(cov, expected_cov, rtol=1e-9, atol=1e-15)


@pytest.mark.parametrize("seed", [20, 21])
def test_three_joint_fusion_one_relation_at_a_time(seed):
    J, lam, sigmas, deltas, sigma_r, delta_r = _three_joint_problem(
        seed, num_relations=4
    )
    expected_step, expected_cov = _paper_eq_15_16(
        J, lam, sigmas, deltas, sigma_r, delta_r
    )
    terms = [
        task_information(J, 1.0 / s, d / s, lam)
        for s, d in zip(sigmas, deltas, strict=True)
    ]
    terms.append((np.diag(1.0 / sigma_r), delta_r / sigma_r))
    step, cov = fuse(terms, rest_variance=np.inf)
    np.testing.assert_allclose(step, expected_step, rtol=1e-9, atol=0)
    np.testing.assert_allclose(cov, expected_cov, rtol=1e-9, atol=1e-15)


def test_three_joint_single_relation_maps_exactly():
    """One relation alone on a square J: step = A Delta, cov = A S A^T."""
    rng = np.random.default_rng(30)
    J = _well_conditioned(rng, 3, 3)
    lam = 0.2
    sigma = rng.uniform(0.01, 1.0, 3)
    delta = rng.normal(size=3)
    A = J.T @ np.linalg.inv(J @ J.T + lam**2 * np.eye(3))
    step, cov = fuse(
        [task_information(J, 1.0 / sigma, delta / sigma, lam)], np.inf
    )
    np.testing.assert_allclose(step, A @ delta, rtol=1e-9)
    np.testing.assert_allclose(
        cov, A @ np.diag(sigma) @ A.T, rtol=1e-9, atol=1e-15
    )


# ------------------------------------------------------- 7 joints


def _seven_joint_problem(seed):
    rng = np.random.default_rng(seed)
    J = _well_conditioned(rng, 3, 7)
    sigmas = rng.uniform(1e-4, 1e-2, size=(3, 3))
    deltas = rng.normal(scale=0.05, size=(3, 3))
    return J, sigmas, deltas


def test_seven_joints_task_only_without_rest_prior_is_singular():
    undetected = []
    for seed in range(200):
        J, sigmas, deltas = _seven_joint_problem(seed)
        p = 1.0 / sigmas
        term = task_information(J, p.sum(axis=0), (p * deltas).sum(axis=0), 0.1)
        assert np.linalg.matrix_rank(term[0]) == 3
        try:
            step, _ = fuse([term], rest_variance=np.inf)
        except np.linalg.LinAlgError:
            continue
        undetected.append((seed, float(np.abs(step).max())))
    assert undetected == []


def test_seven_joints_task_only_is_rank_deficient_information():
    """The reason a rest prior is needed: Lambda has rank 3 of 7 and its
    range is the row space of J."""
    J, sigmas, deltas = _seven_joint_problem(0)
    p = 1.0 / sigmas
    Lambda, eta = task_information(
        J, p.sum(axis=0), (p * deltas).sum(axis=0), 0.1
    )
    np.testing.assert_allclose(Lambda, Lambda.T, atol=1e-9 * abs(Lambda).max())
    assert np.linalg.matrix_rank(Lambda) == 3
    null = np.linalg.svd(J)[2][3:]  # (4, 7) basis of J's null space
    np.testing.assert_allclose(
        Lambda @ null.T, 0.0, atol=1e-9 * abs(Lambda).max()
    )
    np.testing.assert_allclose(null @ eta, 0.0, atol=1e-9 * abs(eta).max())


def test_seven_joints_rest_prior_solves_the_task():
    J, sigmas, deltas = _seven_joint_problem(40)
    p = 1.0 / sigmas
    # Closed form: the precision-weighted mean displacement, per axis.
    target = (deltas / sigmas).sum(axis=0) / (1.0 / sigmas).sum(axis=0)
    errors = []
    for rest_variance, lam in [
        (1e-2, 1e-1),
        (1.0, 1e-2),
        (1e2, 1e-3),
        (1e4, 1e-4),
    ]:
        term = task_information(J, p.sum(axis=0), (p * deltas).sum(axis=0), lam)
        step, cov = fuse([term], rest_variance=rest_variance)
        assert np.all(np.isfinite(step)) and np.all(np.isfinite(cov))
        errors.append(np.linalg.norm(J @ step - target))
    assert all(b < a for a, b in zip(errors, errors[1:], strict=False)), errors
    np.testing.assert_allclose(J @ step, target, rtol=1e-6, atol=1e-8)
    # The rest prior picks the minimum-norm joint step.
    np.testing.assert_allclose(
        step, np.linalg.pinv(J) @ target, rtol=1e-5, atol=1e-8
    )


# ------------------------------------------ product of two Gaussians


def test_product_of_two_diagonal_gaussians_is_textbook():
    rng = np.random.default_rng(50)
    mu1, mu2 = rng.normal(size=3), rng.normal(size=3)
    s1, s2 = rng.uniform(0.1, 2.0, 3), rng.uniform(0.1, 2.0, 3)
    eye = np.eye(3)  # PointKinematics: J = I
    terms = [
        task_information(eye, 1.0 / s1, mu1 / s1, 0.0),
        task_information(eye, 1.0 / s2, mu2 / s2, 0.0),
    ]
    mean, cov = fuse(terms, rest_variance=np.inf)
    expected_mean = (mu1 / s1 + mu2 / s2) / (1.0 / s1 + 1.0 / s2)
    expected_var = 1.0 / (1.0 / s1 + 1.0 / s2)
    np.testing.assert_allclose(mean, expected_mean, rtol=1e-12)
    np.testing.assert_allclose(
        cov, np.diag(expected_var), rtol=1e-12, atol=1e-15
    )


def test_product_of_two_one_dimensional_gaussians():
    mu1, s1, mu2, s2 = 0.3, 0.04, -0.5, 0.25
    one = np.eye(1)
    mean, cov = fuse(
        [
            task_information(one, [1.0 / s1], [mu1 / s1], 0.0),
            task_information(one, [1.0 / s2], [mu2 / s2], 0.0),
        ]
    )
    expected = (mu1 / s1 + mu2 / s2) / (1.0 / s1 + 1.0 / s2)
    np.testing.assert_allclose(mean, [expected], rtol=1e-12)
    np.testing.assert_allclose(cov, [[1.0 / (1.0 / s1 + 1.0 / s2)]], rtol=1e-12)


def test_rest_prior_is_one_more_gaussian():
    """A finite rest variance is the product with N(0, rest_variance)."""
    mu, s, rho = np.array([0.2, -0.1, 0.4]), np.array([0.5, 1.0, 2.0]), 3.0
    mean, cov = fuse([task_information(np.eye(3), 1.0 / s, mu / s, 0.0)], rho)
    np.testing.assert_allclose(
        mean, (mu / s) / (1.0 / s + 1.0 / rho), rtol=1e-12
    )
    np.testing.assert_allclose(
        np.diag(cov), 1.0 / (1.0 / s + 1.0 / rho), rtol=1e-12
    )


# ------------------------------------------------------ Eq. 17-18


@pytest.mark.parametrize("length_scale", [1.0, 0.4])
def test_obstacle_constraint_direction_magnitude_and_variance(length_scale):
    rng = np.random.default_rng(60)
    centre = np.array([0.4, -0.2, 0.9])
    obstacle = Obstacle(
        position=tuple(centre),
        alpha=0.07,
        beta=2e-3,
        length_scale=length_scale,
    )
    variances = []
    for d in [0.01, 0.1, 0.3, 0.6, 1.0, 1.5]:
        u = rng.normal(size=3)
        u /= np.linalg.norm(u)
        point = centre + d * u
        displacement, variance = obstacle_constraint(point, obstacle)
        # Eq. 17 as a relation mean through Eq. 11: stand alpha away, so a
        # push of (alpha - d) away from the obstacle inside alpha, and no
        # pull beyond it (one-sided, a potential field).
        np.testing.assert_allclose(
            displacement, max(0.07 - d, 0.0) * u, rtol=1e-12, atol=1e-15
        )
        np.testing.assert_allclose(
            variance, 2e-3 * np.exp(d**2 / length_scale**2), rtol=1e-12
        )
        variances.append(float(np.squeeze(variance)))
    assert all(b > a for a, b in zip(variances, variances[1:], strict=False))


def test_obstacle_constraint_at_the_centre_is_finite():
    obstacle = Obstacle(position=(1.0, 2.0, 3.0), alpha=0.1, beta=1e-3)
    displacement, variance = obstacle_constraint(
        np.array([1.0, 2.0, 3.0]), obstacle
    )
    assert np.all(np.isfinite(displacement))
    assert np.isfinite(variance)
    np.testing.assert_allclose(np.linalg.norm(displacement), 0.1, rtol=1e-12)
    np.testing.assert_allclose(variance, 1e-3, rtol=1e-12)


def test_obstacle_constraint_far_away_does_not_overflow():
    obstacle = Obstacle(position=(0.0, 0.0, 0.0), alpha=0.1, beta=1e-3)
    displacement, variance = obstacle_constraint(
        np.array([100.0, 0.0, 0.0]), obstacle
    )
    np.testing.assert_allclose(displacement, [0.0, 0.0, 0.0], atol=1e-15)
    assert np.isfinite(variance) and variance > 1e100


def test_clearance_constraint_pushes_to_alpha_inside_only():
    n = np.array([0.0, 0.6, 0.8])
    for d, push in [
        (-0.02, 0.07),
        (0.0, 0.05),
        (0.03, 0.02),
        (0.05, 0.0),
        (0.2, 0.0),
    ]:
        displacement, variance = clearance_constraint(d, n, 0.05, 1e-3, 0.5)
        np.testing.assert_allclose(displacement, push * n, atol=1e-15)
        # Inside (d < 0) the variance stays at its contact value beta.
        np.testing.assert_allclose(
            variance, 1e-3 * np.exp((max(d, 0.0) / 0.5) ** 2)
        )


def test_clearance_push_does_not_fade_deeper_inside():
    # The information pushing a point out, (alpha - d) / variance, grows as
    # the point sinks deeper: with exp(d^2 / l^2) for d < 0 it would fall
    # (at l = 3 cm, to a ninth by 5 cm deep).
    n = np.array([0.0, 0.0, 1.0])
    information = []
    for d in [0.02, 0.0, -0.01, -0.03, -0.05, -0.2]:
        displacement, variance = clearance_constraint(d, n, 0.06, 1e-6, 0.03)
        information.append(displacement[2] / variance)
    assert all(
        b > a for a, b in zip(information, information[1:], strict=False)
    )


@pytest.mark.parametrize(
    "kwargs",
    [
        {"alpha": 0.0},
        {"alpha": -0.1},
        {"beta": 0.0},
        {"beta": -1e-3},
        {"alpha": float("nan")},
        {"length_scale": 0.0},
        {"position": (0.0, 0.0)},
        {"position": (0.0, float("nan"), 0.0)},
        {"position": (0.0, 0.0, float("inf"))},
    ],
)
def test_bad_obstacle_raises(kwargs):
    arguments = {"position": (0.0, 0.0, 1.0), **kwargs}
    with pytest.raises(ImitationError):
        Obstacle(**arguments)


def test_relations_hand_path_weights_each_relation_by_its_precision():
    """Two relations place the hand: the tight one (variance 1e-4) wins
    per axis by its precision; a carried object moves with the hand."""
    times = np.array([0.0, 1.0, 2.0])
    tight, loose = np.full((3, 3), 1e-4), np.full((3, 3), 1e-2)
    loose[:, 2] = 1e-4  # on z both are as tight
    model = TaskModel(
        duration=2.0,
        relations={
            "cup": GaussianTrack(times, np.zeros((3, 3)), tight),
            "target": GaussianTrack(times, np.full((3, 3), 0.1), loose),
        },
    )
    cup = np.array([[0.3, 0.0, 0.8], [0.4, 0.1, 0.9], [0.5, 0.2, 0.9]])
    target = np.tile([0.6, 0.3, 0.8], (3, 1))
    path = relations_hand_path(model, times, {"cup": cup, "target": target})
    w = np.array([1e4, 1e2])
    for k in range(3):
        for j in range(3):
            weights = w if j < 2 else np.array([1e4, 1e4])
            expected = (
                weights @ [cup[k, j], target[k, j] - 0.1]
            ) / weights.sum()
            assert path[k, j] == pytest.approx(expected, abs=1e-12)
    with pytest.raises(ImitationError, match=r"objects\['cup'\]"):
        relations_hand_path(model, times, {"cup": cup[:2], "target": target})
