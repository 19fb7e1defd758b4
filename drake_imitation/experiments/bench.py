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
- `tracker_fps`: the whole marker tracker (`CompoundTracker.process`:
  detection, compound fits, Kalman filters, the arm's joint chain) in
  frames per second on a moving sequence: the `tracker_sequence_frames`
  640x480 frames of one demonstration of `pick_and_place_markers.yaml`,
  rendered once by its Drake camera and kept in memory. Target >= 60.
  `marker_detector_fps`: bare `cv2.aruco` detection (grey conversion and
  `ArucoDetector.detectMarkers` with the tracker's own
  `DetectorParameters`) on the same frames, interleaved pass by pass;
  `tracker_over_detector`, the tracker's rate over the detector's, target
  >= 0.8. `tracker_regions_frames_per_s` and
  `tracker_regions_over_detector`: the same with the tracker's regions of
  interest (`RegionPolicy()`: detection only where the Kalman filters
  predict the compounds).
- `video_capture_frames_per_s`: `drake-imitation capture`'s video path:
  frames per second decoded from scenarios/capture/demo.mp4 (OpenCV) and
  tracked (the person's 12 arm markers, the cup's 5, the pad's), the
  first 30 x repeats frames. No target.
- `capture_over_duration`: wall-clock time of that marker-captured
  demonstration (simulate the person, render 640x480 at 30 Hz, track,
  smooth, fit the arm model; and copy each frame and its true marker
  poses for the tracker figures) over its duration.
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

from drake_imitation.experiments import progress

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
    "tracker_over_detector": (">=", 0.8),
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
    model = learn_task(
        synthetic_demonstrations(
            num_demos=4, num_samples=40, num_objects=5, orientation=True
        )
    )
    rng = np.random.default_rng(0)
    q0 = np.array(scenario.imitator.initial_positions)
    objects = rng.uniform(-0.5, 0.5, 15)

    def controller_of(orientation):
        # Each its own kinematics: one shared would keep what the other
        # computed at the same q.
        kinematics = make_arm_kinematics(scenario.imitator, "imitator")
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
    kinematics = make_arm_kinematics(scenario.imitator, "imitator")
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


#: The marker-captured demonstration the tracker and capture figures use,
#: rendered once per process: (scenario, frames, captures) of
#: `record_demonstrations`.
_SEQUENCE = {}


def rendered_sequence():
    """One demonstration of `pick_and_place_markers.yaml`, simulated and
    filmed by its Drake camera: (scenario, frames, capture), `frames` the
    (time, RGBA pixels, true marker poses) of every camera frame and
    `capture` the `record_demonstrations` capture (accuracy, wall_s,
    truth, and `tracker`: the station's `CompoundTracker`). Kept in memory
    for the rest of the process."""
    if not _SEQUENCE:
        from drake_imitation.experiments.recording import record_demonstrations
        from drake_imitation.station.loading import load_scenario
        from drake_imitation.station.models import MODELS_DIR

        scenario = load_scenario(
            MODELS_DIR.parent / "scenarios" / "pick_and_place_markers.yaml"
        )
        scenario.demonstration.num_demonstrations = 1
        captures, frames = [], []
        record_demonstrations(scenario, captures=captures, frames=frames)
        _SEQUENCE.update(
            scenario=scenario, frames=frames[0], capture=captures[0]
        )
    return _SEQUENCE["scenario"], _SEQUENCE["frames"], _SEQUENCE["capture"]


def sequence_tracker(**settings):
    """The `CompoundTracker` of `rendered_sequence`'s station, with
    `settings` changed (`CompoundTracker.with_settings`)."""
    return rendered_sequence()[2]["tracker"].with_settings(**settings)


def track_sequence(tracking, frames):
    """Runs `tracking` (a `CompoundTracker`) over `frames` from a fresh
    state and measures it against the truth.

    Returns:
        dict: marker_position_rmse_m (every marker the tracker used, its
        compound's fit, against its true position), compound_position_rmse_m
        (the Kalman filters' positions against the true body origins, every
        frame after the compound's first sighting), compound_seen_fraction
        (frames in which each compound was measured), seconds (processing,
        wall clock), stats (the final `TrackerState.stats`).
    """
    state = tracking.initial_state()
    compounds = tracking.marker_set.compounds
    marker, body, seen = (
        [],
        {n: [] for n in compounds},
        dict.fromkeys(compounds, 0),
    )
    seconds = 0.0
    for t, pixels, truth in frames:
        start = time.perf_counter()
        tracking.process(state, pixels, t)
        seconds += time.perf_counter() - start
        for i, m in state.markers.items():
            if m.used and i in truth:
                marker.append(np.linalg.norm(m.X_WM[:3, 3] - truth[i][:3, 3]))
        for n, compound in compounds.items():
            f = state.filters[n]
            ids = [i for i in compound.ids if i in truth]
            if not f.initialized or not ids:
                continue
            X_WS = truth[ids[0]] @ np.linalg.inv(compound.X_SM[ids[0]])
            body[n].append(np.linalg.norm(f.position - X_WS[:3, 3]))
            seen[n] += bool(state.compounds.get(n, {}).get("seen"))

    def rmse(errors):
        return float(np.sqrt(np.mean(np.square(errors)))) if errors else np.nan

    return {
        "marker_position_rmse_m": rmse(marker),
        "compound_position_rmse_m": {n: rmse(e) for n, e in body.items()},
        "compound_seen_fraction": {
            n: seen[n] / max(1, len(frames)) for n in compounds
        },
        "seconds": seconds,
        "stats": dict(state.stats),
    }


def bench_tracker(repeats):
    """The marker tracker against bare OpenCV detection on a moving
    sequence (`rendered_sequence`), interleaved pass by pass."""
    import cv2

    from drake_imitation.core.capture.dictionaries import get_dictionary
    from drake_imitation.core.capture.regions import RegionPolicy

    _, frames, _ = rendered_sequence()
    whole = sequence_tracker()
    regions = sequence_tracker(regions=RegionPolicy())
    detector = whole.detector
    bare = cv2.aruco.ArucoDetector(
        get_dictionary(whole.marker_set.dictionary),
        detector.parameters,
    )

    def detect_all():
        start = time.perf_counter()
        for _, pixels, _ in frames:
            bare.detectMarkers(cv2.cvtColor(pixels, cv2.COLOR_RGBA2GRAY))
        return time.perf_counter() - start

    tracked, with_regions, detected = [], [], []
    for _ in range(max(1, repeats // 2)):  # interleaved, side by side
        tracked.append(track_sequence(whole, frames)["seconds"])
        detected.append(detect_all())
        with_regions.append(track_sequence(regions, frames)["seconds"])
    n = len(frames)
    tracker_s = statistics.median(tracked)
    detector_s = statistics.median(detected)
    regions_s = statistics.median(with_regions)
    return {
        "tracker_fps": n / tracker_s,
        "marker_detector_fps": n / detector_s,
        "tracker_over_detector": detector_s / tracker_s,
        "tracker_regions_frames_per_s": n / regions_s,
        "tracker_regions_over_detector": detector_s / regions_s,
        "tracker_sequence_frames": float(n),
    }


def bench_capture(repeats):
    """One marker-captured demonstration of pick_and_place_markers.yaml
    (`rendered_sequence`)."""
    _, _, capture = rendered_sequence()
    duration = capture["truth"].duration
    return {
        "capture_over_duration": capture["wall_s"] / duration,
        "capture_demo_duration_s": duration,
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
    """Runs every benchmark; returns the figures (and prints them with
    `log`). Each benchmark is a `progress` stage."""
    from drake_imitation.experiments.experiment import warmup

    warmup(capture=True)  # no figure times the compiler
    figures = {}
    benches = (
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
    )
    for k, (name, bench) in enumerate(benches, 1):
        with progress.stage(f"bench {name} ({k} of {len(benches)})"):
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
