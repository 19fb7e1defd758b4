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

from drake_imitation.core.alignment import align, ddtw, derivative_estimate
from drake_imitation.core.capture.markers import MarkerDetection, detect_markers
from drake_imitation.core.demonstration import Demonstration
from drake_imitation.core.kinematics import PointKinematics
from drake_imitation.core.learning import learn_task
from drake_imitation.core.obstacles import Obstacle, obstacle_constraint
from drake_imitation.core.planning.roadmap import (
    GlobalPlan,
    PlannerSettings,
    PlanningError,
    TaskGaussians,
    combined_gaussians,
    mahalanobis_cost,
    plan_global,
)
from drake_imitation.core.relations import GaussianTrack, TaskModel
from drake_imitation.core.reproduction import (
    IncrementalPolicy,
    Reproduction,
    reproduce,
)
from drake_imitation.errors import (
    DemonstrationError,
    ImitationError,
    ModelFileError,
    ScenarioError,
)

_LAZY = {
    "PlantKinematics": "drake_imitation.systems.plant_kinematics",
    "RelationController": "drake_imitation.systems.relation_controller",
    "GraspLatch": "drake_imitation.systems.grasp",
    "SimulatedDemonstrator": "drake_imitation.systems.person",
    "DemonstrationRecorder": "drake_imitation.systems.recorder",
    "Scenario": "drake_imitation.station.scenario",
    "load_scenario": "drake_imitation.station.scenario",
    "simulate": "drake_imitation.experiments.experiment",
    "build_station": "drake_imitation.station.station",
    "PlanFollower": "drake_imitation.systems.plan_follower",
    "ArmCollisionChecker": "drake_imitation.systems.collision_checking",
    "refine_plan": "drake_imitation.systems.plan_refinement",
    "run_sweep": "drake_imitation.experiments.sweep",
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
