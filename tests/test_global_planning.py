"""Global reproduction on Drake: the arm's collision checker, the
PlanFollower system in isolation, and the paper's U-shaped obstacle
(Fig. 10) end to end, where only the global method succeeds."""

import json
from pathlib import Path

import numpy as np
import pytest
from pydrake.systems.framework import DiagramBuilder

from drake_imitation.errors import ScenarioError
from drake_imitation.experiments.experiment import simulate
from drake_imitation.station.loading import load_scenario
from drake_imitation.station.models import (
    arm_collision_checker,
    initial_positions,
    make_arm_kinematics,
)
from drake_imitation.station.scenario import ObstacleConfig
from drake_imitation.systems.plan_follower import PlanFollower

pytestmark = [
    pytest.mark.drake,  # needs pydrake (see conftest.py)
    pytest.mark.slow,  # minutes of simulation: the slow tier
]

SCENARIOS = Path(__file__).resolve().parent.parent / "scenarios"
U_OBSTACLE = SCENARIOS / "u_obstacle.yaml"


# ------------------------------------------------------ collision checker


@pytest.fixture(scope="module")
def arm():
    scenario = load_scenario(SCENARIOS / "pick_and_place.yaml")
    kinematics = make_arm_kinematics(scenario.imitator, "imitator")
    q0 = initial_positions(
        scenario.imitator, kinematics.num_positions, "imitator"
    )
    return scenario.imitator, kinematics, q0


def box_at(point, size=0.04, name="box"):
    return ObstacleConfig(
        name=name,
        shape="box",
        size=[size] * 3,
        position=list(map(float, point)),
    )


def test_checker_sees_a_box_at_the_hand_and_not_far_away(arm):
    config, kinematics, q0 = arm
    hand = kinematics.position(q0)
    at_hand = arm_collision_checker(config, [box_at(hand)])
    far = arm_collision_checker(config, [box_at(hand + [0.0, 0.0, 0.5])])
    assert not at_hand.config_free(q0)
    assert far.config_free(q0)
    # The far box's distance is the hand's gap to it, within the hand's
    # size (the tool frame is inside the hand's geometry).
    (distance,) = far.obstacle_distances(q0)
    assert 0.3 < distance < 0.5 - 0.02
    (inside,) = at_hand.obstacle_distances(q0)
    assert inside < 0
    assert at_hand.config_checks == 1 and far.config_checks == 1


def test_checker_finds_a_box_between_two_free_configurations(arm):
    config, kinematics, q0 = arm
    q1 = q0.copy()
    q1[0] += 0.6  # swing the shoulder
    a, b = kinematics.position(q0), kinematics.position(q1)
    midway = kinematics.position(0.5 * (q0 + q1))
    checker = arm_collision_checker(config, [box_at(midway, 0.03)])
    assert checker.config_free(q0) and checker.config_free(q1)
    assert np.linalg.norm(a - b) > 0.1
    assert not checker.edge_free(q0, q1)
    assert checker.edge_checks == 1 and checker.config_checks > 3


def test_a_carried_load_collides_where_the_bare_hand_does_not(arm):
    config, kinematics, q0 = arm
    below = kinematics.position(q0) - [0.0, 0.0, 0.09]
    checker = arm_collision_checker(
        config, [box_at(below, 0.04)], carried_radius=0.07, padding=0.0
    )
    assert checker.config_free(q0, carrying=False)
    assert not checker.config_free(q0, carrying=True)


# ----------------------------------------------------------- PlanFollower


def follower_outputs(follower, t):
    context = follower.CreateDefaultContext()
    context.SetTime(t)
    return (
        follower.GetOutputPort("desired_state").Eval(context),
        follower.GetOutputPort("gripper_command").Eval(context)[0],
    )


def test_plan_follower_passes_through_the_plan_and_holds_its_end():
    times = np.array([0.0, 1.0, 2.0, 3.0])
    q = np.array([[0.0, 0.0], [0.5, -0.2], [1.0, -0.4], [1.0, -0.4]])
    gripper = np.array([0.0, 0.7, 0.9, 0.2])
    follower = PlanFollower(times, q, gripper)
    for t, q_t in zip(times, q, strict=True):
        state, _ = follower_outputs(follower, t)
        np.testing.assert_allclose(state[:2], q_t, atol=1e-12)
    state, _ = follower_outputs(follower, 1.5)
    assert 0.5 < state[0] < 1.0 and state[2] > 0  # moving towards q(2)
    state, grip = follower_outputs(follower, 10.0)
    np.testing.assert_allclose(state, [1.0, -0.4, 0.0, 0.0], atol=1e-12)
    assert grip == 0.0
    assert follower_outputs(follower, 0.5)[1] == 0.0
    assert follower_outputs(follower, 1.5)[1] == 1.0


def test_plan_follower_rejects_a_bad_plan():
    from drake_imitation.errors import ImitationError

    with pytest.raises(ImitationError, match="increasing"):
        PlanFollower([0.0, 0.0], np.zeros((2, 3)), [0.0, 0.0])
    with pytest.raises(ImitationError, match="one configuration"):
        PlanFollower([0.0, 1.0], np.zeros((3, 3)), [0.0, 0.0])


def test_plan_follower_builds_in_a_diagram():
    builder = DiagramBuilder()
    builder.AddSystem(PlanFollower([0.0, 1.0], np.zeros((2, 7)), [0, 1]))
    builder.Build()


# ------------------------------------------------ scenario configuration


def test_reproduction_mode_is_validated():
    text = U_OBSTACLE.read_text().replace("mode: global", "mode: globl")
    with pytest.raises(
        ScenarioError,
        match=r"reproduction.mode: unknown "
        r"mode 'globl'",
    ):
        load_scenario(data=text)


@pytest.mark.parametrize(
    "field, value",
    [
        ("budget_s", "0.0"),
        ("time_steps", "1"),
        ("connect_radius", "-0.1"),
    ],
)
def test_planner_settings_are_validated(field, value):
    text = (
        U_OBSTACLE.read_text()
        .replace("    budget_s: 120.0\n", "")
        .replace("    time_steps: 100\n", f"    {field}: {value}\n")
    )
    with pytest.raises(
        ScenarioError, match=rf"reproduction\.planner\W.*{field}"
    ):
        load_scenario(data=text)


# ------------------------------------------------- the U-shaped obstacle


@pytest.fixture(scope="module")
def u_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("u_obstacle") / "out"
    metrics = simulate(load_scenario(U_OBSTACLE), out)
    return metrics, out


def test_global_method_places_the_cup_without_touching_the_u(u_run):
    metrics, _ = u_run
    assert metrics["reproduction_mode"] == "global"
    assert metrics["success"], metrics
    assert metrics["placement_error_m"] < 0.02
    assert metrics["min_clearance_m"] > 0
    assert all(v > 0 for v in metrics["clearance_per_link_m"].values())


def test_incremental_method_is_caught_by_the_u(u_run):
    metrics, _ = u_run
    assert metrics["incremental_success"] is False
    # It never brings the cup near the target.
    assert metrics["incremental_placement_error_m"] > 0.1


def test_u_run_reports_planning_figures_and_fig_10(u_run):
    metrics, out = u_run
    on_disk = json.loads((out / "metrics.json").read_text())
    assert on_disk == metrics
    assert metrics["plan_time_steps"] == 100
    assert metrics["planning_s"] > 0
    assert metrics["collision_checks_per_s"] > 0
    assert (out / "global_vs_incremental.png").read_bytes()[:4] == (b"\x89PNG")
    assert (out / "reproduction_incremental.npz").is_file()


def test_without_obstacles_the_global_plan_stays_near_the_incremental(u_run):
    metrics, _ = u_run
    # Mean joint distance between the obstacle-free global plan and the
    # obstacle-free incremental run (controller at 200 Hz vs the plan's
    # 100 steps): a sanity check of the cost.
    assert metrics["global_vs_incremental_free_joint_distance_rad"] < 0.05


def test_a_budget_too_small_is_a_failed_run_that_says_why(tmp_path):
    # No plan, no motion: the task failed (exit 1), and the run's outputs
    # are kept, with the planner's message in the metrics.
    from drake_imitation.cli import main

    scenario_file = tmp_path / "u_budget.yaml"
    scenario_file.write_text(
        U_OBSTACLE.read_text()
        .replace("    budget_s: 120.0\n", "    budget_s: 0.001\n")
        .replace("  num_demonstrations: 4\n", "  num_demonstrations: 2\n")
    )
    out = tmp_path / "out"
    assert main(["simulate", str(scenario_file), "--out", str(out)]) == 1
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["success"] is False
    assert "reproduction.planner.budget_s" in metrics["planning_failure"]
    assert metrics["num_demonstrations"] == 2
    assert (out / "task_model.npz").is_file()
    assert len(list((out / "demos").glob("demo_*.npz"))) == 2


# ------------------------------------------------------------ refinement


def test_refinement_lowers_the_cost_and_stays_collision_free():
    from test_global_reproduction import BoxWorld, plan_line

    from drake_imitation.systems.plan_refinement import refine_plan

    wall = ((0.18, -0.3, -0.3), (0.22, 0.3, 0.08))
    plan, gaussians, world = plan_line([wall])
    refined = refine_plan(
        plan,
        gaussians,
        world,
        smoothness_sigma=0.05,
        position_lower_limits=np.full(3, -5.0),
        position_upper_limits=np.full(3, 5.0),
        velocity_limits=np.full(3, 2.0),
        trust_radius=0.05,
    )
    assert refined.refined
    assert refined.eq20_cost < plan.eq20_cost
    np.testing.assert_allclose(refined.q[0], plan.q[0], atol=1e-9)
    check = BoxWorld([wall])
    assert all(
        check.edge_free(a, b)
        for a, b in zip(refined.q[:-1], refined.q[1:], strict=True)
    )
    # Within the trust region of the A* plan and the velocity limits.
    assert np.abs(refined.q - plan.q).max() <= 0.05 + 1e-6
    assert np.abs(np.diff(refined.q, axis=0)).max() <= 2.0 * 0.05 + 1e-6


def test_refinement_that_would_collide_falls_back_to_the_search():
    from test_global_reproduction import plan_line

    from drake_imitation.systems.plan_refinement import refine_plan

    wall = ((0.18, -0.3, -0.3), (0.22, 0.3, 0.08))
    plan, gaussians, world = plan_line([wall])

    class Everywhere:  # every motion but the plan's own collides
        def edge_free(self, a, b, carrying=False):
            return False

    same = refine_plan(
        plan,
        gaussians,
        Everywhere(),
        smoothness_sigma=0.05,
        position_lower_limits=np.full(3, -5.0),
        position_upper_limits=np.full(3, 5.0),
        velocity_limits=np.full(3, 2.0),
    )
    assert not same.refined
    np.testing.assert_array_equal(same.q, plan.q)
