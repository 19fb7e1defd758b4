"""Can the imitator's end effector get where the task needs it?

Checked before anything is learned or simulated (`drake-imitation
check-arm` and `simulate`), so that an arm that cannot do the task says so
at once instead of after a whole run: the points are the task's, in the
scenario's new situation (the carried object's grasp point and where it is
placed; the reproduced board's corners, with the sponge at the surface),
and each is solved for by Drake's inverse kinematics on the arm alone,
within its joint limits and free of collision with the static scene (the
table) and with itself, from its initial pose and a few random ones. The
objects are not in that world (the hand is to touch them); the distance
left over is what is missing.
"""

import dataclasses

import numpy as np
from pydrake.multibody.inverse_kinematics import InverseKinematics
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.solvers import Solve
from pydrake.systems.framework import DiagramBuilder

from drake_imitation.errors import ScenarioError
from drake_imitation.station.models import (
    add_arm,
    add_directives,
    end_effector_frame,
    initial_positions,
)
from drake_imitation.station.srdf import disabled_pairs, filter_pairs
from drake_imitation.station.validation import reproduced_board

# A point this close counts as reached, metres.
REACH_TOLERANCE = 0.005
# Random starts of the inverse kinematics besides the initial pose.
RANDOM_STARTS = 7
# The least distance between any two geometries a reach may come to, m.
COLLISION_MARGIN = 0.001


@dataclasses.dataclass
class Reach:
    """How near the end effector comes to one point the task needs.

    Attributes:
        label: What the point is ("reproduction.placements.cup (grasp)").
        point: (3,) world position, metres.
        gap_m: The least distance left over, metres.
        q: The configuration that came nearest.
    """

    label: str
    point: np.ndarray
    gap_m: float
    q: np.ndarray

    @property
    def reached(self):
        return self.gap_m <= REACH_TOLERANCE


def task_points(scenario):
    """(label, (3,) point) of every point the imitator's end effector must
    reach in the scenario's new situation."""
    if scenario.task == "whiteboard":
        board = reproduced_board(scenario)
        radius = scenario.whiteboard.sponge_radius
        names = ("bottom-left", "bottom-right", "top-right", "top-left")
        corners = board.point(
            np.array([0.0, 1.0, 1.0, 0.0]),
            np.array([0.0, 0.0, 1.0, 1.0]),
            offset=radius,
        )
        return [
            (f"whiteboard.reproduced {name} corner", corner)
            for name, corner in zip(names, corners, strict=True)
        ]
    demo = scenario.demonstration
    placements = scenario.reproduction.placements
    goal = np.asarray(placements[demo.goal], float)
    return [
        (
            f"reproduction.placements.{demo.carried} (grasp)",
            np.asarray(placements[demo.carried], float),
        ),
        (
            f"reproduction.placements.{demo.goal} (placing "
            f"{demo.carried} {demo.place_height} m above it)",
            goal + [0.0, 0.0, demo.place_height],
        ),
    ]


def reach(arm_config, points, field="imitator", seed=0, directives=()):
    """A `Reach` for each (label, point) of `points`: the nearest the end
    effector comes within the joint limits and free of collision with the
    static scene of `directives` (the table) and with the arm itself (its
    SRDF's pairs filtered)."""
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
    if directives:
        add_directives(plant, directives)
    arm = add_arm(plant, arm_config, field)
    plant.Finalize()
    if arm_config.srdf:
        pairs = disabled_pairs(arm_config.srdf, f"{field}.srdf")
        filter_pairs(plant, scene_graph, arm, pairs, f"{field}.srdf")
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    plant_context = plant.GetMyMutableContextFromRoot(context)
    frame = end_effector_frame(plant, arm)
    low = np.maximum(plant.GetPositionLowerLimits(), -np.pi)
    high = np.minimum(plant.GetPositionUpperLimits(), np.pi)
    q0 = initial_positions(arm_config, plant.num_positions(), field)
    rng = np.random.default_rng(seed)
    starts = [q0] + [rng.uniform(low, high) for _ in range(RANDOM_STARTS)]
    out = []
    for label, point in points:
        point = np.asarray(point, float)
        best = None
        for start in starts:
            ik = InverseKinematics(plant, plant_context)  # joint limits
            ik.AddMinimumDistanceLowerBoundConstraint(COLLISION_MARGIN)
            ik.AddPositionCost(
                plant.world_frame(), point, frame, np.zeros(3), np.eye(3)
            )
            result = Solve(ik.prog(), start)
            if not result.is_success():  # no collision-free solution here
                continue
            q = result.GetSolution(ik.q())
            plant.SetPositions(plant_context, q)
            position = frame.CalcPoseInWorld(plant_context).translation()
            gap = float(np.linalg.norm(position - point))
            if best is None or gap < best.gap_m:
                best = Reach(label, point, gap, q)
            if best.reached:
                break
        out.append(best or Reach(label, point, np.inf, q0))
    return out


def task_reach(scenario, field="imitator"):
    """The `Reach` of every task point of `scenario` for the arm `field`,
    in its static scene."""
    return reach(
        getattr(scenario, field),
        task_points(scenario),
        field,
        directives=scenario.directives,
    )


def refuse_unreached(scenario, found, field="imitator"):
    """Raises ScenarioError naming the point of `found` the arm misses by
    most, and by how much; returns if every point is reached."""
    missing = [r for r in found if not r.reached]
    if missing:
        worst = max(missing, key=lambda r: r.gap_m)
        frame = getattr(scenario, field).end_effector_frame
        raise ScenarioError(
            f"{scenario.source_path}: {field} cannot reach "
            f"{worst.label} at {np.round(worst.point, 3).tolist()}: its end "
            f"effector ({frame}) stays {worst.gap_m * 100:.1f} cm short, "
            f"within the joint limits and free of collision"
        )


def check_reach(scenario, field="imitator"):
    """Refuses a scenario whose imitator cannot reach a point of the task.

    Returns:
        The `Reach` of every task point.

    Raises:
        ScenarioError: naming the point and the distance missing.
    """
    found = task_reach(scenario, field)
    refuse_unreached(scenario, found, field)
    return found
