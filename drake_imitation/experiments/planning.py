"""The global reproduction of a scenario (Sec. V-C) on its Drake arm.

Puts the pieces around the core planner (`core.planning.roadmap`) together
for one scenario: the combined Gaussians along the task on the imitator's
`PlantKinematics`, the collision checks of the imitator among the
scenario's obstacles (`collision_checking.ArmCollisionChecker`, with the
carried object as a sphere where the rollout holds it), the search, and
the QP refinement of the found plan (`plan_refinement`).
"""

import sys

import numpy as np

from drake_imitation.core.planning.roadmap import (
    combined_gaussians,
    plan_global,
)
from drake_imitation.station.models import (
    arm_collision_checker,
    initial_positions,
)
from drake_imitation.systems.plan_refinement import refine_plan


def plan_scenario(
    scenario, policy, kinematics, placements, *, obstacles=None, progress=False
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
        progress: Draw a progress bar on stderr while searching.

    Returns:
        (`GlobalPlan`, `TaskGaussians`).

    Raises:
        errors.PlanningError: no plan (see `plan_global`).
    """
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
    bar = _ProgressBar() if progress else None
    try:
        plan = plan_global(
            gaussians,
            checker,
            planner,
            position_lower_limits=kinematics.position_lower_limits,
            position_upper_limits=kinematics.position_upper_limits,
            velocity_limits=kinematics.velocity_limits,
            obstacles=[(o.alpha, o.beta, o.length_scale) for o in obstacles],
            on_progress=bar,
        )
    finally:
        if bar is not None:
            bar.close()
    if planner.refine:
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


class _ProgressBar:
    """`planning [#####-----]  50% of the task` on stderr."""

    def __init__(self, width=30, stream=sys.stderr):
        self._width, self._stream = width, stream
        self._shown = -1

    def __call__(self, fraction):
        filled = int(round(fraction * self._width))
        if filled == self._shown:
            return
        self._shown = filled
        bar = "#" * filled + "-" * (self._width - filled)
        self._stream.write(f"\rplanning [{bar}] {fraction:4.0%} of the task")
        self._stream.flush()

    def close(self):
        if self._shown >= 0:
            self._stream.write("\n")
            self._stream.flush()


__all__ = ["plan_scenario"]
