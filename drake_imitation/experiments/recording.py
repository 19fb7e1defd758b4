"""Recording demonstrations: the simulated person does the task.

For each demonstration the objects (or the board) are placed at random
within the scenario's ranges, the person plans a hand motion (`human_motion`:
a pick-and-place or a zig-zag wipe), finds
joint angles for it (`inverse_kinematics`), and performs it.

`demonstration.person: kinematic` (the default) plays the planned joints
and the grasp rule without physics (`kinematic_person`). `dynamic`
performs it in the simulated world (position-controlled arm, SAP contact,
the grasp's weld), and so does marker capture, which films that world.
Either way the capture rate's samples are what is recorded.
"""

import time

import numpy as np
from pydrake.systems.analysis import Simulator

from drake_imitation.core.tasks.human_motion import (
    pick_and_place_motion,
    wiping_motion,
)
from drake_imitation.core.tasks.inverse_kinematics import solve_path
from drake_imitation.core.tasks.whiteboard import Board
from drake_imitation.errors import ImitationError, SimulationError
from drake_imitation.experiments import progress
from drake_imitation.experiments.kinematic_person import (
    perform_kinematically,
    replay_kinematic,
)
from drake_imitation.experiments.replay import situation_points
from drake_imitation.station.models import (
    initial_positions,
    make_arm_kinematics,
)
from drake_imitation.station.scenario import CORNERS
from drake_imitation.station.station import build_station
from drake_imitation.station.wiring import with_person
from drake_imitation.systems.person import SimulatedDemonstrator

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
                scenario,
                kinematics,
                motion,
                joints,
                placements,
                motion.time[-1] + _SETTLE,
            )
            if replay is not None:
                replay_kinematic(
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
