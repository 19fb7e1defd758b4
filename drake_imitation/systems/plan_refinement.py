"""Refinement of a global plan by a quadratic programme (Drake's
`MathematicalProgram`).

A* on the layered roadmap (`core.planning.roadmap.plan_global`) finds the
cheapest sequence of *sampled* configurations: it knows which way round the
obstacles to go, but its steps jump between samples. Around that sequence,
Eq. 20 and the smoothness term are a convex quadratic in q_1..T, so the
continuous optimum within a trust region around the A* plan is one QP:

    min  sum_t (q_t - q_hat_t)^T Sigma_hat_t^-1 (q_t - q_hat_t)
         + sum_t |(q_t+1 - q_t) - (q_hat_t+1 - q_hat_t)|^2 / sigma_s^2
    s.t. q_0 fixed; |q_t - q*_t| <= r (the trust region around A*'s q*);
         joint limits; |q_t+1 - q_t| <= v_max dt; the steps where the
         gripper closes or opens stay at the A* plan.

Collisions are not in the QP: the refined motion is checked edge by edge,
and the trust region of the steps around an edge that collides is halved
for the next solve (towards the A* plan, which is collision-free), until
the whole motion is free; the A* plan itself is the answer if that takes
more than `attempts` solves.
"""

import dataclasses
import time

import numpy as np
from pydrake.solvers import MathematicalProgram, Solve

from drake_imitation.core.planning.roadmap import mahalanobis_cost


def refine_plan(
    plan,
    gaussians,
    checker,
    *,
    smoothness_sigma,
    position_lower_limits,
    position_upper_limits,
    velocity_limits,
    trust_radius=0.1,
    attempts=8,
):
    """The QP refinement of a `GlobalPlan` (see the module's docstring).

    Args:
        plan: The A* `GlobalPlan`.
        gaussians: The `TaskGaussians` it was planned on.
        checker: The collision checker of the planning (`edge_free`).
        smoothness_sigma: rad, as in `PlannerSettings`.
        position_lower_limits, position_upper_limits, velocity_limits: (m,).
        trust_radius: rad; the trust region's half-width per joint.
        attempts: QP solves at most.

    Returns:
        A `GlobalPlan`: the refined one (`refined` True) or `plan` itself.
    """
    start = time.perf_counter()
    T = len(plan.time) - 1
    closed = np.nan_to_num(gaussians.gripper) > 0.5
    pinned = np.zeros(T + 1, dtype=bool)
    pinned[0] = True
    pinned[1:] = closed[1:] != closed[:-1]
    carrying = gaussians.carrying
    radius = np.where(pinned, 0.0, float(trust_radius))
    for _ in range(attempts):
        q = _solve(
            plan,
            gaussians,
            radius,
            smoothness_sigma,
            position_lower_limits,
            position_upper_limits,
            velocity_limits,
        )
        if q is None:
            break
        colliding = [
            t
            for t in range(T)
            if not checker.edge_free(
                q[t], q[t + 1], bool(carrying[t] or carrying[t + 1])
            )
        ]
        if not colliding:
            eq20 = float(
                sum(
                    mahalanobis_cost(
                        q[t], gaussians.mean[t], gaussians.information[t]
                    )
                    for t in range(1, T + 1)
                )
            )
            return dataclasses.replace(
                plan,
                q=q,
                eq20_cost=eq20,
                refined=True,
                planning_s=plan.planning_s + time.perf_counter() - start,
            )
        for t in colliding:  # closer to the A* plan around it
            radius[max(t - 1, 0) : t + 3] /= 4
    return dataclasses.replace(
        plan, planning_s=plan.planning_s + time.perf_counter() - start
    )


def _solve(plan, gaussians, radius, sigma, lower, upper, velocity):
    T, m = plan.q.shape[0] - 1, plan.q.shape[1]
    prog = MathematicalProgram()
    q = prog.NewContinuousVariables(T + 1, m, "q")
    eye = np.eye(m)
    for t in range(T + 1):
        prog.AddBoundingBoxConstraint(
            np.maximum(lower, plan.q[t] - radius[t]),
            np.minimum(upper, plan.q[t] + radius[t]),
            q[t],
        )
        if t == 0:
            continue
        prog.AddQuadraticErrorCost(
            gaussians.information[t], gaussians.mean[t], q[t]
        )
        step = np.hstack([-eye, eye])
        dt = gaussians.time[t] - gaussians.time[t - 1]
        prog.Add2NormSquaredCost(
            step / sigma,
            (gaussians.mean[t] - gaussians.mean[t - 1]) / sigma,
            np.concatenate([q[t - 1], q[t]]),
        )
        prog.AddLinearConstraint(
            step,
            -velocity * dt,
            velocity * dt,
            np.concatenate([q[t - 1], q[t]]),
        )
    result = Solve(prog)
    if not result.is_success():
        return None
    return result.GetSolution(q)


__all__ = ["refine_plan"]
