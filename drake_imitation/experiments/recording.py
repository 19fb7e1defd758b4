"""Recording demonstrations: the simulated person does the task.

For each demonstration the objects (or the board) are placed at random
within the scenario's ranges, the person plans a hand motion (`human_motion`:
a pick-and-place or a zig-zag wipe), finds
joint angles for it (`inverse_kinematics`), and performs it.

`demonstration.person: kinematic` (the default) plays the planned joints
and the grasp rule without physics (`core.tasks.carrying`): the arm is
exactly where the plan puts it and the carried object moves with the hand.
`dynamic` performs it in the simulated world (position-controlled arm,
SAP contact, the grasp's weld), and so does marker capture, which films
that world. Either way the capture rate's samples are what is recorded.
"""

import time

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.analysis import Simulator

from drake_imitation.core.demonstration import Demonstration
from drake_imitation.core.rotations import matrix_to_quaternion
from drake_imitation.core.tasks.carrying import DRAW_SPEED, carry
from drake_imitation.core.tasks.human_motion import (
    pick_and_place_motion,
    wiping_motion,
)
from drake_imitation.core.tasks.inverse_kinematics import solve_path
from drake_imitation.core.tasks.whiteboard import Board
from drake_imitation.errors import ImitationError, SimulationError
from drake_imitation.experiments import progress
from drake_imitation.experiments.replay import (
    FRAMES_PER_SECOND,
    situation_points,
)
from drake_imitation.station.models import (
    initial_positions,
    make_arm_kinematics,
)
from drake_imitation.station.scenario import CORNERS
from drake_imitation.station.station import build_station
from drake_imitation.station.wiring import with_person
from drake_imitation.systems.grasp import GraspLatch
from drake_imitation.systems.person import (
    SimulatedDemonstrator,
    person_trajectories,
)

# Extra time recorded after the motion ends, seconds.
_SETTLE = 0.4


def sample_placements(rng, placements):
    """One position per object, uniform in its box."""
    return {
        name: rng.uniform(box.low, box.high)
        for name, box in sorted(placements.items())
    }


def advance(station, simulator, t, what, *, shown=None):
    """`station.advance(simulator, t)` (`simulator.AdvanceTo(t)` with the
    grasp welds kept in line with the latch), a solver failure made a
    SimulationError naming `what`. Every simulation of a station goes
    through it, and reports the phase `shown` (`what` by default) with its
    simulated time (`progress`)."""
    on_time = progress.simulated_time(shown or what, t)
    try:
        station.advance(simulator, t, on_time)
    except RuntimeError as e:
        first = str(e).strip().splitlines()[0] if str(e).strip() else ""
        raise SimulationError(
            f"{what}: the simulation failed at t = "
            f"{simulator.get_context().get_time():.3f} s: {first}"
        ) from None


def _keep_frames(simulator, station, kept):
    """Appends (t, RGBA pixels, true marker poses) to `kept` once per
    camera period, from a monitor (called after every simulator step)."""
    from pydrake.systems.framework import EventStatus

    from drake_imitation.systems.camera import true_marker_poses

    camera = station.marker_capture.camera
    mounts = station.marker_capture.recorder.mounts
    period = 1.0 / camera.config.rate
    imperfections = camera.imperfections
    plant = station.plant

    def monitor(context):
        t = context.get_time()
        if t + 1e-9 >= len(kept) * period:
            image = camera.image_output.Eval(
                imperfections.GetMyContextFromRoot(context)
            )
            poses = plant.get_body_poses_output_port().Eval(
                plant.GetMyContextFromRoot(context)
            )
            kept.append(
                (
                    t,
                    np.array(image.data, copy=True),
                    true_marker_poses(poses, mounts),
                )
            )
        return EventStatus.Succeeded()

    simulator.set_monitor(monitor)


def sample_board(rng, span):
    """A board of the demonstrations (`scenario.BoardRange`), uniform."""
    return Board(
        tuple(rng.uniform(span.center.low, span.center.high)),
        float(rng.uniform(*span.width)),
        float(rng.uniform(*span.height)),
    )


def corner_placements(board):
    """The corner markers' positions, as object placements."""
    return dict(zip(CORNERS, board.corners(), strict=True))


def _plan_pick_and_place(rng, scenario, home, rest):
    config = scenario.demonstration
    placements = sample_placements(rng, config.placements)
    noise = rng.normal(0.0, config.placement_noise, size=(2, 3))
    noise[:, 2] = 0.0
    goal = placements[config.goal] + [0.0, 0.0, config.place_height]
    motion = pick_and_place_motion(
        rng,
        home=home,
        grasp=placements[config.carried] + noise[0],
        place=goal + noise[1],
        duration=rng.uniform(*config.duration),
        speed_variation=config.speed_variation,
        path_deviation=config.path_deviation,
        lift_height=config.lift_height,
        approach_height=config.approach_height,
        rest_orientation=rest,
        origin=scenario.demonstrator.base_position,
    )
    return placements, motion, None


def _plan_wiping(rng, scenario, home, rest):
    config, task = scenario.demonstration, scenario.whiteboard
    board = sample_board(rng, task.demonstrated)
    motion = wiping_motion(
        rng,
        home=home,
        board=board,
        strokes=task.strokes,
        duration=rng.uniform(*config.duration),
        sponge_radius=task.sponge_radius,
        approach_distance=task.approach_distance,
        speed_variation=config.speed_variation,
        path_deviation=config.path_deviation,
        rest_orientation=rest,
    )
    return corner_placements(board), motion, board


_PLANNERS = {"pick_and_place": _plan_pick_and_place, "whiteboard": _plan_wiping}


def record_demonstrations(scenario, *, captures=None, replay=None, frames=None):
    """Runs the scenario's demonstrations.

    With `demonstration.capture: markers` each demonstration's world is
    filmed (markers, camera, tracker) and its `Demonstration` is what the
    tracker estimated; the ground truth is logged beside it.

    Args:
        scenario: A `Scenario`.
        captures: A list to append, per demonstration, a dict with
            `accuracy` (`MarkerRecorder.accuracy`), `truth` (the
            ground-truth `Demonstration`), `wall_s`, `tracker` (the
            station's `CompoundTracker`); only with marker
            capture. None: not collected.
        replay: A `replay.DemonstrationReplay` to record every
            demonstration's world into, or None.
        frames: A list to append, per demonstration, the camera's images
            as it filmed them: a list of (time s, (H, W, 4) uint8 RGBA
            array, mapping marker id -> its true (4, 4) X_WM), one per
            camera period (taken after the simulator step that ends at
            the frame's time: the image the tracker gets); only with
            marker capture. None: not kept (they are large: 1.2 MB a
            frame at 640x480).

    Returns:
        list of (`Demonstration`, placements dict) pairs.
    """
    config = scenario.demonstration
    arm = scenario.demonstrator
    rng = np.random.default_rng(config.seed)
    kinematics = make_arm_kinematics(arm, "demonstrator")
    q_home = initial_positions(arm, kinematics.num_positions, "demonstrator")
    home = kinematics.position(q_home)
    rest = kinematics.rotation(q_home)
    plan = _PLANNERS[scenario.task]
    markers = config.capture == "markers"
    out = []
    for _ in range(config.num_demonstrations):
        shown = (
            f"recording demonstration {len(out) + 1} of "
            f"{config.num_demonstrations}"
        )
        progress.phase(shown)  # planning the person's motion first
        placements, motion, board = plan(rng, scenario, home, rest)
        joints = solve_path(
            kinematics,
            motion.hand,
            q_home,
            posture=q_home,
            orientations=motion.orientation,
            free_roll=motion.free_roll,
        )
        if not markers and config.person == "kinematic":
            demo, poses = perform_kinematically(
                scenario, kinematics, motion, joints, placements
            )
            if replay is not None:
                _replay_kinematic(
                    replay, scenario, placements, board, demo, poses
                )
            out.append((demo, placements))
            continue
        station = build_station(
            scenario,
            arm,
            placements,
            field="demonstrator",
            record_rate=config.sample_rate,
            board=board,
            capture=scenario.capture if markers else None,
            capture_seed_offset=len(out),
            meshcat=None if replay is None else replay.meshcat,
            meshcat_prefix="visualizer"
            if replay is None
            else replay.prefix(len(out)),
        )
        world = with_person(
            station, SimulatedDemonstrator(motion.time, joints, motion.gripper)
        )
        simulator = Simulator(world.diagram)
        if replay is not None:
            replay.begin()
        if markers and frames is not None:
            frames.append([])
            _keep_frames(simulator, station, frames[-1])
        simulator.Initialize()
        start = time.perf_counter()
        duration = motion.time[-1] + _SETTLE
        advance(
            station,
            simulator,
            duration,
            f"demonstration {len(out)}",
            shown=shown,
        )
        context = simulator.get_context()
        if replay is not None:
            replay.end(
                duration,
                station.recorder.demonstration(context),
                situation_points(arm, placements),
                station,
            )
        if not markers:
            out.append((station.recorder.demonstration(context), placements))
            continue
        recorder = station.marker_capture.recorder
        try:
            demo = recorder.demonstration(context)
        except ImitationError as e:
            raise SimulationError(
                f"demonstration {len(out)}: marker capture: {e}"
            ) from None
        if captures is not None:
            captures.append(
                {
                    "accuracy": recorder.accuracy(context),
                    "truth": station.recorder.demonstration(context),
                    "wall_s": time.perf_counter() - start,
                    "tracker": station.marker_capture.tracker.tracking,
                }
            )
        out.append((demo, placements))
    return out


def perform_kinematically(scenario, kinematics, motion, joints, placements):
    """A demonstration performed without physics: the planned joints, the
    hand where they put it, and the objects moved by the grasp rule
    (`carrying.carry`, stepped at the grasp latch's period), sampled at the
    capture rate from time 0 to the motion's end plus the settling time,
    as the simulated world's recorder samples it.

    Args:
        scenario: The `Scenario`.
        kinematics: The demonstrator's `PlantKinematics`.
        motion: The planned `human_motion` (time, hand command).
        joints: (N, m) joint positions at `motion.time`.
        placements: mapping object name -> (3,) starting position.

    Returns:
        (`Demonstration`, poses): poses are (time (K,), joints (K, m),
        object positions (K, n, 3), object rotations (K, n, 3, 3)) at
        every grasp step, in `scenario.objects` order.
    """
    q_of, grip_of = person_trajectories(motion.time, joints, motion.gripper)
    step = GraspLatch.DEFAULT_UPDATE_PERIOD
    end = motion.time[-1] + _SETTLE
    fine = np.arange(int(np.floor(end / step + 1e-9)) + 1) * step
    q = q_of.vector_values(fine).T
    tool = [kinematics.pose(qk) for qk in q]
    names = [obj.name for obj in scenario.objects]
    positions, rotations, _ = carry(
        np.array([p for p, _ in tool]),
        np.array([R for _, R in tool]),
        grip_of.vector_values(fine)[0] >= 0.5,
        np.array([placements[n] for n in names]),
        np.array([obj.free for obj in scenario.objects]),
        reach=scenario.grasp.reach,
        draw_speed=DRAW_SPEED,
        step=step,
    )
    rate = scenario.demonstration.sample_rate
    times = np.arange(int(np.floor(end * rate + 1e-9)) + 1) * (1.0 / rate)
    k = np.round(times / step).astype(int)  # the grasp steps sampled
    demo = Demonstration(
        time=times,
        end_effector=np.array([tool[i][0] for i in k]),
        objects={n: positions[k, i] for i, n in enumerate(names)},
        joints=q[k],
        gripper=np.clip(grip_of.vector_values(times)[0], 0.0, 1.0),
        orientation=matrix_to_quaternion(np.array([tool[i][1] for i in k])),
        object_orientations={
            n: matrix_to_quaternion(rotations[k, i])
            for i, n in enumerate(names)
        },
    )
    return demo, (fine, q, positions, rotations)


def _replay_kinematic(replay, scenario, placements, board, demo, poses):
    """Records a kinematic demonstration into `replay`: its world (the
    demonstrator's station, not simulated) posed at each replay frame
    (`poses` as `perform_kinematically` returns them)."""
    fine, q, positions, rotations = poses
    station = build_station(
        scenario,
        scenario.demonstrator,
        placements,
        field="demonstrator",
        record_rate=scenario.demonstration.sample_rate,
        board=board,
        meshcat=replay.meshcat,
        meshcat_prefix=replay.prefix(len(replay.windows)),
    )
    plant = station.plant
    context = station.diagram.CreateDefaultContext()
    plant_context = plant.GetMyMutableContextFromRoot(context)
    visualizer_context = station.visualizer.GetMyContextFromRoot(context)
    free = [
        (i, body)
        for i, (obj, body) in enumerate(
            zip(scenario.objects, station.object_bodies, strict=True)
        )
        if obj.free
    ]
    replay.begin()
    stride = max(1, round(1.0 / (FRAMES_PER_SECOND * (fine[1] - fine[0]))))
    for k in range(0, len(fine), stride):
        context.SetTime(fine[k])
        plant.SetPositions(plant_context, station.arm, q[k])
        for i, body in free:
            plant.SetFreeBodyPose(
                plant_context,
                body,
                RigidTransform(
                    RotationMatrix(rotations[k, i]), positions[k, i]
                ),
            )
        station.visualizer.ForcedPublish(visualizer_context)
    replay.end(
        fine[-1],
        demo,
        situation_points(scenario.demonstrator, placements),
        station,
    )
