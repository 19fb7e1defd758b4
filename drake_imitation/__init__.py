"""drake_imitation: imitation learning with generalized task descriptions.

An implementation of Eppner, Sturm, Bennewitz, Stachniss and Burgard,
"Imitation Learning with Generalized Task Descriptions" (ICRA 2009) on
Drake: demonstrations are aligned by derivative dynamic time warping,
time-indexed Gaussian relations between the end effector and each object
(and the joint angles) are learned with a Parzen kernel, and the task is
reproduced by fusing those Gaussians in joint space, in new situations and
on other arms.

The package is four layers (see the README's Architecture): `core` (numpy,
no pydrake), `systems` (Drake LeafSystems over the core), `station` (the
scenario and the Diagram) and `experiments`, with `cli` on top. The public
names below are re-exported here and load on first use: `import
drake_imitation` imports none of numpy, scipy, numba or pydrake, and
nothing is compiled at import (`core.kernels.warmup`).
"""

import importlib

_PUBLIC = {
    "drake_imitation.core.alignment": (
        "align",
        "ddtw",
        "derivative_estimate",
        "normalize_time",
    ),
    "drake_imitation.core.capture.markers": (
        "MarkerDetection",
        "detect_markers",
    ),
    "drake_imitation.core.demonstration": ("Demonstration",),
    "drake_imitation.core.io.bags": ("demonstrations_from_bag",),
    "drake_imitation.core.kinematics": ("PointKinematics",),
    "drake_imitation.core.learning": ("learn_task",),
    "drake_imitation.core.obstacles": ("Obstacle", "obstacle_constraint"),
    "drake_imitation.core.planning.roadmap": (
        "GlobalPlan",
        "PlannerSettings",
        "TaskGaussians",
        "combined_gaussians",
        "mahalanobis_cost",
        "plan_global",
    ),
    "drake_imitation.core.relations": (
        "GaussianTrack",
        "RotationTrack",
        "TaskModel",
    ),
    "drake_imitation.core.reproduction": (
        "IncrementalPolicy",
        "Reproduction",
        "reproduce",
    ),
    "drake_imitation.errors": (
        "DemonstrationError",
        "ImitationError",
        "ModelFileError",
        "PlanningError",
        "ScenarioError",
    ),
    "drake_imitation.systems.plant_kinematics": ("PlantKinematics",),
    "drake_imitation.systems.relation_controller": ("RelationController",),
    "drake_imitation.systems.grasp": ("GraspLatch",),
    "drake_imitation.systems.person": ("SimulatedDemonstrator",),
    "drake_imitation.systems.recorder": ("DemonstrationRecorder",),
    "drake_imitation.systems.plan_follower": ("PlanFollower",),
    "drake_imitation.systems.collision_checking": ("ArmCollisionChecker",),
    "drake_imitation.systems.plan_refinement": ("refine_plan",),
    "drake_imitation.station.scenario": ("Scenario",),
    "drake_imitation.station.loading": ("load_scenario",),
    "drake_imitation.station.station": ("build_station",),
    "drake_imitation.experiments.experiment": ("simulate",),
    "drake_imitation.experiments.sweep": ("run_sweep",),
}
_MODULE_OF = {
    name: module for module, names in _PUBLIC.items() for name in names
}


def __getattr__(name):
    if name in _MODULE_OF:
        value = getattr(importlib.import_module(_MODULE_OF[name]), name)
        globals()[name] = value  # later look-ups skip this function
        return value
    raise AttributeError(f"module 'drake_imitation' has no attribute {name!r}")


def __dir__():
    return sorted([*globals(), *_MODULE_OF])


__all__ = sorted(_MODULE_OF)
