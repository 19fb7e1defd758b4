"""One run of the whole pipeline: demonstrate -> learn -> reproduce ->
measure, with every output written atomically into one folder."""

import copy
import logging
import os
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from pydrake.geometry import Meshcat
from pydrake.systems.analysis import Simulator

from drake_imitation.core import kernels
from drake_imitation.core.alignment import align
from drake_imitation.core.io import strict_json
from drake_imitation.core.io.atomic_files import (
    output_folder,
    write_text_atomic,
)
from drake_imitation.core.learning import learn_task
from drake_imitation.core.reproduction import IncrementalPolicy
from drake_imitation.errors import ImitationError, PlanningError
from drake_imitation.experiments import progress
from drake_imitation.experiments.failure import failure_reason
from drake_imitation.experiments.figure_process import INLINE, run_figures
from drake_imitation.experiments.metrics import (
    marker_capture_metrics,
    measure,
    path_distance_to_demos,
    success_criteria,
)
from drake_imitation.experiments.model_summary import describe
from drake_imitation.experiments.pages import write_run_page
from drake_imitation.experiments.provenance import provenance
from drake_imitation.experiments.recording import (
    advance,
    corner_placements,
    record_demonstrations,
)
from drake_imitation.experiments.replay import (
    DemonstrationReplay,
    draw_mean_path,
    frame_camera,
    run_points,
    situation_points,
    write_replay,
)
from drake_imitation.experiments.shared_work import SharedWork
from drake_imitation.station.models import make_arm_kinematics, scenario_inputs
from drake_imitation.station.scenario import CORNERS, Scenario
from drake_imitation.station.station import build_station
from drake_imitation.station.validation import reproduced_board
from drake_imitation.station.wiring import (
    with_plan_follower,
    with_relation_controller,
)
from drake_imitation.systems.plan_follower import PlanFollower
from drake_imitation.systems.relation_controller import RelationController

# Rate of the reproduction log used for the metrics and plots, Hz.
LOG_RATE = 50.0


def scenario_name(scenario):
    """The scenario's name in figure titles: its file's stem
    (`u_obstacle` for scenarios/u_obstacle.yaml), or "scenario" for one
    read from text."""
    path = scenario.source_path
    if not path or path.startswith("<"):
        return "scenario"
    return Path(path).stem


def learn_from_scenario(demos, scenario):
    """`learn_task` with the scenario's learning settings."""
    config = scenario.learning
    return learn_task(
        demos,
        bandwidth=config.bandwidth,
        align=config.align,
        relation_variance_floor=config.relation_variance_floor,
        joint_variance_floor=config.joint_variance_floor,
        orientation=config.orientation,
        orientation_variance_floor=config.orientation_variance_floor,
        estimator=config.estimator,
    )


def reproduction_placements(scenario):
    """(board or None, object placements) of the new situation: the
    scenario's placements, or the reproduced board's corners."""
    if scenario.task == "whiteboard":
        board = reproduced_board(scenario)
        return board, corner_placements(board)
    return None, scenario.reproduction.placements


def make_policy(scenario, model, kinematics):
    """The `IncrementalPolicy` of a learned task on the scenario's imitator."""
    config = scenario.reproduction
    return IncrementalPolicy(
        model,
        kinematics.num_positions,
        damping=config.damping,
        joint_constraints=config.joint_constraints,
        rest_variance=config.rest_variance,
        position_lower_limits=kinematics.position_lower_limits,
        position_upper_limits=kinematics.position_upper_limits,
        velocity_limits=kinematics.velocity_limits,
        orientation=config.orientation_constraints,
        max_speed=config.max_speed,
        max_turn_rate=config.max_turn_rate,
    )


def reproduction_station(scenario, meshcat=None):
    """The imitator's station in the new situation (placements or board,
    obstacles), as the reproduction runs it; no controller wired. Its
    grasp latch decides at the controller's rate: the gripper command
    changes at no other time."""
    config = scenario.reproduction
    board, placements = reproduction_placements(scenario)
    return build_station(
        scenario,
        scenario.imitator,
        placements,
        field="imitator",
        record_rate=LOG_RATE,
        meshcat=meshcat,
        obstacles=config.obstacles,
        obstacle_constraints=config.obstacle_constraints,
        board=board,
        grasp_period=1.0 / config.controller_rate,
    )


def run_reproduction(
    scenario,
    model,
    *,
    meshcat=None,
    duration=None,
    live=False,
    plan=None,
    shown="reproducing",
):
    """Reproduces the learned task in the scenario's new situation.

    Args:
        scenario: A `Scenario`.
        model: The learned `TaskModel`.
        meshcat: Meshcat to record the run in, or None.
        duration: Simulated seconds; model duration + extra_time by default.
        live: Show the run in `meshcat` as it happens, in real time (else
            only the recording is published, at the end).
        plan: None for the incremental `RelationController`; else
            (times, q, gripper) of a global plan for a `PlanFollower`.
        shown: The phase the run reports (`progress`).

    Returns:
        dict with `station`, `context` (final), `log` (a `Demonstration` of
        the reproduction at LOG_RATE), `controller` (None for a plan),
        `wall_s`, `sim_s`.
    """
    warmup()  # compile (or load) before anything is timed
    config = scenario.reproduction
    check_model_fits(scenario, model)
    progress.phase(shown)
    station = reproduction_station(scenario, meshcat=meshcat)
    if meshcat is not None:
        frame_camera(meshcat, _reproduction_points(scenario), scenario.task)
    controller = None
    if plan is not None:
        world = with_plan_follower(station, PlanFollower(*plan))
    else:
        policy = make_policy(scenario, model, station.kinematics)
        controller = RelationController(
            policy, station.kinematics, update_rate=config.controller_rate
        )
        world = with_relation_controller(station, controller)
    simulator = Simulator(world.diagram)
    context = simulator.get_mutable_context()
    if station.visualizer is not None:
        station.visualizer.StartRecording(set_transforms_while_recording=live)
    if live:
        simulator.set_target_realtime_rate(1.0)
    simulator.Initialize()
    sim_s = (
        model.duration + config.extra_time if duration is None else (duration)
    )
    start = time.perf_counter()
    advance(station, simulator, sim_s, "reproduction", shown=shown)
    wall_s = time.perf_counter() - start
    if station.visualizer is not None:
        station.visualizer.StopRecording()
        station.visualizer.PublishRecording()
    return {
        "station": station,
        "context": context,
        "log": station.recorder.demonstration(context),
        "controller": controller,
        "model": model,
        "wall_s": wall_s,
        "sim_s": sim_s,
    }


def _reproduction_points(scenario, run=None):
    """The work area of the reproduction (`replay.situation_points`), and
    of its `run` (`run_reproduction`'s result) where given."""
    points = situation_points(
        scenario.imitator,
        reproduction_placements(scenario)[1],
        scenario.reproduction.obstacles,
    )
    if run is None:
        return points
    return np.vstack([points, run_points(run["log"], run["station"])])


def check_model_fits(
    scenario, model, model_name="the task model", scenario_name="the scenario"
):
    """Raises ImitationError unless the model's relations are to the
    scenario's objects, in the same order (naming both as given)."""
    objects = [o.name for o in scenario.objects]
    if list(model.relation_names) != objects:
        raise ImitationError(
            f"{model_name} relates the end effector to "
            f"{list(model.relation_names)}, {scenario_name} has objects "
            f"{objects}; a model fits a scenario with the same objects, in "
            f"the same order"
        )


def global_plan(
    scenario, model, *, obstacles=None, shown="planning the reproduction"
):
    """Plans the scenario's reproduction globally (Sec. V-C).

    Returns:
        (plan as (times, q, gripper) for `run_reproduction`, the
        `GlobalPlan`).
    """
    from drake_imitation.experiments.planning import plan_scenario

    kinematics = make_arm_kinematics(scenario.imitator, "imitator")
    policy = make_policy(scenario, model, kinematics)
    plan, gaussians = plan_scenario(
        scenario,
        policy,
        kinematics,
        reproduction_placements(scenario)[1],
        obstacles=obstacles,
        shown=shown,
    )
    return (plan.time, plan.q, gaussians.gripper), plan


def _plan_metrics(plan):
    return {
        "planning_s": plan.planning_s,
        "plan_cost": plan.cost,
        "plan_eq20_cost": plan.eq20_cost,
        "plan_refined": plan.refined,
        "plan_expanded_nodes": plan.expanded,
        "plan_time_steps": len(plan.time) - 1,
        "collision_checks": plan.collision_checks,
        "collision_checks_per_s": plan.collision_checks / plan.planning_s,
    }


def _compare_with_incremental(scenario, model, run, free_log, work, figures):
    """Global mode: the incremental method in the same situation (Fig. 10)
    and the obstacle-free global plan against the incremental motion (its
    figure drawn by `figures`)."""
    from drake_imitation.experiments import plots

    incremental = copy.deepcopy(scenario)
    incremental.reproduction.mode = "incremental"
    inc_run = run_reproduction(
        incremental, model, shown="reproducing incrementally, to compare"
    )
    inc = measure(incremental, inc_run)
    inc_run["log"].save(work / "reproduction_incremental.npz")
    out = {
        f"incremental_{k}": v
        for k, v in inc.items()
        if k
        in (
            "success",
            "placement_error_m",
            "min_clearance_m",
            "grasps",
            "drops",
        )
    }
    out["controller_update_us"] = float(
        np.median(inc_run["controller"].update_seconds(inc_run["context"]))
        * 1e6
    )
    out["incremental_wall_s"] = inc_run["wall_s"]
    figures.draw(
        plots.plot_end_effector_traces,
        {"global": run["log"], "incremental": inc_run["log"]},
        work / "global_vs_incremental.png",
        name=scenario_name(scenario),
    )
    if free_log is not None:
        (times, q, _), _ = global_plan(
            scenario,
            model,
            obstacles=[],
            shown="planning without obstacles, to compare",
        )
        q_inc = np.column_stack(
            [
                np.interp(times, free_log.time, free_log.joints[:, j])
                for j in range(q.shape[1])
            ]
        )
        out["global_vs_incremental_free_joint_distance_rad"] = float(
            np.mean(np.linalg.norm(q - q_inc, axis=1))
        )
    return out


def _reproduce_and_measure(
    scenario,
    model,
    work,
    meshcat,
    demos=None,
    truths=None,
    shared=None,
    figures=INLINE,
):
    """Runs the reproduction, writes replay and plots, returns metrics.

    With `truths` (the ground truth of marker-captured `demos`), the replay
    also shows every demonstration's captured hand path beside the true one.
    With `shared` (a `SharedWork`; only for a model learned from the
    scenario's own demonstrations), an incremental reproduction is kept
    for, and the obstacle-free one taken from, the other runs. The plots
    are drawn by `figures` (a `figure_process.Figures`), the learned
    relations' first, while the reproduction runs.
    """
    from drake_imitation.experiments import plots

    name = scenario_name(scenario)
    figures.draw(plots.plot_relations, model, work / "relations.png", name=name)
    live = meshcat is not None
    meshcat = meshcat or _replay_meshcat()
    plan = None
    metrics = {}
    about = {
        "model_duration_s": model.duration,
        "scenario": scenario.source_path,
        "reproduction_mode": scenario.reproduction.mode,
    }
    if scenario.reproduction.mode == "global":
        try:
            plan, found = global_plan(scenario, model)
        except PlanningError as e:
            progress.phase("writing the outputs")
            # The task failed before any motion: the metrics say why.
            return {
                "success": False,
                "planning_failure": str(e),
                "failure_reason": f"no plan: {e}",
                **about,
            }
        metrics.update(_plan_metrics(found))
    run = run_reproduction(
        scenario, model, meshcat=meshcat, live=live, plan=plan
    )
    if shared is not None and plan is None:
        shared.keep_reproduction(scenario, run["log"])
    metrics = {**measure(scenario, run), **metrics}
    reason, details = failure_reason(scenario, run, metrics, model)
    if reason is not None:
        metrics["failure_reason"] = reason
        metrics["failure_details"] = details
    free_log = None
    if scenario.reproduction.obstacles:
        # Fig. 7: the same model reproduced in the obstacle-free world.
        free = copy.deepcopy(scenario)
        free.reproduction.obstacles = []
        free.reproduction.mode = "incremental"
        free_log = shared.reproduction(free) if shared is not None else None
        if free_log is None:
            free_log = run_reproduction(
                free, model, shown="reproducing without obstacles (Fig. 7)"
            )["log"]
        free_log.save(work / "reproduction_without_obstacles.npz")
        figures.draw(
            plots.plot_relation_with_obstacle,
            model,
            _shown_relation(scenario),
            {"with obstacle": run["log"], "without obstacle": free_log},
            work / "obstacle_relation.png",
            scenario=name,
        )
    if plan is not None:
        metrics.update(
            _compare_with_incremental(
                scenario, model, run, free_log, work, figures
            )
        )
    else:
        updates = np.asarray(run["controller"].update_seconds(run["context"]))
        metrics["controller_update_us"] = float(np.median(updates) * 1e6)
    metrics.update(realtime_factor=run["sim_s"] / run["wall_s"], **about)
    progress.phase("writing the outputs")
    if demos:
        distances = path_distance_to_demos(run["log"], align(demos))
        metrics["path_distance_to_demos_m"] = distances
        metrics["min_path_distance_to_demos_m"] = min(distances)
        figures.draw(
            plots.plot_reproduction,
            demos,
            run["log"],
            work / "paths.png",
            name=name,
            obstacles=scenario.reproduction.obstacles,
        )
    if truths:
        draw_capture(meshcat, demos, truths)
    draw_mean_path(meshcat, model, run["log"])
    frame_camera(meshcat, _reproduction_points(scenario, run), scenario.task)
    write_replay(meshcat, work / "replay.html")
    if "coverage" in run:
        figures.draw(
            plots.plot_board,
            *run["coverage"],
            run["log"].end_effector,
            work / "board.png",
            name=name,
        )
    run["log"].save(work / "reproduction.npz")
    return metrics


_REPLAY_MESHCAT = []


def _replay_meshcat():
    """The process's one private Meshcat for replays, emptied.

    Each Meshcat holds a server port until the process ends (Drake picks
    from about 100), so a process running many simulations (a sweep
    worker) reuses one instead of opening a port per run.
    """
    if not _REPLAY_MESHCAT:
        # Nobody connects to it: Drake's "listening at" line would only
        # mislead (the README's URL is --meshcat's live one).
        log = logging.getLogger("drake")
        level = log.level
        log.setLevel(logging.WARNING)
        try:
            _REPLAY_MESHCAT.append(Meshcat())
        finally:
            log.setLevel(level)
    meshcat = _REPLAY_MESHCAT[0]
    meshcat.Delete()
    meshcat.DeleteAddedControls()
    meshcat.DeleteRecording()
    return meshcat


def _shown_relation(scenario):
    """The relation Fig. 7 shows: the goal, or the first board corner."""
    if scenario.task == "whiteboard":
        return CORNERS[0]
    return scenario.demonstration.goal


def _write_metrics(work, metrics):
    """Writes metrics.json (strict JSON: a non-finite value is null, and
    `non_finite` names it); returns the metrics as written."""
    metrics = strict_json.with_non_finite_noted(metrics)
    write_text_atomic(
        work / "metrics.json", strict_json.dumps(metrics, indent=2) + "\n"
    )
    return metrics


def _write_outputs(work, metrics, scenario, model, about, page):
    """`_write_metrics` with `success_criteria` and `provenance` (`about`)
    added, then with `page` the run's index.html; returns the metrics as
    written."""
    metrics["success_criteria"] = success_criteria(scenario, metrics)
    metrics["provenance"] = about
    metrics = _write_metrics(work, metrics)
    if page:
        write_run_page(work, metrics, describe(model))
    return metrics


def simulate(
    scenario: Scenario,
    out_dir: str | os.PathLike,
    *,
    meshcat: Meshcat | None = None,
    overwrite: bool = False,
    inputs: Sequence[str | os.PathLike] = (),
    page: bool = True,
    shared: SharedWork | None = None,
) -> dict:
    """Runs demonstrate -> learn -> reproduce -> measure.

    Writes into `out_dir`: `demos/demo_NNN.npz`, `task_model.npz`,
    `reproduction.npz` (the reproduced motion), `metrics.json`,
    `replay.html` (a self-contained Meshcat recording of the
    reproduction), `replay_demos.html` (every demonstration, one after
    another), PNG plots and `index.html` (the run's page,
    `pages.run_page`). Everything is written into a temporary folder
    first and moved into place at the end, so a failed run leaves
    nothing behind.

    Args:
        scenario: A `Scenario`.
        out_dir: Output folder; it must not exist or be empty unless
            `overwrite`.
        meshcat: A live Meshcat to show the run in; a private one (for the
            replay only) by default.
        overwrite: Replace an existing non-empty `out_dir` that an earlier
            run wrote.
        inputs: Files the run reads besides the scenario's own
            (`scenario_inputs`); `out_dir` must hold none of them.
        page: Write `index.html`.
        shared: Work shared with the other runs of this process
            (`shared_work.SharedWork`): demonstrations recorded for a
            scenario that demonstrates alike, and an earlier run's
            reproduction where this one repeats it, are taken from it
            (the outputs are the same), and this run's are kept in it.
            None: everything computed here.

    Returns:
        The metrics dict.
    """
    inputs = [*scenario_inputs(scenario), *inputs]
    about = provenance(scenario)  # the scenario file as it is loaded
    with (
        output_folder(out_dir, overwrite, inputs) as work,
        run_figures() as figures,
    ):
        # Compile (or load) before anything is timed; once the output
        # folder is accepted, so a refused one is its error line alone.
        mode = scenario.demonstration.capture
        warmup(capture=mode in ("markers", "video"))
        captures = [] if mode == "markers" else (None)
        capture_metrics = None
        if mode == "video":
            demos, capture_metrics = video_demonstrations(scenario, work)
        else:
            recorded = None
            if shared is not None and captures is None:
                recorded = shared.demonstrations(scenario)
            if recorded is not None:
                demos, replay_page = recorded
                (work / "replay_demos.html").write_bytes(replay_page)
            else:
                replay = DemonstrationReplay(_replay_meshcat(), scenario.task)
                demos = [
                    d
                    for d, _ in record_demonstrations(
                        scenario, captures=captures, replay=replay
                    )
                ]
                replay.write(work / "replay_demos.html")
                if shared is not None and captures is None:
                    shared.keep_demonstrations(
                        scenario,
                        demos,
                        (work / "replay_demos.html").read_bytes(),
                    )
        for i, demo in enumerate(demos):
            demo.save(work / "demos" / f"demo_{i:03d}.npz")
        if captures is not None:
            capture_metrics = marker_capture_metrics(
                captures,
                demos,
                work,
                name=scenario_name(scenario),
                figures=figures,
            )
        progress.phase(f"learning the task from {_count(demos)}")
        start = time.perf_counter()
        model = learn_from_scenario(demos, scenario)
        learning_s = time.perf_counter() - start
        model.save(work / "task_model.npz")
        metrics = _reproduce_and_measure(
            scenario,
            model,
            work,
            meshcat,
            demos,
            truths=[c["truth"] for c in captures] if captures else None,
            shared=shared,
            figures=figures,
        )
        metrics.update(
            {"num_demonstrations": len(demos), "learning_s": learning_s}
        )
        if capture_metrics is not None:
            metrics.update(capture_metrics)
        figures.wait()  # the page shows them
        metrics = _write_outputs(work, metrics, scenario, model, about, page)
    progress.clear()
    return metrics


def _count(demos):
    return f"{len(demos)} demonstration" + ("s" if len(demos) != 1 else "")


def warmup(capture=False):
    """`kernels.warmup()`, and `kernels.warmup_capture()` if `capture`,
    reported when it takes over a second: numba compiles the kernels on
    their first use (about 20 s, a minute with the tracker's), and loads
    them from its cache after (a fraction of a second to a few)."""
    first = "about a minute" if capture else "about 20 s"
    with progress.if_slow(
        f"loading the numba kernels (the first run compiles them: {first}, "
        "once)"
    ):
        kernels.warmup()
        if capture:
            kernels.warmup_capture()


def video_demonstrations(scenario, work=None):
    """The demonstrations of `demonstration.capture: video`: the scenario's
    video captured (`video_capture.capture_video`), at most
    `num_demonstrations` segments, at `sample_rate`.

    Returns:
        (demonstrations, metrics): the capture's report as metrics
        (`capture_frames`, `capture_frames_per_s`, segment times) and,
        with `video.ground_truth`, the accuracy against it (means over
        the demonstrations of `end_effector_rmse_m`,
        `joint_angle_rmse_rad`, `object_position_rmse_m`,
        `gripper_agreement`). `capture.json` is written into `work`.
    """
    from drake_imitation.core.capture.camera_file import load_camera
    from drake_imitation.core.capture.rig_file import load_rig
    from drake_imitation.core.capture.video_capture import (
        CaptureSettings,
        capture_video,
        truth_accuracy,
    )
    from drake_imitation.core.capture.video_frames import VideoFrames

    config, video = scenario.demonstration, scenario.video
    settings = CaptureSettings(
        rate=config.sample_rate,
        segments=[tuple(s) for s in video.segments] or None,
        gripper=video.gripper,
        grasps=video.grasps or None,
    )
    result = capture_video(
        VideoFrames(video.file),
        load_camera(video.camera),
        load_rig(video.rig),
        settings,
    )
    demos = result.demonstrations[: config.num_demonstrations]
    segments = result.segments[: len(demos)]
    report = result.report
    if work is not None:
        write_text_atomic(
            work / "capture.json",
            strict_json.dumps(
                strict_json.with_non_finite_noted(report), indent=2
            )
            + "\n",
        )
    metrics = {
        "capture_frames": report["frames_processed"],
        "capture_frames_per_s": report["frames_per_s"],
        "capture_segments_s": [list(s) for s in segments],
    }
    if video.ground_truth:
        metrics.update(truth_accuracy(demos, segments, video.ground_truth))
    return demos, metrics


def draw_capture(meshcat, demos, truths):
    """Hand paths as the camera saw them (red) and as they were (green),
    one pair per demonstration, under `capture/` in the Meshcat scene."""
    from pydrake.geometry import Rgba

    for i, (seen, truth) in enumerate(zip(demos, truths, strict=True)):
        for name, demo, colour in (
            ("estimated", seen, Rgba(0.9, 0.2, 0.2)),
            ("true", truth, Rgba(0.2, 0.7, 0.2)),
        ):
            meshcat.SetLine(
                f"capture/demo_{i}/{name}_hand",
                demo.end_effector.T,
                2.0,
                colour,
            )


def reproduce_saved(
    scenario,
    model,
    out_dir,
    *,
    meshcat=None,
    overwrite=False,
    inputs=(),
    model_file=None,
    page=True,
):
    """Reproduces a saved `TaskModel` in the scenario's new situation.

    Writes `metrics.json`, `reproduction.npz`, `replay.html`, plots and
    `index.html` into `out_dir` (atomically and safely, as `simulate`:
    `inputs` names the model's file; `model_file`, the model's file, goes
    into the provenance). Returns the metrics.
    """
    inputs = [*scenario_inputs(scenario), *inputs]
    about = provenance(scenario, model_file)
    with (
        output_folder(out_dir, overwrite, inputs) as work,
        run_figures() as figures,
    ):
        metrics = _reproduce_and_measure(
            scenario, model, work, meshcat, figures=figures
        )
        metrics["num_demonstrations"] = model.num_demonstrations
        figures.wait()  # the page shows them
        metrics = _write_outputs(work, metrics, scenario, model, about, page)
    progress.clear()
    return metrics
