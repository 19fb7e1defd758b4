"""Three standard baselines on the same demonstrations: DMP, ProMP and GMR.

All model the end-effector path and the gripper command over the phase
s = (t - t_0) / duration of each demonstration (no DDTW: time
normalisation is what they do), as a 4-D trajectory (x, y, z, gripper):

- **ProMP** (`movement_primitives.promp.ProMP`, Paraschos et al. 2013):
  a Gaussian over the weights of radial basis functions, fitted by EM to
  all demonstrations. It is then *conditioned* (its Eq. 5-6) on what it
  can be told about the new situation: the arm's start position at s = 0,
  and two via-points, the hand at the new cup position where the
  demonstrations closed the gripper and at the new goal where they opened
  it (each as the new object position plus the mean demonstrated offset
  of the hand from that object at that phase). That is the same
  information the relations of our model carry at those instants. Its
  gripper command is the unconditioned ProMP's.
  Demonstrations without a gripper command (a reach) have no grasp and
  release: the ProMP is conditioned on the start and on the hand at the
  new goal at phase 1.
- **DMP** (`movement_primitives.dmp.DMP`, Ijspeert et al. 2013): a
  dynamical movement primitive that imitates the demonstrations' mean over
  phase (each resampled to a common phase grid, then averaged), run for
  the mean duration from the new start to the new goal: the goal object's
  new position plus the mean demonstrated offset of the hand from it at
  the end. Its gripper command is the mean's, imitated in the same DMP.
- **GMR** (`gmr.GMM`, Calinon-style): a Gaussian mixture over (s, x, y, z,
  gripper), and Gaussian mixture regression of the rest given s. It is
  told nothing about the new situation: it reproduces the demonstrated
  mean motion.

A baseline yields a `PlannedPath` (time, hand positions, gripper command),
which `execute_path` plays on the scenario's imitator arm in the same
Drake world as our reproduction: inverse kinematics of the path
(`inverse_kinematics.solve_path`, the hand held at the arm's initial
rotation: the baselines model no orientation), the same joint-level PD
position control, the same `GraspLatch` grasp rule. The fitting imports
no pydrake; `execute_path` loads it on use. The `movement_primitives`
and `gmr` packages are the optional extra `.[baselines]`.
"""

import dataclasses

import numpy as np

from drake_imitation.errors import ImitationError

BASELINES = ("dmp", "promp", "gmr")

#: The packages each baseline needs (the `.[baselines]` extra;
#: movement_primitives' DMPs import pytransform3d, which it does not
#: require).
PACKAGES = {
    "dmp": ("movement_primitives", "pytransform3d"),
    "promp": ("movement_primitives",),
    "gmr": ("gmr",),
}

# Standard deviation of a ProMP conditioning point, metres (small: the
# ProMP is asked to pass through it, not to trade it off).
VIA_POINT_SIGMA = 0.0005


@dataclasses.dataclass
class PlannedPath:
    """A hand path planned by a baseline.

    Attributes:
        time: (N,) seconds from 0, increasing.
        end_effector: (N, 3) hand positions, metres.
        gripper: (N,) command, 1 closed, 0 open.
        given: What the baseline was told about the new situation (text).
    """

    time: np.ndarray
    end_effector: np.ndarray
    gripper: np.ndarray
    given: str = ""


def _require(module, extra="baselines"):
    import importlib

    try:
        return importlib.import_module(module)
    except ImportError as e:
        missing = (e.name or module).split(".")[0]
        raise ImitationError(
            f"the {missing} package is needed for this "
            f"baseline: pip install -e '.[{extra}]'"
        ) from None


def phase_samples(demos):
    """Each demonstration as (phase (T,), (T, 4) [x_E, gripper]).

    The gripper column is 0 for demonstrations without a gripper command.
    """
    if not demos:
        raise ImitationError("baselines need at least one demonstration")
    out = []
    for i, demo in enumerate(demos):
        if demo.duration <= 0:
            raise ImitationError(f"demonstration {i}: zero duration, no phase")
        s = (demo.time - demo.time[0]) / demo.duration
        g = np.zeros(demo.num_samples) if demo.gripper is None else demo.gripper
        out.append((s, np.column_stack([demo.end_effector, g])))
    return out


def mean_duration(demos):
    """Mean demonstrated duration, seconds (the baselines' duration)."""
    return float(np.mean([d.duration for d in demos]))


def grasp_phases(demos):
    """Mean phases where the demonstrations close and open the gripper.

    Returns:
        (s_close, s_open) in [0, 1].

    Raises:
        ImitationError: if a demonstration never closes and reopens.
    """
    closes, opens = [], []
    for i, (s, y) in enumerate(phase_samples(demos)):
        closed = np.flatnonzero(y[:, 3] >= 0.5)
        if closed.size == 0:
            raise ImitationError(f"demonstration {i}: the gripper never closes")
        after = np.flatnonzero(y[closed[0] :, 3] < 0.5)
        if after.size == 0:
            raise ImitationError(
                f"demonstration {i}: the gripper never opens again"
            )
        closes.append(s[closed[0]])
        opens.append(s[closed[0] + after[0]])
    return float(np.mean(closes)), float(np.mean(opens))


def mean_offset(demos, name, phase):
    """Mean over the demonstrations of x_E - x_object at a phase, m."""
    offsets = []
    for demo, (s, y) in zip(demos, phase_samples(demos), strict=True):
        if name not in demo.objects:
            raise ImitationError(f"the demonstrations have no object {name!r}")
        obj = demo.objects[name]
        offsets.append(
            [np.interp(phase, s, y[:, k] - obj[:, k]) for k in range(3)]
        )
    return np.mean(offsets, axis=0)


class ProMPBaseline:
    """A ProMP over (x, y, z, gripper) on the demonstrations' phase.

    Args:
        demos: `Demonstration`s (with a gripper command).
        n_weights_per_dim: Radial basis functions per dimension.
    """

    def __init__(self, demos, *, n_weights_per_dim=25):
        promp = _require("movement_primitives.promp")
        samples = phase_samples(demos)
        self.demos = list(demos)
        self.duration = mean_duration(demos)
        self.promp = promp.ProMP(n_dims=4, n_weights_per_dim=n_weights_per_dim)
        self.promp.imitate([s for s, _ in samples], [y for _, y in samples])
        #: Whether the demonstrations grasp and release (else: a reach,
        #: conditioned on the start and the goal at phase 1).
        self.grasping = all(
            d.gripper is not None and d.gripper.max() >= 0.5 for d in demos
        )

    def plan(self, start, objects, *, carried="cup", goal="target", rate=50.0):
        """The ProMP conditioned on the new start and via-points.

        Args:
            start: (3,) the arm's end-effector position at t = 0.
            objects: mapping name -> (3,) new position (the carried object
                and the goal; others unused).
            carried, goal: Object names (`carried` unused for
                demonstrations without a grasp).
            rate: Samples per second of the returned path.

        Returns:
            A `PlannedPath` of the mean of the conditioned ProMP.
        """
        if self.grasping:
            s_close, s_open = grasp_phases(self.demos)
            vias = ((carried, s_close), (goal, s_open))
        else:
            vias = ((goal, 1.0),)
        points = [(0.0, np.asarray(start, float))]
        for name, phase in vias:
            offset = mean_offset(self.demos, name, phase)
            points.append((phase, np.asarray(objects[name], float) + offset))
        cov = np.diag([VIA_POINT_SIGMA**2] * 3 + [1e6])  # gripper: free
        conditioned = self.promp
        for phase, x in points:
            conditioned = conditioned.condition_position(
                np.append(x, 0.0), y_cov=cov, t=phase, t_max=1.0
            )
        s = _phase_grid(self.duration, rate)
        y = conditioned.mean_trajectory(s)
        # The gripper command of the unconditioned ProMP: conditioning the
        # positions would shift it through the learned correlations.
        grip = self.promp.mean_trajectory(s)[:, 3]
        return PlannedPath(
            time=s * self.duration,
            end_effector=y[:, :3],
            gripper=np.clip(grip, 0.0, 1.0),
            given="start; "
            + " and ".join(
                f"hand at the new {name} at phase {phase:.2f}"
                for name, phase in vias
            ),
        )


class DMPBaseline:
    """A DMP over (x, y, z, gripper) imitating the demonstrations' mean.

    Args:
        demos: `Demonstration`s (a gripper command is optional).
        n_weights_per_dim: Basis functions of the forcing term per
            dimension.
        num_phases: Samples of the common phase grid the demonstrations
            are resampled to before they are averaged.
    """

    def __init__(self, demos, *, n_weights_per_dim=25, num_phases=201):
        dmp = _require("movement_primitives.dmp")
        self.demos = list(demos)
        self.duration = mean_duration(demos)
        s = np.linspace(0.0, 1.0, num_phases)
        mean = np.mean(
            [
                np.column_stack([np.interp(s, t, y[:, k]) for k in range(4)])
                for t, y in phase_samples(demos)
            ],
            axis=0,
        )
        self.dmp = dmp.DMP(
            n_dims=4,
            execution_time=self.duration,
            n_weights_per_dim=n_weights_per_dim,
        )
        self.dmp.imitate(s * self.duration, mean)
        # The mean gripper command at the start and the end.
        self._grip = (mean[0, 3], mean[-1, 3])

    def plan(
        self,
        start,
        objects,
        *,
        carried="cup",
        goal="target",
        rate=50.0,
    ):
        """The DMP run from the new start to the new goal.

        Args:
            start: (3,) the arm's end-effector position at t = 0.
            objects: mapping name -> (3,) new position (only `goal` used).
            carried: Unused (a DMP has no via-points); accepted so that
                every baseline plans alike.
            goal: Name of the goal object: the DMP's goal is its new
                position plus the mean demonstrated offset of the hand
                from it at the end.
            rate: Samples per second of the returned path.

        Returns:
            A `PlannedPath` of the DMP's rollout over the mean duration.
        """
        end = np.asarray(objects[goal], float) + mean_offset(
            self.demos, goal, 1.0
        )
        self.dmp.dt_ = 1.0 / rate
        self.dmp.configure(
            start_y=np.append(np.asarray(start, float), self._grip[0]),
            goal_y=np.append(end, self._grip[1]),
        )
        t, y = self.dmp.open_loop()
        # The rollout's time steps are the DMP's own; put them on the
        # phase grid the other baselines use.
        grid = _phase_grid(self.duration, rate) * self.duration
        path = np.column_stack([np.interp(grid, t, y[:, k]) for k in range(4)])
        return PlannedPath(
            time=grid,
            end_effector=path[:, :3],
            gripper=np.clip(path[:, 3], 0.0, 1.0),
            given=f"start; the new {goal} as the goal (end of the motion)",
        )


class GMRBaseline:
    """A Gaussian mixture over (phase, x, y, z, gripper), regressed on phase.

    Args:
        demos: `Demonstration`s.
        n_components: Mixture components (fewer if there are few samples).
        seed: Seed of the EM initialisation.
    """

    def __init__(self, demos, *, n_components=12, seed=0):
        gmr = _require("gmr")
        samples = phase_samples(demos)
        data = np.vstack([np.column_stack([s, y]) for s, y in samples])
        k = int(max(1, min(n_components, len(data) // 8)))
        self.duration = mean_duration(demos)
        self.gmm = gmr.GMM(n_components=k, random_state=seed)
        self.gmm.from_samples(
            data, init_params="kmeans++", oracle_approximating_shrinkage=True
        )

    def plan(
        self,
        start=None,
        objects=None,
        *,
        carried="cup",
        goal="target",
        rate=50.0,
    ):
        """The regressed mean path. It is told nothing about the new
        situation: `start`, `objects`, `carried` and `goal` are ignored
        (they are accepted so that every baseline plans alike)."""
        s = _phase_grid(self.duration, rate)
        y = self.gmm.predict(np.array([0]), s[:, None])
        return PlannedPath(
            time=s * self.duration,
            end_effector=y[:, :3],
            gripper=np.clip(y[:, 3], 0.0, 1.0),
            given="nothing (the demonstrated mean over phase)",
        )


def _phase_grid(duration, rate):
    return np.linspace(0.0, 1.0, max(int(round(duration * rate)), 1) + 1)


def fit_baseline(name, demos, *, seed=0):
    """Fits baseline `name` ("dmp", "promp" or "gmr") to the
    demonstrations.

    Returns:
        A `DMPBaseline`, `ProMPBaseline` or `GMRBaseline`; its
        `plan(start, objects, *, carried, goal)` gives the `PlannedPath`
        for a new situation.
    """
    if name == "dmp":
        return DMPBaseline(demos)
    if name == "promp":
        return ProMPBaseline(demos)
    if name == "gmr":
        return GMRBaseline(demos, seed=seed)
    raise ImitationError(
        f"unknown baseline {name!r}; choose one of {list(BASELINES)}"
    )


def plan_baseline(
    name, demos, start, objects, *, carried="cup", goal="target", seed=0
):
    """Fits baseline `name` and plans the path of a new situation."""
    return fit_baseline(name, demos, seed=seed).plan(
        start, objects, carried=carried, goal=goal
    )


def execute_path(scenario, path, *, extra_time=None):
    """Plays a planned hand path on the scenario's imitator arm.

    The path is turned into joint targets by `solve_path` (warm-started
    from the imitator's initial positions, which are also its posture;
    the hand held at its initial rotation, as a baseline plans no
    orientation, unless that puts the path out of reach),
    played by a `SimulatedDemonstrator` under the arm's joint-level PD
    position control, with the gripper command through the `GraspLatch`,
    in the world of `scenario.reproduction` (placements, obstacles).

    Args:
        scenario: A `Scenario`.
        path: A `PlannedPath`.
        extra_time: Simulated seconds after the path ends;
            `reproduction.extra_time` by default.

    Returns:
        dict with `station`, `context`, `log` (a `Demonstration` at
        `experiment.LOG_RATE`), `wall_s`, `sim_s`, like
        `experiment.run_reproduction`, and `rotation_held` (False: the
        path was solved for its positions alone).

    Raises:
        ImitationError: if the arm cannot reach a point of the path.
    """
    import time

    from pydrake.systems.analysis import Simulator

    from drake_imitation.core.tasks.inverse_kinematics import solve_path
    from drake_imitation.experiments.experiment import LOG_RATE
    from drake_imitation.experiments.recording import advance
    from drake_imitation.station.models import (
        initial_positions,
        make_arm_kinematics,
    )
    from drake_imitation.station.station import build_station
    from drake_imitation.station.wiring import with_person
    from drake_imitation.systems.person import SimulatedDemonstrator

    arm = scenario.imitator
    kinematics = make_arm_kinematics(arm, "imitator")
    q0 = initial_positions(arm, kinematics.num_positions, "imitator")
    # The baselines plan positions only. Left to the posture term, the
    # hand turned by up to 23 degrees between grasp and release, and the
    # welded cup with it (it landed on its rim): it keeps the rotation it
    # starts with, so the carried cup stays upright, as our reproduction's
    # orientation tracks keep it. A path that the held rotation puts out
    # of reach is solved for its positions alone (a baseline is judged by
    # its plan, not by a rotation it never chose).
    held = np.repeat(
        kinematics.rotation(q0)[None], len(path.end_effector), axis=0
    )
    try:
        joints = solve_path(
            kinematics, path.end_effector, q0, posture=q0, orientations=held
        )
        rotation_held = True
    except ImitationError:
        rotation_held = False
        try:
            joints = solve_path(kinematics, path.end_effector, q0, posture=q0)
        except ImitationError as e:
            reason = str(e).replace("demonstrator cannot reach ", "")
            raise ImitationError(
                f"the imitator cannot reach the planned path: {reason}"
            ) from None
    gripper = (np.asarray(path.gripper) >= 0.5).astype(float)
    config = scenario.reproduction
    station = build_station(
        scenario,
        arm,
        config.placements,
        field="imitator",
        record_rate=LOG_RATE,
        obstacles=config.obstacles,
        obstacle_constraints=False,
    )
    # The baseline's path is played open loop, as the person plays theirs.
    world = with_person(
        station, SimulatedDemonstrator(path.time, joints, gripper)
    )
    simulator = Simulator(world.diagram)
    simulator.Initialize()
    sim_s = float(path.time[-1]) + (
        config.extra_time if extra_time is None else extra_time
    )
    start = time.perf_counter()
    advance(station, simulator, sim_s, "baseline execution")
    return {
        "station": station,
        "context": simulator.get_context(),
        "log": station.recorder.demonstration(simulator.get_context()),
        "wall_s": time.perf_counter() - start,
        "sim_s": sim_s,
        "rotation_held": rotation_held,
    }


def imitator_start(scenario):
    """The imitator's end-effector position at its initial positions."""
    from drake_imitation.station.models import (
        initial_positions,
        make_arm_kinematics,
    )

    kinematics = make_arm_kinematics(scenario.imitator, "imitator")
    q0 = initial_positions(
        scenario.imitator, kinematics.num_positions, "imitator"
    )
    return np.asarray(kinematics.position(q0), float)
