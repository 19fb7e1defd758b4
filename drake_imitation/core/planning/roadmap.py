"""Global reproduction of a learned task (Sec. V-C, Eq. 19-20).

The incremental method takes the mean of the combined Gaussian one step at a
time and can be caught in a local minimum (a U-shaped obstacle). The global
method chooses the whole sequence q_1..T at once (Eq. 19): it samples
configurations at every time step, connects those of consecutive steps, and
finds the cheapest sequence with A* under the Mahalanobis cost of Eq. 20.

The parts, in the order they run:

1. `combined_gaussians`: q_hat(t) and Sigma_hat(t) of Eq. 15-16 at every
   time step, from the relations and the joint relation, fused along the
   obstacle-free incremental rollout (so the cost says where the task wants
   the arm, not where an obstacle has trapped it). Held objects move with
   the end effector in the rollout, by the simulation's grasp rule.
2. `LayeredRoadmap`: layer t holds q_hat(t) and K sampled configurations
   q_hat(t) + P(t) d_k, where d_k are end-effector offsets (a narrow
   Gaussian around the task and a wide box, so a detour can be found) and
   P(t) the damped least-squares map of Eq. 12 at q_hat(t). All layers share
   the offsets, so sample k of layer t and sample k' of layer t + 1 are
   neighbours when d_k and d_k' are within `connect_radius`: a roadmap in
   offset space unrolled over time.
3. The cost of a sequence: Eq. 20 at every node, plus the Mahalanobis
   distance of the node under each obstacle's Gaussian of Eq. 17-18 (so the
   obstacles are in the cost as the paper asks), plus a smoothness term on
   the deviation of each step from the step of q_hat. Collisions and joint
   velocity limits are hard constraints on the edges.
4. `astar` finds the cheapest sequence; the heuristic sums, over the layers
   still ahead, the least Eq. 20 cost of a collision-free node of that
   layer: a lower bound of what any path must still pay (admissible and
   consistent), which is exact for the obstacle-free task.

Collision checks come from a `checker` object (the Drake
`collision_checking.ArmCollisionChecker`, or any object with the same
methods), so this module stays free of pydrake.
"""

import dataclasses
import time

import numpy as np

from drake_imitation.core.fusion import damped_least_squares
from drake_imitation.core.obstacles import clearance_constraint
from drake_imitation.core.planning.astar import (
    BudgetExceededError,
    NoPathError,
    astar,
)
from drake_imitation.errors import ImitationError, PlanningError

_UNIT = np.array([1.0, 0.0, 0.0])  # a normal: only the distance matters


@dataclasses.dataclass
class TaskGaussians:
    """The combined Gaussian N(q_hat(t), Sigma_hat(t)) at every time step.

    Attributes:
        time: (T + 1,) model times, seconds; time[0] is the start.
        mean: (T + 1, m) q_hat(t) (mean[0] is the start configuration).
        information: (T + 1, m, m) Sigma_hat(t)^-1 (Eq. 16 inverted).
        end_effector: (T + 1, 3) end effector at q_hat(t).
        jacobian: (T + 1, 3, m) its Jacobian at q_hat(t).
        gripper: (T + 1,) learned mean gripper command (NaN if none).
        held: (T + 1, n) True where the rollout holds object i.
    """

    time: np.ndarray
    mean: np.ndarray
    information: np.ndarray
    end_effector: np.ndarray
    jacobian: np.ndarray
    gripper: np.ndarray
    held: np.ndarray

    @property
    def carrying(self):
        """(T + 1,) True where any object is held."""
        return self.held.any(axis=1)


def mahalanobis_cost(q, mean, information):
    """Eq. 20: (q - q_hat)^T Sigma_hat^-1 (q - q_hat).

    Args:
        q: (m,) or (k, m) configurations.
        mean: (m,) q_hat(t).
        information: (m, m) Sigma_hat(t)^-1.

    Returns:
        A float, or (k,) costs.
    """
    e = np.asarray(q, dtype=float) - np.asarray(mean, dtype=float)
    return np.einsum("...i,ij,...j->...", e, information, e)


def combined_gaussians(
    policy, kinematics, q0, objects, times, *, grasp_reach=0.03
):
    """q_hat(t), Sigma_hat(t) of Eq. 15-16 along the obstacle-free rollout.

    Args:
        policy: An `IncrementalPolicy` (relations, joints, limits).
        kinematics: `PlantKinematics` or `PointKinematics` of the imitator
            (with `rotation` and `angular_jacobian` where the policy has
            orientation tracks).
        q0: (m,) start configuration.
        objects: mapping name -> (3,) initial object positions (the objects
            stand unrotated: their orientation tracks' frames are the
            world's).
        times: (T + 1,) increasing model times, times[0] the start.
        grasp_reach: An object within this distance of the end effector when
            the gripper command rises through 0.5 is held from then until it
            falls through 0.5 (the simulation's `GraspLatch` rule).

    Returns:
        `TaskGaussians`.
    """
    times = np.asarray(times, dtype=float)
    if times.ndim != 1 or len(times) < 2 or np.any(np.diff(times) <= 0):
        raise ImitationError("times must be at least 2 increasing values")
    names = policy.relation_names
    missing = [n for n in names if n not in objects]
    if missing:
        raise ImitationError(
            f"objects lack {missing}; the task model "
            f"relates the end effector to {list(names)}"
        )
    positions = np.array(
        [np.asarray(objects[n], dtype=float) for n in names]
    ).reshape(len(names), 3)
    held = np.zeros(len(names), dtype=bool)
    offsets = np.zeros((len(names), 3))
    q = np.array(q0, dtype=float)
    if q.shape != (policy.num_positions,):
        raise ImitationError(
            f"q0 must have shape ({policy.num_positions},), got {q.shape}"
        )
    unrotated = np.tile(np.eye(3), (len(names), 1, 1))
    closed = False
    out = {
        k: []
        for k in (
            "mean",
            "information",
            "end_effector",
            "jacobian",
            "gripper",
            "held",
        )
    }
    for i, t in enumerate(times):
        x_E, J = kinematics.position(q), kinematics.jacobian(q)
        command = policy.targets(t)["gripper"]
        now_closed = command is not None and command > 0.5
        if now_closed and not closed:
            held = np.linalg.norm(positions - x_E, axis=1) <= grasp_reach
            offsets = positions - x_E
        elif not now_closed:
            held = np.zeros_like(held)
        closed = now_closed
        positions[held] = x_E + offsets[held]
        for key, value in (
            ("mean", q),
            ("end_effector", x_E),
            ("jacobian", J),
            ("held", held.copy()),
            ("gripper", np.nan if command is None else command),
        ):
            out[key].append(value)
        if i + 1 < len(times):
            turning = {}
            if policy.orientation_names:
                turning = {
                    "rotation": kinematics.rotation(q),
                    "angular_jacobian": kinematics.angular_jacobian(q),
                    "object_rotations": unrotated,
                }
            # Sigma_hat(t + 1) belongs to the layer of q_hat(t + 1).
            q, sigma, _ = policy.step(
                times[i + 1],
                q,
                x_E,
                J,
                positions,
                attached=held,
                dt=times[i + 1] - t,
                **turning,
            )
            out["information"].append(np.linalg.inv(sigma))
    # The start layer is fixed; it takes the first step's information.
    info = out["information"][:1] + out["information"]
    return TaskGaussians(
        time=times,
        mean=np.array(out["mean"]),
        information=0.5 * (np.array(info) + np.transpose(info, (0, 2, 1))),
        end_effector=np.array(out["end_effector"]),
        jacobian=np.array(out["jacobian"]),
        gripper=np.array(out["gripper"], dtype=float),
        held=np.array(out["held"]),
    )


@dataclasses.dataclass
class PlannerSettings:
    """Settings of the time-layered roadmap and its search.

    Attributes:
        narrow_samples: Offsets drawn from N(0, narrow_sigma^2 I), metres.
        narrow_sigma: Their standard deviation, metres.
        wide_samples: Offsets drawn uniformly from the box +-wide_extent.
        wide_extent: (3,) half-widths of that box, metres.
        connect_radius: Offsets this close are neighbours, metres.
        smoothness_sigma: rad; a step deviating from the step of q_hat by
            this much costs 1 (the smoothness term).
        damping: lambda of the map P(t) from offsets to joints (Eq. 12).
        pin_radius: At the time steps where the gripper closes or opens,
            only offsets this small are allowed, metres: the plan grasps
            and releases where the task does (there the learned relation
            to the object is what matters, and a detour must not move the
            grasp).
        budget_s: Seconds the search may take.
        seed: Seed of the offset samples.
    """

    narrow_samples: int = 60
    narrow_sigma: float = 0.02
    wide_samples: int = 400
    wide_extent: list[float] = dataclasses.field(
        default_factory=lambda: [0.15, 0.15, 0.25]
    )
    connect_radius: float = 0.08
    smoothness_sigma: float = 0.05
    damping: float = 0.1
    pin_radius: float = 0.01
    budget_s: float = 120.0
    seed: int = 0

    def __post_init__(self):
        self.validate()

    def validate(self):
        """Raises ImitationError naming the first setting out of range."""
        for name in (
            "narrow_sigma",
            "connect_radius",
            "smoothness_sigma",
            "budget_s",
            "pin_radius",
        ):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise ImitationError(
                    f"planner setting {name} must be > 0, got {value!r}"
                )
        for name in ("narrow_samples", "wide_samples", "seed"):
            if int(getattr(self, name)) < 0:
                raise ImitationError(f"planner setting {name} must be >= 0")
        extent = np.asarray(self.wide_extent, dtype=float)
        if extent.shape != (3,) or np.any(extent < 0):
            raise ImitationError(
                "planner setting wide_extent must be 3 values >= 0"
            )

    def offsets(self):
        """(K + 1, 3) end-effector offsets, row 0 the zero offset."""
        rng = np.random.default_rng(self.seed)
        extent = np.asarray(self.wide_extent, dtype=float)
        return np.vstack(
            [
                np.zeros((1, 3)),
                rng.normal(
                    0.0, self.narrow_sigma, (int(self.narrow_samples), 3)
                ),
                rng.uniform(-extent, extent, (int(self.wide_samples), 3)),
            ]
        )


@dataclasses.dataclass
class GlobalPlan:
    """The result of `plan_global`.

    Attributes:
        time: (T + 1,) model times.
        q: (T + 1, m) the planned configurations.
        offsets: (T + 1,) index of the offset each layer used (0: q_hat).
        cost: Total cost of the plan (Eq. 20 + obstacles + smoothness).
        eq20_cost: Its Eq. 20 part alone.
        expanded: Nodes the search expanded.
        planning_s: Wall-clock seconds of the search and its checks.
        collision_checks: Configurations checked for collision.
        edge_checks: Edges checked for collision.
        refined: Whether `q` was refined after the search (see
            `plan_refinement`); False: the A* sequence itself.
    """

    time: np.ndarray
    q: np.ndarray
    offsets: np.ndarray
    cost: float
    eq20_cost: float
    expanded: int
    planning_s: float
    collision_checks: int
    edge_checks: int
    refined: bool = False


class LayeredRoadmap:
    """Sampled configurations at every time step and their costs.

    Args:
        gaussians: `TaskGaussians` of the task.
        settings: `PlannerSettings`.
        position_lower_limits, position_upper_limits: (m,) joint limits the
            samples are clipped to.
        velocity_limits: (m,) rad/s; consecutive nodes may differ by at
            most velocity_limit * dt per joint.
    """

    def __init__(
        self,
        gaussians,
        settings,
        *,
        position_lower_limits,
        position_upper_limits,
        velocity_limits,
    ):
        self.gaussians = gaussians
        self.settings = settings
        # Imported here: every scenario load imports this module (for
        # `PlannerSettings`), and only a global plan needs scipy.spatial.
        from scipy.spatial import cKDTree

        self.offsets = settings.offsets()
        tree = cKDTree(self.offsets)
        self.neighbours = [
            np.asarray(sorted(n), dtype=int)
            for n in tree.query_ball_point(
                self.offsets, settings.connect_radius
            )
        ]
        self._lower = np.asarray(position_lower_limits, dtype=float)
        self._upper = np.asarray(position_upper_limits, dtype=float)
        self._velocity = np.asarray(velocity_limits, dtype=float)
        self._layers = {}

    @property
    def num_layers(self):
        return len(self.gaussians.time)

    def layer(self, t):
        """(configurations (K + 1, m), Eq. 20 costs (K + 1,)) of layer t."""
        if t not in self._layers:
            g = self.gaussians
            P = damped_least_squares(g.jacobian[t], self.settings.damping)
            q = g.mean[t] + self.offsets @ P.T
            q = np.clip(q, self._lower, self._upper)
            self._layers[t] = (
                q,
                mahalanobis_cost(q, g.mean[t], g.information[t]),
            )
        return self._layers[t]

    def step_reach(self, t):
        """(m,) most a joint may move from layer t to t + 1, rad."""
        dt = self.gaussians.time[t + 1] - self.gaussians.time[t]
        return self._velocity * dt


def plan_global(
    gaussians,
    checker,
    settings=None,
    *,
    position_lower_limits,
    position_upper_limits,
    velocity_limits,
    obstacles=(),
    on_progress=None,
):
    """The most likely sequence q_1..T (Eq. 19) by A* on a layered roadmap.

    Args:
        gaussians: `TaskGaussians` (see `combined_gaussians`).
        checker: Collision checks, with methods `config_free(q, carrying)`,
            `edge_free(q1, q2, carrying)`, `obstacle_distances(q, carrying)`
            ((num obstacles,) signed distances from the robot) and counters
            `config_checks`, `edge_checks`.
        settings: `PlannerSettings` (defaults if None).
        position_lower_limits, position_upper_limits, velocity_limits: (m,).
        obstacles: per obstacle of `checker`, (alpha, beta, length_scale) of
            its Eq. 17-18 Gaussian, in the cost of every node.
        on_progress: Called with the fraction of the layers reached.

    Returns:
        `GlobalPlan`.

    Raises:
        PlanningError: the start is in collision, a layer has no
            collision-free sample (the task is blocked there), the search
            exhausts the roadmap, or the budget runs out.
    """
    settings = settings or PlannerSettings()
    start_s = time.perf_counter()
    checks0 = (checker.config_checks, checker.edge_checks)
    roadmap = LayeredRoadmap(
        gaussians,
        settings,
        position_lower_limits=position_lower_limits,
        position_upper_limits=position_upper_limits,
        velocity_limits=velocity_limits,
    )
    T = roadmap.num_layers - 1
    carrying = gaussians.carrying
    q_start = gaussians.mean[0]
    if not checker.config_free(q_start, bool(carrying[0])):
        raise PlanningError(
            "the start configuration is in collision with an obstacle"
        )
    params = np.asarray(obstacles, dtype=float).reshape(-1, 3)

    def obstacle_cost(q, t):
        # The node's Mahalanobis distance under each obstacle's Gaussian
        # (Eq. 17-18) at its closest robot point.
        if not len(params):
            return 0.0
        cost = 0.0
        for d, (alpha, beta, scale) in zip(
            checker.obstacle_distances(q, bool(carrying[t])),
            params,
            strict=True,
        ):
            displacement, variance = clearance_constraint(
                d, _UNIT, alpha, beta, scale
            )
            cost += float(displacement @ displacement) / variance
        return cost

    # Where the gripper closes or opens, only the samples near q_hat.
    closed = np.nan_to_num(gaussians.gripper) > 0.5
    pinned = np.zeros(T + 1, dtype=bool)
    pinned[1:] = closed[1:] != closed[:-1]
    near = np.linalg.norm(roadmap.offsets, axis=1) <= settings.pin_radius

    # The heuristic: the least Eq. 20 cost of a collision-free node of each
    # layer, summed over the layers ahead.
    least = np.zeros(T + 1)
    for t in range(1, T + 1):
        q, cost = roadmap.layer(t)
        for k in np.argsort(cost, kind="stable"):
            if pinned[t] and not near[k]:
                continue
            if checker.config_free(q[k], bool(carrying[t])):
                least[t] = cost[k]
                break
        else:
            raise PlanningError(
                f"no collision-free configuration near the task at "
                f"t = {gaussians.time[t]:.2f} s (layer {t} of {T}): the goal "
                f"is unreachable there; widen the planner's samples or move "
                f"the obstacle"
            )
    ahead = np.concatenate([np.cumsum(least[::-1])[::-1][1:], [0.0]])
    step_q = np.diff(gaussians.mean, axis=0)
    smooth_var = settings.smoothness_sigma**2
    node_cost = {}

    def cost_of(t, k):
        key = (t, k)
        if key not in node_cost:
            q, cost = roadmap.layer(t)
            node_cost[key] = float(cost[k]) + obstacle_cost(q[k], t)
        return node_cost[key]

    def successors(node):
        t, k = node
        if t >= T:
            return
        q_here = roadmap.layer(t)[0][k]
        q_next, _ = roadmap.layer(t + 1)
        candidates = roadmap.neighbours[k]
        if pinned[t + 1]:
            candidates = candidates[near[candidates]]
        steps = q_next[candidates] - q_here
        ok = np.all(np.abs(steps) <= roadmap.step_reach(t) + 1e-12, axis=1)
        deviation = np.sum((steps - step_q[t]) ** 2, axis=1) / smooth_var
        for j in np.flatnonzero(ok):
            k2 = int(candidates[j])
            yield (t + 1, k2), cost_of(t + 1, k2) + float(deviation[j])

    def edge_valid(a, b):
        q_a = roadmap.layer(a[0])[0][a[1]]
        q_b = roadmap.layer(b[0])[0][b[1]]
        return checker.edge_free(
            q_a, q_b, bool(carrying[a[0]] or carrying[b[0]])
        )

    reached = [0]

    def on_expand(node):
        if on_progress is not None and node[0] > reached[0]:
            reached[0] = node[0]
            on_progress(node[0] / T)

    remaining = settings.budget_s - (time.perf_counter() - start_s)
    if remaining <= 0:
        raise PlanningError(
            f"the planning budget of {settings.budget_s:g} s ran out while "
            f"sampling the roadmap; raise budget_s "
            f"(reproduction.planner.budget_s in a scenario)"
        )
    try:
        result = astar(
            (0, 0),
            successors,
            lambda node: ahead[node[0]],
            lambda node: node[0] == T,
            edge_valid=edge_valid,
            budget_s=remaining,
            on_expand=on_expand,
        )
    except BudgetExceededError as e:
        raise PlanningError(
            f"global planning: {e}; reached layer {reached[0]} of {T}; raise "
            f"budget_s (reproduction.planner.budget_s in a scenario) or "
            f"widen the samples"
        ) from None
    except NoPathError as e:
        raise PlanningError(
            f"global planning: {e}; reached layer {reached[0]} of {T} "
            f"(t = {gaussians.time[reached[0]]:.2f} s)"
        ) from None
    ks = np.array([k for _, k in result.path])
    q = np.array([roadmap.layer(t)[0][k] for t, k in result.path])
    eq20 = float(sum(roadmap.layer(t)[1][k] for t, k in result.path[1:]))
    return GlobalPlan(
        time=gaussians.time.copy(),
        q=q,
        offsets=ks,
        cost=result.cost,
        eq20_cost=eq20,
        expanded=result.expanded,
        planning_s=time.perf_counter() - start_s,
        collision_checks=checker.config_checks - checks0[0],
        edge_checks=checker.edge_checks - checks0[1],
    )


__all__ = [
    "GlobalPlan",
    "LayeredRoadmap",
    "PlannerSettings",
    "PlanningError",
    "TaskGaussians",
    "combined_gaussians",
    "mahalanobis_cost",
    "plan_global",
]
