"""Global reproduction (Sec. V-C): A*, the Eq. 20 cost, the combined
Gaussians and the layered-roadmap planner, on closed forms and on a point
robot among box obstacles (pure numpy, no Drake)."""

import dataclasses
import time

import numpy as np
import pytest

from drake_imitation.core.kinematics import PointKinematics
from drake_imitation.core.planning.astar import (
    BudgetExceededError,
    NoPathError,
    astar,
)
from drake_imitation.core.planning.roadmap import (
    PlannerSettings,
    combined_gaussians,
    mahalanobis_cost,
    plan_global,
)
from drake_imitation.core.relations import GaussianTrack, TaskModel
from drake_imitation.core.reproduction import IncrementalPolicy
from drake_imitation.errors import ImitationError, PlanningError

# ------------------------------------------------------------------- A*

# A graph where the greedy choice (cheapest first edge) is wrong:
# S -a(1)-> A -(10)-> G and S -(4)-> B -(1)-> G; the optimum is S-B-G (5).
GRAPH = {
    "S": [("A", 1.0), ("B", 4.0)],
    "A": [("G", 10.0)],
    "B": [("G", 1.0)],
    "G": [],
}


def graph_search(graph, heuristic=lambda n: 0.0, **kw):
    return astar("S", lambda n: graph[n], heuristic, lambda n: n == "G", **kw)


def test_astar_returns_the_optimum_of_a_small_graph():
    result = graph_search(GRAPH)
    assert result.path == ["S", "B", "G"]
    assert result.cost == 5.0


def test_astar_with_an_admissible_heuristic_finds_the_same_optimum():
    # Exact cost-to-go is the tightest admissible heuristic.
    exact = {"S": 5.0, "A": 10.0, "B": 1.0, "G": 0.0}
    result = graph_search(GRAPH, heuristic=exact.get)
    assert result.path == ["S", "B", "G"] and result.cost == 5.0
    # ... and it expands no node off the optimal path.
    assert result.expanded == 3


def test_astar_matches_dijkstra_on_a_random_grid():
    rng = np.random.default_rng(3)
    n = 8
    weights = rng.uniform(0.1, 5.0, (n, n))

    def successors(node):
        i, j = node
        for di, dj in ((1, 0), (0, 1), (-1, 0), (0, -1)):
            a, b = i + di, j + dj
            if 0 <= a < n and 0 <= b < n:
                yield (a, b), float(weights[a, b])

    goal = (n - 1, n - 1)

    def h(node):  # Manhattan distance times the least weight: admissible
        return weights.min() * (abs(goal[0] - node[0]) + abs(goal[1] - node[1]))

    with_h = astar((0, 0), successors, h, lambda node: node == goal)
    plain = astar(
        (0, 0), successors, lambda node: 0.0, lambda node: node == goal
    )
    assert with_h.cost == pytest.approx(plain.cost)
    assert with_h.expanded <= plain.expanded
    # The path is connected and its cost is the sum of its node weights.
    assert with_h.path[0] == (0, 0) and with_h.path[-1] == goal
    assert with_h.cost == pytest.approx(
        sum(weights[p] for p in with_h.path[1:])
    )


def test_astar_skips_edges_found_invalid_when_popped():
    # The optimal edge B -> G is blocked: the answer is S-A-G (11).
    result = graph_search(GRAPH, edge_valid=lambda a, b: (a, b) != ("B", "G"))
    assert result.path == ["S", "A", "G"] and result.cost == 11.0
    assert result.rejected == 1


def test_astar_reports_an_exhausted_graph():
    with pytest.raises(NoPathError, match="exhausted"):
        graph_search(GRAPH, edge_valid=lambda a, b: b != "G")


def test_astar_honours_its_budget_on_an_endless_graph():
    start = time.perf_counter()
    with pytest.raises(BudgetExceededError, match="budget of 0.2 s"):
        astar(
            0,
            lambda n: [(n + 1, 1.0), (-n - 1, 1.0)],
            lambda n: 0.0,
            lambda n: False,
            budget_s=0.2,
        )
    assert time.perf_counter() - start < 5.0


@pytest.mark.parametrize("budget", [0.0, -1.0, float("nan")])
def test_astar_rejects_a_budget_that_is_not_positive(budget):
    with pytest.raises(ImitationError, match="budget_s must be > 0"):
        graph_search(GRAPH, budget_s=budget)


def test_astar_rejects_negative_edge_costs():
    with pytest.raises(ImitationError, match="negative cost"):
        astar("S", lambda n: [("G", -1.0)], lambda n: 0.0, lambda n: n == "G")


# ------------------------------------------------------------- Eq. 20


def test_cost_is_eq_20_on_hand_made_gaussians():
    rng = np.random.default_rng(0)
    A = rng.normal(size=(4, 4))
    sigma = A @ A.T + 0.5 * np.eye(4)
    mean = rng.normal(size=4)
    q = rng.normal(size=4)
    expected = (q - mean) @ np.linalg.inv(sigma) @ (q - mean)
    information = np.linalg.inv(sigma)
    assert mahalanobis_cost(q, mean, information) == pytest.approx(expected)
    # Vectorised over configurations; zero at the mean.
    qs = np.stack([q, mean, 2 * q])
    costs = mahalanobis_cost(qs, mean, information)
    assert costs.shape == (3,)
    assert costs[0] == pytest.approx(expected) and costs[1] == 0.0
    # A diagonal covariance gives the sum of squared z-scores.
    var = np.array([0.1, 0.2, 0.3, 0.4])
    assert mahalanobis_cost(q, mean, np.diag(1 / var)) == pytest.approx(
        np.sum((q - mean) ** 2 / var)
    )


# ----------------------------------------------- a point robot and a wall


def line_model(start, end, duration=2.0, variance=1e-4):
    """One relation to an object at the origin whose mean moves the
    point from `start` to `end` (relation = object - point)."""
    t = np.linspace(0.0, duration, 21)
    path = np.outer(1 - t / duration, start) + np.outer(t / duration, end)
    track = GaussianTrack(t, -path, np.full((len(t), 3), variance))
    return TaskModel(duration=duration, relations={"origin": track})


class BoxWorld:
    """Collision checks of a point robot among axis-aligned boxes."""

    def __init__(self, boxes, step=0.005):
        self.boxes = [
            (np.asarray(lo, float), np.asarray(hi, float)) for lo, hi in boxes
        ]
        self.step = step
        self.config_checks = self.edge_checks = 0

    def _inside(self, q):
        return any(np.all(q >= lo) and np.all(q <= hi) for lo, hi in self.boxes)

    def config_free(self, q, carrying=False):
        self.config_checks += 1
        return not self._inside(np.asarray(q, float))

    def edge_free(self, q1, q2, carrying=False):
        self.edge_checks += 1
        n = int(np.ceil(np.linalg.norm(np.subtract(q2, q1)) / self.step))
        return all(
            self.config_free(q1 + s * (np.subtract(q2, q1)))
            for s in np.linspace(0.0, 1.0, n + 1)
        )

    def obstacle_distances(self, q, carrying=False):
        q = np.asarray(q, float)
        return np.array(
            [
                np.linalg.norm(np.maximum(np.maximum(lo - q, q - hi), 0.0))
                for lo, hi in self.boxes
            ]
        )


def plan_line(
    boxes,
    settings=None,
    start=(0.0, 0.0, 0.0),
    end=(0.4, 0.0, 0.0),
    obstacles=(),
):
    model = line_model(np.array(start), np.array(end))
    kinematics = PointKinematics()
    policy = IncrementalPolicy(model, 3, joint_constraints=False)
    gaussians = combined_gaussians(
        policy,
        kinematics,
        np.array(start),
        {"origin": np.zeros(3)},
        np.linspace(0.0, 2.0, 41),
    )
    world = BoxWorld(boxes)
    plan = plan_global(
        gaussians,
        world,
        settings
        or PlannerSettings(
            narrow_samples=10,
            wide_samples=300,
            wide_extent=(0.1, 0.2, 0.2),
            connect_radius=0.06,
            smoothness_sigma=0.05,
            budget_s=60.0,
        ),
        position_lower_limits=np.full(3, -5.0),
        position_upper_limits=np.full(3, 5.0),
        velocity_limits=np.full(3, 2.0),
        obstacles=obstacles,
    )
    return plan, gaussians, world


def test_combined_gaussians_are_the_incremental_steps():
    model = line_model(np.zeros(3), np.array([0.4, 0.0, 0.0]))
    policy = IncrementalPolicy(model, 3, joint_constraints=False)
    times = np.linspace(0.0, 2.0, 11)
    g = combined_gaussians(
        policy, PointKinematics(), np.zeros(3), {"origin": np.zeros(3)}, times
    )
    q = np.zeros(3)
    for i in range(1, len(times)):
        q_next, sigma, _ = policy.step(
            times[i],
            q,
            q,
            np.eye(3),
            np.zeros((1, 3)),
            dt=times[i] - times[i - 1],
        )
        np.testing.assert_allclose(g.mean[i], q_next)
        np.testing.assert_allclose(
            g.information[i], np.linalg.inv(sigma), rtol=1e-9
        )
        q = q_next
    # The rollout follows the line towards its end.
    assert g.end_effector[-1][0] > 0.35
    assert not g.carrying.any()


def test_without_obstacles_the_plan_is_the_incremental_rollout():
    plan, gaussians, _ = plan_line([])
    assert np.all(plan.offsets == 0)
    np.testing.assert_allclose(plan.q, gaussians.mean)
    assert plan.eq20_cost == pytest.approx(0.0, abs=1e-12)


def test_the_plan_goes_around_a_wall_across_the_path():
    # A wall across the line at x = 0.2, open above z = 0.08.
    wall = ((0.18, -0.3, -0.3), (0.22, 0.3, 0.08))
    plan, gaussians, world = plan_line([wall])
    assert world.edge_checks > 0
    # Every planned configuration and motion is collision-free ...
    for a, b in zip(plan.q[:-1], plan.q[1:], strict=True):
        assert world.edge_free(a, b)
    # ... it passes the wall above it, and it ends at the task's end.
    crossing = np.argmin(np.abs(plan.q[:, 0] - 0.2))
    assert plan.q[crossing, 2] > 0.08
    assert np.linalg.norm(plan.q[-1] - gaussians.mean[-1]) < 0.03
    # The nominal (incremental) rollout goes through the wall.
    assert not all(world.config_free(q) for q in gaussians.mean)


def test_obstacle_gaussians_raise_the_cost_near_an_obstacle():
    wall = ((0.18, -0.3, -0.3), (0.22, 0.3, 0.08))
    plain, _, _ = plan_line([wall])
    weighted, _, _ = plan_line([wall], obstacles=[(0.05, 1e-4, 1.0)])
    assert weighted.cost > plain.cost
    world = BoxWorld([wall])
    plain_d = min(world.obstacle_distances(q)[0] for q in plain.q)
    weighted_d = min(world.obstacle_distances(q)[0] for q in weighted.q)
    assert weighted_d >= plain_d


def test_a_start_in_collision_is_refused():
    box = ((-0.05, -0.05, -0.05), (0.05, 0.05, 0.05))
    with pytest.raises(PlanningError, match="start configuration"):
        plan_line([box])


def test_a_blocked_goal_is_reported_as_unreachable():
    # A box over the end of the line, wider than every sample.
    box = ((0.3, -1.0, -1.0), (1.0, 1.0, 1.0))
    with pytest.raises(PlanningError, match="unreachable"):
        plan_line([box])


def test_a_closed_wall_exhausts_the_roadmap():
    # A wall no sample can pass (taller and wider than the samples reach),
    # yet every layer has some free sample on one side or the other.
    wall = ((0.18, -1.0, -1.0), (0.22, 1.0, 1.0))
    with pytest.raises(PlanningError, match="exhausted"):
        plan_line([wall])


def test_the_budget_is_honoured():
    wall = ((0.18, -0.3, -0.3), (0.22, 0.3, 0.08))
    settings = PlannerSettings(
        narrow_samples=10,
        wide_samples=2000,
        wide_extent=(0.1, 0.2, 0.2),
        connect_radius=0.1,
        budget_s=0.05,
    )
    start = time.perf_counter()
    with pytest.raises(PlanningError, match="budget"):
        plan_line([wall], settings)
    assert time.perf_counter() - start < 30.0


@pytest.mark.parametrize(
    "field, value",
    [
        ("budget_s", 0.0),
        ("connect_radius", -1.0),
        ("narrow_sigma", 0.0),
        ("smoothness_sigma", float("nan")),
        ("wide_samples", -1),
    ],
)
def test_bad_planner_settings_are_named(field, value):
    with pytest.raises(ImitationError, match=field):
        PlannerSettings(**{field: value})


def test_the_plan_grasps_where_the_task_does():
    # The gripper closes at t = 1.15 s, when the line is at x = 0.23,
    # just behind a wall that the plan climbs over: the cheapest plan comes
    # down there on a sample off q_hat, but at the closing step the plan is
    # pinned to q_hat (within pin_radius).
    line = line_model(np.zeros(3), np.array([0.4, 0.0, 0.0]))
    t = np.linspace(0.0, 2.0, 41)
    model = dataclasses.replace(
        line,
        gripper=GaussianTrack(
            t, (t >= 1.15).astype(float)[:, None], np.full((len(t), 1), 0.01)
        ),
    )
    policy = IncrementalPolicy(model, 3, joint_constraints=False)
    gaussians = combined_gaussians(
        policy,
        PointKinematics(),
        np.zeros(3),
        {"origin": np.zeros(3)},
        np.linspace(0.0, 2.0, 41),
    )
    closing = int(np.flatnonzero(gaussians.gripper > 0.5)[0])
    wall = ((0.18, -0.3, -0.3), (0.22, 0.3, 0.08))

    def plan(pin_radius):
        settings = PlannerSettings(
            narrow_samples=10,
            wide_samples=300,
            wide_extent=(0.1, 0.2, 0.2),
            connect_radius=0.06,
            pin_radius=pin_radius,
            budget_s=60.0,
        )
        return plan_global(
            gaussians,
            BoxWorld([wall]),
            settings,
            position_lower_limits=np.full(3, -5.0),
            position_upper_limits=np.full(3, 5.0),
            velocity_limits=np.full(3, 2.0),
        ), settings.offsets()

    pinned, offsets = plan(0.01)
    assert np.linalg.norm(offsets[pinned.offsets[closing]]) <= 0.01
    free, offsets = plan(10.0)
    # Unpinned, the cheapest plan is already off q_hat there.
    assert np.linalg.norm(offsets[free.offsets[closing]]) > 0.01
    assert pinned.cost >= free.cost
