"""drake_imitation: imitation learning with generalized task descriptions.

An implementation of Eppner, Sturm, Bennewitz, Stachniss and Burgard,
"Imitation Learning with Generalized Task Descriptions" (ICRA 2009) on
Drake: demonstrations are aligned by derivative dynamic time warping,
time-indexed Gaussian relations between the end effector and each object
(and the joint angles) are learned with a Parzen kernel, and the task is
reproduced by fusing those Gaussians in joint space, in new situations and
on other arms.

The core (demonstrations, alignment, relations, fusion, incremental and
global reproduction) is numpy (the controller's per-update formulas
compiled with numba); the Drake parts (PlantKinematics,
systems, scenarios, simulation) load pydrake on first use, so
`import drake_imitation` stays light.
"""

from drake_imitation.alignment import align, ddtw, derivative_estimate
from drake_imitation.demonstration import Demonstration
from drake_imitation.errors import (
    DemonstrationError,
    ImitationError,
    ModelFileError,
    ScenarioError,
)
from drake_imitation.global_reproduction import (
    GlobalPlan,
    PlannerSettings,
    PlanningError,
    TaskGaussians,
    combined_gaussians,
    mahalanobis_cost,
    plan_global,
)
from drake_imitation.kinematics import PointKinematics
from drake_imitation.markers import MarkerDetection, detect_markers
from drake_imitation.obstacles import Obstacle, obstacle_constraint
from drake_imitation.relations import GaussianTrack, TaskModel, learn_task
from drake_imitation.reproduction import (
    IncrementalPolicy,
    Reproduction,
    reproduce,
)

_LAZY = {
    "PlantKinematics": "drake_imitation.plant_kinematics",
    "RelationController": "drake_imitation.relation_controller",
    "GraspLatch": "drake_imitation.grasp",
    "SimulatedDemonstrator": "drake_imitation.demonstrator",
    "DemonstrationRecorder": "drake_imitation.recorder",
    "Scenario": "drake_imitation.scenario",
    "load_scenario": "drake_imitation.scenario",
    "simulate": "drake_imitation.experiment",
    "build_station": "drake_imitation.station",
    "PlanFollower": "drake_imitation.plan_follower",
    "ArmCollisionChecker": "drake_imitation.collision_checking",
    "refine_plan": "drake_imitation.plan_refinement",
    "run_sweep": "drake_imitation.sweep",
}


def __getattr__(name):
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'drake_imitation' has no attribute {name!r}")


__all__ = [
    "Demonstration",
    "DemonstrationError",
    "GaussianTrack",
    "GlobalPlan",
    "ImitationError",
    "IncrementalPolicy",
    "MarkerDetection",
    "ModelFileError",
    "Obstacle",
    "PlannerSettings",
    "PlanningError",
    "PointKinematics",
    "Reproduction",
    "ScenarioError",
    "TaskGaussians",
    "TaskModel",
    "align",
    "combined_gaussians",
    "ddtw",
    "derivative_estimate",
    "detect_markers",
    "learn_task",
    "mahalanobis_cost",
    "obstacle_constraint",
    "plan_global",
    "reproduce",
    *_LAZY,
]
