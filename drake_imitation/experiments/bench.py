"""Performance figures, measured side by side in one run (medians).

`drake-imitation bench` prints them; `--json` gives the same figures as one
JSON object with these stable names:

- `relation_update_us`: one `RelationController` update in isolation (the
  Python callback: ports, kinematics, policy step) for the 7-DoF
  human-like arm with 5 relations and the joint relation. Target <= 50.
  (`metrics.json`'s `controller_update_us` is the same update measured
  inside a run, the closed loop; `closed_loop_update_us` here.)
- `relation_update_orientation_us`: the same update with orientation
  tracks (the world's and one per object, 6 in all) fused as well, and
  `orientation_update_ratio`, it over `relation_update_us` (measured
  interleaved). Target <= 1.3.
- `relation_update_call_us`: the same update evaluated through Drake
  (`EvalUniquePeriodicDiscreteUpdate`), including the framework's dispatch.
- `drake_python_event_us`, `drake_jacobian_us`: the floors this sits on: an
  empty Python periodic update, and one translational Jacobian of the
  controller plant at a new q.
- `learning_s`: `learn_task` on 8 demonstrations x 1000 samples x 5 objects
  (with joints, gripper, DDTW alignment), with the default local-quadratic
  estimator. Target < 0.5. `learning_parzen_s`: the same with the paper's
  Parzen estimator (Eq. 7-9), measured interleaved.
- `ddtw_ms`, `raw_dtw_ms`, `ddtw_over_raw`: `ddtw` against dtaidistance's
  C DTW path on the raw series of the same demonstrations. Target <= 1.5.
- `realtime_factor`: simulated over wall-clock time of the closed-loop
  reproduction of `pick_and_place_robot.yaml` at its own controller rate
  and time step. Target >= 10. `plant_floor_rtf`: the same station, scene
  and time step with the controller replaced by a constant command (the
  arm held at its start; what Drake's plant alone allows), measured
  interleaved with it; `rtf_over_floor`, their ratio, target >= 0.7.
  `closed_loop_update_us`: the controller's update inside that run.
- `trial_wall_s`: one whole warm `simulate` of `pick_and_place_robot.yaml`
  (demonstrations, learning, reproduction, metrics, plots, replay), wall
  clock. Target <= 4.
- `obstacle_source_us`: the `ObstacleConstraintSource` (SceneGraph
  distances for every link against 3 obstacles) at a new arm state;
  `controller_update_obstacles_us`: the controller update with 5 relations
  and those whole-body constraints; `controller_with_obstacles_us`: both,
  one control step's obstacle-aware cost. Target <= 150.
  `obstacle_source_holding_us`: the source with the cup held (its
  geometries are measured as the hand's too). The floors under them:
  `policy_step_obstacles_us`, the compiled `IncrementalPolicy.step` alone
  with those constraints (the rest of the controller update is ports and
  kinematics); `scenegraph_pose_update_us` and `scenegraph_pair_query_us`,
  SceneGraph's geometry pose update at a new arm state and one
  robot-obstacle distance query, of the `scenegraph_pairs_asked` the
  source asks.
- `planning_s`: global planning (Sec. V-C) of `u_obstacle.yaml` with
  T = 100 time steps; `incremental_reproduction_s`: the simulated
  incremental reproduction of the same scenario (wall clock);
  `planning_over_incremental`: their ratio, target <= 20;
  `collision_checks_per_s`: configurations checked per second of planning.
- `tracker_fps`: `MarkerTracker` frames per second (detection, compound
  fits, Kalman filters) on one Drake-rendered 640x480 frame showing
  `tracker_markers` markers (16: four compounds of 4). Target >= 60.
- `video_capture_frames_per_s`: `drake-imitation capture`'s video path:
  frames per second decoded from scenarios/capture/demo.mp4 (OpenCV) and
  tracked (the person's 12 arm markers, the cup's 5, the pad's), the
  first 30 x repeats frames. No target.
- `capture_over_duration`: wall-clock time of one marker-captured
  pick-and-place demonstration (simulate the person, render 640x480 at
  30 Hz, track, smooth, fit the arm model) over its duration.
- `arm_update_us_<arm>`: the controller update on each shipped arm
  (human_arm, schunk_arm, ur5, xarm7, so101) with 2 relations and no
  joint relation.
- `cli_help_s`: `drake-imitation --help` in a new process, start to exit
  (the package loads numpy, numba, pydrake only on first use). Target
  <= 0.5.
"""

import copy
import statistics
import time

import numpy as np

_SCENARIO = "pick_and_place.yaml"
#: The trial `trial_wall_s` and `realtime_factor` measure.
_TRIAL_SCENARIO = "pick_and_place_robot.yaml"

#: Each figure's target, name -> (comparison, value): printed beside the
#: figure by `drake-imitation bench` (never in `--json`).
TARGETS = {
    "relation_update_us": ("<=", 50.0),
    "orientation_update_ratio": ("<=", 1.3),
    "learning_s": ("<", 0.5),
    "ddtw_over_raw": ("<=", 1.5),
    "realtime_factor": (">=", 10.0),
    "rtf_over_floor": (">=", 0.7),
    "trial_wall_s": ("<=", 4.0),
    "controller_with_obstacles_us": ("<=", 150.0),
    "planning_over_incremental": ("<=", 20.0),
    "tracker_fps": (">=", 60.0),
    "cli_help_s": ("<=", 0.5),
}


def verdict(name, value):
    """ "target <= 50: met" (or "NOT met") for a figure with a target,
    else ""."""
    if name not in TARGETS:
        return ""
    comparison, target = TARGETS[name]
    met = {
        "<=": value <= target,
        "<": value < target,
        ">=": value >= target,
    }[comparison]
    return f"target {comparison} {target:g}: {'met' if met else 'NOT met'}"


def _median_us(function, repeats):
    samples = []
    for _ in range(repeats):
        start = time.perf_counter()
        function()
        samples.append(time.perf_counter() - start)
    return statistics.median(samples) * 1e6


def synthetic_demonstrations(
    num_demos=8,
    num_samples=1000,
    num_objects=5,
    num_joints=7,
    seed=0,
    orientation=False,
):
    """Pick-and-place-like demonstrations of a given size (for timing);
    with `orientation`, the planned hand rotations and every object's
    rotation (the identity) recorded."""
    from drake_imitation.core.demonstration import Demonstration
    from drake_imitation.core.rotations import matrix_to_quaternion
    from drake_imitation.core.tasks.human_motion import pick_and_place_motion

    rng = np.random.default_rng(seed)
    demos = []
    for _ in range(num_demos):
        duration = rng.uniform(6.0, 8.0)
        motion = pick_and_place_motion(
            rng,
            home=[0.3, 0.0, 1.0],
            grasp=[0.35, -0.15, 0.77],
            place=[0.35, 0.15, 0.77],
            duration=duration,
            rate=(num_samples - 1) / duration,
        )
        hand = motion.hand[:num_samples]
        objects = {
            f"object{k}": np.tile(rng.uniform(-0.5, 0.5, 3), (len(hand), 1))
            for k in range(num_objects)
        }
        phase = np.linspace(0.0, 1.0, len(hand))[:, None]
        joints = np.sin(np.pi * phase * rng.uniform(0.5, 2.0, num_joints))
        turning = {}
        if orientation:
            turning = {
                "orientation": matrix_to_quaternion(
                    motion.orientation[:num_samples]
                ),
                "object_orientations": {
                    n: np.tile([1.0, 0.0, 0.0, 0.0], (len(hand), 1))
                    for n in objects
                },
            }
        demos.append(
            Demonstration(
                time=motion.time[:num_samples],
                end_effector=hand,
                objects=objects,
                joints=joints,
                gripper=motion.gripper[:num_samples],
                **turning,
            )
        )
    return demos


def bench_cli_help(repeats):
    """`drake-imitation --help` in a new Python process, wall clock."""
    import subprocess
    import sys

    command = [sys.executable, "-m", "drake_imitation.cli", "--help"]
    samples = []
    for _ in range(max(repeats, 1)):
        start = time.perf_counter()
        subprocess.run(command, check=True, capture_output=True)
        samples.append(time.perf_counter() - start)
    return {"cli_help_s": statistics.median(samples)}


# The arms of bench_arms: scenario file -> figure suffix.
_ARM_SCENARIOS = {
    "pick_and_place.yaml": "human_arm",
    "pick_and_place_robot.yaml": "schunk_arm",
    "pick_and_place_ur5.yaml": "ur5",
    "pick_and_place_xarm7.yaml": "xarm7",
    "pick_and_place_so101.yaml": "so101",
}


def bench_arms(repeats):
    """The controller update on each shipped arm: 2 relations (cup,
    target), no joint relation (the bodies differ), the arm's own
    kinematics; `arm_update_us_<arm>`."""
    from pydrake.common.value import AbstractValue

    from drake_imitation.core.learning import learn_task
    from drake_imitation.core.obstacles import ClearanceConstraints
    from drake_imitation.core.reproduction import IncrementalPolicy
    from drake_imitation.station.loading import load_scenario
    from drake_imitation.station.models import MODELS_DIR, make_arm_kinematics
    from drake_imitation.systems.relation_controller import RelationController

    model = learn_task(
        synthetic_demonstrations(num_demos=4, num_samples=40, num_objects=2)
    )
    figures = {}
    for file, arm in _ARM_SCENARIOS.items():
        scenario = load_scenario(MODELS_DIR.parent / "scenarios" / file)
        kinematics = make_arm_kinematics(scenario.imitator, "imitator")
        m = kinematics.num_positions
        policy = IncrementalPolicy(
            model,
            m,
            joint_constraints=False,
            position_lower_limits=kinematics.position_lower_limits,
            position_upper_limits=kinematics.position_upper_limits,
            velocity_limits=kinematics.velocity_limits,
        )
        controller = RelationController(policy, kinematics, update_rate=1e3)
        context = controller.CreateDefaultContext()
        controller.GetInputPort("object_positions").FixValue(
            context, np.random.default_rng(0).uniform(-0.5, 0.5, 6)
        )
        controller.GetInputPort("held_objects").FixValue(context, np.zeros(2))
        controller.GetInputPort("obstacle_constraints").FixValue(
            context, AbstractValue.Make(ClearanceConstraints())
        )
        q0 = np.array(scenario.imitator.initial_positions)
        q_port = controller.GetInputPort("arm_positions")
        for k in range(max(repeats, 1) * 200):
            q_port.FixValue(context, q0 + 0.01 * np.sin(k + np.arange(m)))
            context.SetTime(1e-3 * k)
            controller.EvalUniquePeriodicDiscreteUpdate(context)
        seconds = controller.update_seconds(context)
        figures[f"arm_update_us_{arm}"] = float(np.median(seconds) * 1e6)
    return figures


def bench_controller(repeats):
    """Controller update time, 7-DoF arm, 5 relations + joint relation."""
    from pydrake.common.value import AbstractValue
    from pydrake.systems.framework import LeafSystem

    from drake_imitation.core.learning import learn_task
    from drake_imitation.core.obstacles import ClearanceConstraints
    from drake_imitation.core.reproduction import IncrementalPolicy
    from drake_imitation.station.loading import load_scenario
    from drake_imitation.station.models import MODELS_DIR, make_arm_kinematics
    from drake_imitation.systems.relation_controller import RelationController

    scenario = load_scenario(MODELS_DIR.parent / "scenarios" / _SCENARIO)
    kinematics = make_arm_kinematics(scenario.imitator, "imitator")
    model = learn_task(
        synthetic_demonstrations(
            num_demos=4, num_samples=40, num_objects=5, orientation=True
        )
    )
    rng = np.random.default_rng(0)
    q0 = np.array(scenario.imitator.initial_positions)
    objects = rng.uniform(-0.5, 0.5, 15)

    def controller_of(orientation):
        policy = IncrementalPolicy(
            model,
            7,
            position_lower_limits=kinematics.position_lower_limits,
            position_upper_limits=kinematics.position_upper_limits,
            velocity_limits=kinematics.velocity_limits,
            orientation=orientation,
        )
        controller = RelationController(policy, kinematics, update_rate=1e3)
        context = controller.CreateDefaultContext()
        controller.GetInputPort("object_positions").FixValue(context, objects)
        controller.GetInputPort("object_quaternions").FixValue(
            context, np.tile([1.0, 0.0, 0.0, 0.0], 5)
        )
        controller.GetInputPort("held_objects").FixValue(context, np.zeros(5))
        controller.GetInputPort("obstacle_constraints").FixValue(
            context, AbstractValue.Make(ClearanceConstraints())
        )
        return controller, context

    # Without and with the orientation tracks (world and 5 objects),
    # interleaved update by update.
    plain, turning = controller_of(False), controller_of(True)
    calls = []
    for k in range(max(repeats, 1) * 200):
        q = q0 + 0.01 * np.sin(k + np.arange(7))
        for controller, context in (plain, turning):
            controller.GetInputPort("arm_positions").FixValue(context, q)
            context.SetTime(1e-3 * k)
            start = time.perf_counter()
            controller.EvalUniquePeriodicDiscreteUpdate(context)
            if controller is plain[0]:
                calls.append(time.perf_counter() - start)
    inner = np.median(plain[0].update_seconds(plain[1])) * 1e6
    with_orientation = np.median(turning[0].update_seconds(turning[1])) * 1e6

    class Empty(LeafSystem):
        def __init__(self):
            LeafSystem.__init__(self)
            self.DeclareDiscreteState(1)
            self.DeclarePeriodicDiscreteUpdateEvent(1e-3, 0.0, self._Update)

        def _Update(self, context, state):
            pass

    empty = Empty()
    empty_context = empty.CreateDefaultContext()
    event_us = _median_us(
        lambda: empty.EvalUniquePeriodicDiscreteUpdate(empty_context),
        200 * max(repeats, 1),
    )
    qs = iter(
        q0 + 0.01 * np.sin(k + np.arange(7))
        for k in range(400 * max(repeats, 1))
    )
    jacobian_us = _median_us(
        lambda: kinematics.jacobian(next(qs)), 200 * max(repeats, 1)
    )
    return {
        "relation_update_us": float(inner),
        "relation_update_orientation_us": float(with_orientation),
        "orientation_update_ratio": float(with_orientation / inner),
        "relation_update_call_us": float(np.median(calls) * 1e6),
        "drake_python_event_us": float(event_us),
        "drake_jacobian_us": float(jacobian_us),
    }


def bench_learning(repeats):
    """learn_task and DDTW timings on 8 x 1000 x 5 demonstrations."""
    from dtaidistance import dtw

    from drake_imitation.core.alignment import ddtw
    from drake_imitation.core.learning import learn_task

    demos = synthetic_demonstrations()
    learning, parzen = [], []
    for _ in range(repeats):  # interleaved, side by side
        learning.append(_timed(lambda: learn_task(demos)))
        parzen.append(_timed(lambda: learn_task(demos, estimator="parzen")))
    a = np.column_stack([demos[0].end_effector, demos[0].gripper])
    b = np.column_stack([demos[1].end_effector, demos[1].gripper])
    ddtw_us, raw_us = [], []
    for _ in range(repeats):  # interleaved, side by side
        ddtw_us.append(_timed(lambda: ddtw(a, b)))
        raw_us.append(
            _timed(lambda: dtw.warping_path_fast(a, b, include_distance=True))
        )
    ddtw_s, raw_s = statistics.median(ddtw_us), statistics.median(raw_us)
    return {
        "learning_s": statistics.median(learning),
        "learning_parzen_s": statistics.median(parzen),
        "ddtw_ms": ddtw_s * 1e3,
        "raw_dtw_ms": raw_s * 1e3,
        "ddtw_over_raw": ddtw_s / raw_s,
    }


def _trial_scenario():
    from drake_imitation.station.loading import load_scenario
    from drake_imitation.station.models import MODELS_DIR

    return load_scenario(MODELS_DIR.parent / "scenarios" / _TRIAL_SCENARIO)


def _floor_rtf(scenario, duration):
    """Real-time factor of the reproduction's station alone: the same
    plant, scene (obstacles included) and time step, the arm commanded to
    hold its start."""
    from pydrake.systems.analysis import Simulator

    from drake_imitation.experiments.experiment import reproduction_station

    station = reproduction_station(scenario)
    diagram = station.diagram
    context = diagram.CreateDefaultContext()
    q0 = np.asarray(scenario.imitator.initial_positions, dtype=float)
    diagram.GetInputPort("imitator.desired_state").FixValue(
        context, np.concatenate([q0, np.zeros_like(q0)])
    )
    diagram.GetInputPort("gripper_command").FixValue(context, [0.0])
    simulator = Simulator(diagram, context)
    simulator.Initialize()
    start = time.perf_counter()
    station.advance(simulator, duration)
    return duration / (time.perf_counter() - start)


def bench_closed_loop(repeats):
    """Real-time factor of the pick-and-place reproduction at its own
    controller rate and time step, against the plant's floor."""
    from drake_imitation.experiments.experiment import (
        learn_from_scenario,
        run_reproduction,
    )
    from drake_imitation.experiments.recording import record_demonstrations

    scenario = _trial_scenario()
    demos = [d for d, _ in record_demonstrations(scenario)]
    model = learn_from_scenario(demos, scenario)
    factors, floors, updates = [], [], []
    for _ in range(max(1, repeats // 2)):  # interleaved, side by side
        run = run_reproduction(scenario, model)
        factors.append(run["sim_s"] / run["wall_s"])
        seconds = run["controller"].update_seconds(run["context"])
        updates.append(np.median(seconds) * 1e6)
        floors.append(_floor_rtf(scenario, run["sim_s"]))
    factor, floor = statistics.median(factors), statistics.median(floors)
    return {
        "realtime_factor": factor,
        "plant_floor_rtf": floor,
        "rtf_over_floor": factor / floor,
        "closed_loop_update_us": float(statistics.median(updates)),
    }


def bench_trial(repeats):
    """One whole warm `simulate` of the trial scenario, wall clock."""
    import tempfile
    from pathlib import Path

    from drake_imitation.experiments.experiment import simulate

    scenario = _trial_scenario()
    walls = []
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(max(1, repeats // 2)):
            walls.append(
                _timed(lambda k=k: simulate(scenario, Path(tmp) / str(k)))
            )
    return {"trial_wall_s": statistics.median(walls)}


def bench_obstacles(repeats):
    """Whole-body obstacle constraints: 3 obstacles, 5 relations."""
    from pydrake.common.value import AbstractValue
    from pydrake.geometry import Role

    from drake_imitation.core.learning import learn_task
    from drake_imitation.core.reproduction import IncrementalPolicy
    from drake_imitation.station.loading import load_scenario
    from drake_imitation.station.models import MODELS_DIR
    from drake_imitation.station.scenario import ObstacleConfig
    from drake_imitation.station.station import build_station
    from drake_imitation.station.wiring import with_person
    from drake_imitation.systems.person import SimulatedDemonstrator
    from drake_imitation.systems.relation_controller import RelationController

    scenario = load_scenario(MODELS_DIR.parent / "scenarios" / _SCENARIO)
    arm = scenario.imitator
    q0 = np.array(arm.initial_positions)
    obstacles = [
        ObstacleConfig(
            name=f"ball{i}",
            shape="sphere",
            size=[0.04],
            position=list(p),
            alpha=0.15,
            beta=1e-4,
        )
        for i, p in enumerate(
            [(0.45, -0.05, 0.95), (0.25, 0.12, 0.95), (0.15, -0.15, 0.85)]
        )
    ]
    station = build_station(
        scenario,
        arm,
        scenario.reproduction.placements,
        field="imitator",
        record_rate=5.0,
        obstacles=obstacles,
    )
    world = with_person(
        station, SimulatedDemonstrator([0.0, 1.0], [q0, q0], [0, 0])
    )
    kinematics_probe = station.kinematics
    context = world.diagram.CreateDefaultContext()
    plant_context = station.plant.GetMyContextFromRoot(context)
    source = station.obstacle_source
    source_context = source.GetMyContextFromRoot(context)
    port = source.GetOutputPort("obstacle_constraints")

    def time_source():
        samples, found = [], []
        for k in range(100 * max(repeats, 1)):
            station.plant.SetPositions(
                plant_context, station.arm, q0 + 0.02 * np.sin(k + np.arange(7))
            )
            start = time.perf_counter()
            constraints = port.Eval(source_context)
            samples.append(time.perf_counter() - start)
            found.append(len(constraints))
        return statistics.median(samples) * 1e6, found, constraints

    # Mid-carry the held cup's geometries are measured too.
    cup = next(i for i, o in enumerate(scenario.objects) if o.free)
    station.grasp.set_held(
        station.grasp.GetMyMutableContextFromRoot(context), cup
    )
    holding_us, _, _ = time_source()
    station.grasp.set_held(
        station.grasp.GetMyMutableContextFromRoot(context), -1
    )
    source_us, found, constraints = time_source()

    model = learn_task(
        synthetic_demonstrations(num_demos=4, num_samples=40, num_objects=5)
    )
    policy = IncrementalPolicy(
        model,
        7,
        position_lower_limits=kinematics_probe.position_lower_limits,
        position_upper_limits=kinematics_probe.position_upper_limits,
        velocity_limits=kinematics_probe.velocity_limits,
    )
    controller = RelationController(
        policy, kinematics_probe, update_rate=1000.0
    )
    c = controller.CreateDefaultContext()
    controller.GetInputPort("object_positions").FixValue(
        c, np.random.default_rng(0).uniform(-0.5, 0.5, 15)
    )
    controller.GetInputPort("held_objects").FixValue(c, np.zeros(5))
    controller.GetInputPort("obstacle_constraints").FixValue(
        c, AbstractValue.Make(constraints)
    )
    q_port = controller.GetInputPort("arm_positions")
    for k in range(200 * max(repeats, 1)):
        q_port.FixValue(c, q0 + 0.01 * np.sin(k + np.arange(7)))
        c.SetTime(1e-3 * k)
        controller.EvalUniquePeriodicDiscreteUpdate(c)
    update_us = float(np.median(controller.update_seconds(c)) * 1e6)

    # The floors under those figures: the compiled policy step alone, with
    # the same constraints, and SceneGraph's pose update and pair query.
    x_E, J = kinematics_probe.position_and_jacobian(q0)
    pushes, variances = constraints.distance_gaussians()
    distances = (
        kinematics_probe.distance_gradients(
            q0, constraints.bodies, constraints.points, constraints.normals
        ),
        pushes,
        variances,
    )
    objects = np.random.default_rng(0).uniform(-0.5, 0.5, (5, 3))
    step_us = _median_us(
        lambda: policy.step(
            0.5,
            q0,
            x_E,
            J,
            objects,
            dt=1e-3,
            attached=np.zeros(5, bool),
            covariance=False,
            distance_constraints=distances,
        ),
        200 * max(repeats, 1),
    )
    query_port = source.GetInputPort("geometry_query")
    inspector = query_port.Eval(source_context).inspector()
    balls = [
        g
        for g in inspector.GetAllGeometryIds(Role.kProximity)
        if inspector.GetName(g).endswith(
            tuple(f"{o.name}_collision" for o in obstacles)
        )
    ]
    pairs = [
        (g, ball)
        for body in station.plant.GetBodyIndices(station.arm)
        if not station.plant.IsAnchored(station.plant.get_body(body))
        for g in station.plant.GetCollisionGeometriesForBody(
            station.plant.get_body(body)
        )
        for ball in balls
    ]
    first, each = [], []
    for k in range(100 * max(repeats, 1)):
        station.plant.SetPositions(
            plant_context, station.arm, q0 + 0.02 * np.sin(k + np.arange(7))
        )
        query = query_port.Eval(source_context)
        start = time.perf_counter()
        query.ComputeSignedDistancePairClosestPoints(*pairs[0])
        first.append(time.perf_counter() - start)
        start = time.perf_counter()
        for pair in pairs:
            query.ComputeSignedDistancePairClosestPoints(*pair)
        each.append((time.perf_counter() - start) / len(pairs))
    pair_us = statistics.median(each) * 1e6
    return {
        "policy_step_obstacles_us": step_us,
        "scenegraph_pose_update_us": statistics.median(first) * 1e6 - pair_us,
        "scenegraph_pair_query_us": pair_us,
        "scenegraph_pairs_asked": float(len(pairs)),
        "obstacle_constraints_found": float(np.median(found)),
        "obstacle_source_us": source_us,
        "obstacle_source_holding_us": holding_us,
        "controller_update_obstacles_us": update_us,
        "controller_with_obstacles_us": source_us + update_us,
    }


def bench_global_planning(repeats):
    """Global planning on the U-shaped obstacle against the incremental
    reproduction of the same scenario, measured in turn, medians."""
    from drake_imitation.experiments.experiment import (
        global_plan,
        learn_from_scenario,
        run_reproduction,
    )
    from drake_imitation.experiments.recording import record_demonstrations
    from drake_imitation.station.loading import load_scenario
    from drake_imitation.station.models import MODELS_DIR

    scenario = load_scenario(
        MODELS_DIR.parent / "scenarios" / "u_obstacle.yaml"
    )
    model = learn_from_scenario(
        [d for d, _ in record_demonstrations(scenario)], scenario
    )
    incremental = copy.deepcopy(scenario)
    incremental.reproduction.mode = "incremental"
    plans, runs, rates = [], [], []
    for _ in range(max(1, repeats // 2)):
        _, plan = global_plan(scenario, model)
        plans.append(plan.planning_s)
        rates.append(plan.collision_checks / plan.planning_s)
        runs.append(run_reproduction(incremental, model)["wall_s"])
    planning, reproduction = statistics.median(plans), statistics.median(runs)
    return {
        "planning_s": planning,
        "incremental_reproduction_s": reproduction,
        "planning_over_incremental": planning / reproduction,
        "collision_checks_per_s": statistics.median(rates),
    }


def bench_tracker(repeats):
    """The marker tracker on a rendered 640x480 frame with 16 markers."""
    from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
    from pydrake.systems.framework import DiagramBuilder

    from drake_imitation.core.capture.compounds import MarkerCompound, transform
    from drake_imitation.core.capture.rig import MarkerSet
    from drake_imitation.systems.camera import (
        add_camera,
        add_markers_to_plant,
        look_at,
    )
    from drake_imitation.systems.marker_tracker import MarkerTracker

    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
    camera_position, centre = (
        np.array([1.3, -1.0, 1.5]),
        np.array([0.25, -0.05, 0.95]),
    )
    # A board facing the camera: 4 compounds of 2 x 2 markers (5 cm).
    X_WB = look_at(centre, camera_position)  # its z towards the camera
    compounds, bodies = {}, {}
    for k in range(4):
        corner = np.array([(k % 2 - 0.5) * 0.2, (k // 2 - 0.5) * 0.2, 0.0])
        X_SM = {
            4 * k + j: X_WB
            @ transform(
                p=corner + [(j % 2 - 0.5) * 0.08, (j // 2 - 0.5) * 0.08, 0.0]
            )
            for j in range(4)
        }
        compounds[f"c{k}"] = MarkerCompound(
            f"c{k}", X_SM, {i: 0.05 for i in X_SM}
        )
        bodies[f"c{k}"] = (None, "world")
    marker_set = MarkerSet("DICT_4X4_50", compounds, bodies)
    add_markers_to_plant(plant, marker_set)
    plant.Finalize()
    camera = add_camera(builder, scene_graph)
    tracker = MarkerTracker.from_camera(marker_set, camera)
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    image = camera.image_output.Eval(
        camera.imperfections.GetMyContextFromRoot(context)
    )
    tracking = tracker.tracking
    pixels = np.asarray(image.data)
    state = tracking.initial_state()
    tracking.process(state, pixels, 0.0)
    frames = 30 * repeats
    start = time.perf_counter()
    for k in range(1, frames + 1):
        tracking.process(state, pixels, k / 30.0)
    elapsed = time.perf_counter() - start
    return {
        "tracker_fps": frames / elapsed,
        "tracker_markers": float(len(state.markers)),
    }


def bench_capture(repeats):
    """One marker-captured demonstration of pick_and_place_markers.yaml."""
    from drake_imitation.experiments.recording import record_demonstrations
    from drake_imitation.station.loading import load_scenario
    from drake_imitation.station.models import MODELS_DIR

    scenario = load_scenario(
        MODELS_DIR.parent / "scenarios" / "pick_and_place_markers.yaml"
    )
    scenario.demonstration.num_demonstrations = 1
    captures = []
    ((demo, _),) = record_demonstrations(scenario, captures=captures)
    return {
        "capture_over_duration": captures[0]["wall_s"] / demo.duration,
        "capture_demo_duration_s": demo.duration,
    }


def bench_video_capture(repeats):
    """Decoding and tracking the shipped example video (the first
    30 x repeats frames)."""
    from drake_imitation.core.capture.camera_file import load_camera
    from drake_imitation.core.capture.rig_file import load_rig
    from drake_imitation.core.capture.tracking import CompoundTracker
    from drake_imitation.core.capture.video_capture import (
        ARM_CHAIN,
        track_frames,
        world_camera_pose,
    )
    from drake_imitation.core.capture.video_frames import VideoFrames
    from drake_imitation.station.models import MODELS_DIR

    folder = MODELS_DIR.parent / "scenarios" / "capture"
    video = VideoFrames(folder / "demo.mp4")
    camera = load_camera(folder / "camera.yaml")
    rig = load_rig(folder / "rig.yaml")
    K, D = camera.matrix, camera.distortion
    X_WC, _ = world_camera_pose(video, rig, K, D, max_frames=5)
    tracker = CompoundTracker(
        rig.marker_set,
        K,
        X_WC,
        video.rate,
        dist_coeffs=D,
        static_compounds=rig.static_objects,
        joints=ARM_CHAIN,
    )
    frames = min(30 * repeats, video.num_frames)
    start = time.perf_counter()
    track_frames(video, tracker, 0, frames)
    return {
        "video_capture_frames_per_s": frames / (time.perf_counter() - start)
    }


def _timed(function):
    start = time.perf_counter()
    function()
    return time.perf_counter() - start


def run_benchmarks(repeats=5, log=print):
    """Runs every benchmark; returns the figures (and prints them)."""
    from drake_imitation.core import kernels

    kernels.warmup()  # no figure times the compiler
    figures = {}
    for name, bench in (
        ("controller", bench_controller),
        ("obstacles", bench_obstacles),
        ("learning", bench_learning),
        ("closed loop", bench_closed_loop),
        ("trial", bench_trial),
        ("global planning", bench_global_planning),
        ("marker tracker", bench_tracker),
        ("marker capture", bench_capture),
        ("video capture", bench_video_capture),
        ("command line", bench_cli_help),
        ("arms", bench_arms),
    ):
        result = bench(repeats)
        figures.update(result)
        if log is not None:
            log(f"[{name}]")
            for key, value in result.items():
                target = verdict(key, value)
                log(
                    f"  {key}: {value:.4g}"
                    + (f"  ({target})" if target else "")
                )
    return figures
