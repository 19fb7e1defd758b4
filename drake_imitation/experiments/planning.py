"""The global reproduction of a scenario (Sec. V-C) on its Drake arm.

Puts the pieces around the core planner (`core.planning.roadmap`) together
for one scenario: the combined Gaussians along the task on the imitator's
`PlantKinematics`, the collision checks of the imitator among the
scenario's obstacles (`collision_checking.ArmCollisionChecker`, with the
carried object as a sphere where the rollout holds it), the search, and
the QP refinement of the found plan (`plan_refinement`).
"""

import numpy as np

from drake_imitation.core.planning.roadmap import (
    combined_gaussians,
    plan_global,
)
from drake_imitation.experiments import progress
from drake_imitation.station.models import (
    arm_collision_checker,
    initial_positions,
)
from drake_imitation.systems.plan_refinement import refine_plan


def plan_scenario(
    scenario,
    policy,
    kinematics,
    placements,
    *,
    obstacles=None,
    shown="planning the reproduction",
):
    """Plans the whole reproduction of a scenario at once.

    Args:
        scenario: A `Scenario` (imitator, placements, obstacles, planner).
        policy: The `IncrementalPolicy` of the learned task on the imitator.
        kinematics: The imitator's `PlantKinematics`.
        placements: mapping object name -> (3,) position in the new
            situation.
        obstacles: `ObstacleConfig`s to plan around (the scenario's by
            default; [] for the obstacle-free plan).
        shown: The phase the search reports (`progress`), with how much
            of the task's time it has covered.

    Returns:
        (`GlobalPlan`, `TaskGaussians`).

    Raises:
        errors.PlanningError: no plan (see `plan_global`).
    """
    progress.phase(shown)
    config = scenario.reproduction
    planner = config.planner
    obstacles = config.obstacles if obstacles is None else obstacles
    q0 = initial_positions(
        scenario.imitator, kinematics.num_positions, "imitator"
    )
    times = np.linspace(0.0, policy.duration, planner.time_steps + 1)
    placements = {n: np.asarray(p, float) for n, p in placements.items()}
    gaussians = combined_gaussians(
        policy,
        kinematics,
        q0,
        placements,
        times,
        grasp_reach=scenario.grasp.reach,
    )
    checker = arm_collision_checker(
        scenario.imitator,
        obstacles,
        carried_radius=planner.carried_radius,
        padding=planner.padding,
    )
    progress.phase(shown, 100, "% of the task")
    plan = plan_global(
        gaussians,
        checker,
        planner,
        position_lower_limits=kinematics.position_lower_limits,
        position_upper_limits=kinematics.position_upper_limits,
        velocity_limits=kinematics.velocity_limits,
        obstacles=[(o.alpha, o.beta, o.length_scale) for o in obstacles],
        on_progress=lambda fraction: progress.update(int(fraction * 100)),
    )
    if planner.refine:
        progress.phase(f"{shown}: refining the plan")
        plan = refine_plan(
            plan,
            gaussians,
            checker,
            smoothness_sigma=planner.smoothness_sigma,
            position_lower_limits=kinematics.position_lower_limits,
            position_upper_limits=kinematics.position_upper_limits,
            velocity_limits=kinematics.velocity_limits,
            trust_radius=planner.trust_radius,
        )
    return plan, gaussians


__all__ = ["plan_scenario"]
