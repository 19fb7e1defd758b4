"""What a run measured: placement, coverage, clearance, the path's distance
to the demonstrations, and the marker capture's accuracy (the names of
`metrics.json`, see DESIGN.md)."""

import numpy as np

from drake_imitation.core.reproduction import TIGHT_ORIENTATION_VARIANCE
from drake_imitation.core.rotations import log_map
from drake_imitation.core.tasks.whiteboard import (
    NORMAL,
    in_contact,
    swept_mask,
)
from drake_imitation.experiments.figure_process import INLINE
from drake_imitation.station.validation import reproduced_board

# Largest height of a placed object above (or below) its goal's place
# height, m: a part of a pick-and-place's success.
PLACE_HEIGHT_TOLERANCE = 0.01


def placement_metrics(scenario, run):
    """Success of a pick-and-place, measured on the simulated plant."""
    station, context = run["station"], run["context"]
    plant = station.plant
    plant_context = plant.GetMyContextFromRoot(context)
    demo = scenario.demonstration
    names = station.object_names
    carried = station.object_bodies[names.index(demo.carried)]
    X_WC = plant.EvalBodyPoseInWorld(plant_context, carried)
    goal = np.asarray(scenario.reproduction.placements[demo.goal])
    cup = X_WC.translation()
    error = float(np.linalg.norm(cup[:2] - goal[:2]))
    height_error = float(abs(cup[2] - goal[2] - demo.place_height))
    tilt = float(_angle_deg(X_WC.rotation().matrix()[2, 2]))
    grasp_context = station.grasp.GetMyContextFromRoot(context)
    grasps = station.grasp.grasps(grasp_context)
    drops = station.grasp.drops(grasp_context)
    held_now = bool(
        station.grasp.GetOutputPort("held_objects").Eval(grasp_context).max()
        > 0.5
    )
    success = bool(
        grasps >= 1
        and drops == 0
        and not held_now
        and error <= scenario.success.placement_tolerance
        and height_error <= PLACE_HEIGHT_TOLERANCE
        and tilt <= scenario.success.upright_tolerance_deg
        and np.all(np.isfinite(cup))
    )
    return {
        "success": success,
        "placement_error_m": error,
        "placement_height_error_m": height_error,
        "tilt_deg": tilt,
        "held_tilt_deg": held_tilt_deg(run, demo.carried),
        "orientation_error_deg": orientation_error_deg(run, demo.carried),
        "sponge_angle_deg": None,
        "grasps": grasps,
        "drops": drops,
        "released": not held_now,
    }


def coverage_metrics(scenario, run):
    """How much of the board the sponge wiped, and where it did not."""
    board = reproduced_board(scenario)
    task = scenario.whiteboard
    path = run["log"].end_effector
    contact = in_contact(
        board, path, task.sponge_radius, task.contact_tolerance
    )
    mask, u, v = swept_mask(board, path, contact, task.sponge_radius)
    blocked = obstacle_cells(board, scenario.reproduction.obstacles, u, v)
    coverage = float(mask[~blocked].mean())
    metrics = {
        "coverage": coverage,
        "sponge_angle_deg": sponge_angle_deg(run, board, task),
        "held_tilt_deg": None,
        "orientation_error_deg": None,
        "contact_fraction": float(contact.mean()),
        "board_width_m": board.width,
        "board_height_m": board.height,
    }
    success = coverage >= scenario.success.min_coverage
    if blocked.any():
        metrics["obstacle_area_contact_fraction"] = float(mask[blocked].mean())
        success = success and not mask[blocked].any()
    metrics["success"] = bool(success)
    run["coverage"] = (board, mask, u, v, contact, blocked)
    return metrics


def _angle_deg(cosine):
    return np.degrees(np.arccos(np.clip(cosine, -1.0, 1.0)))


def held_tilt_deg(run, carried):
    """The carried object's largest tilt while held, degrees: the angle of
    its body z axis from world z, over the recorded poses (the station's
    `FramePoseRecorder`) where the grasp held it; None if never held."""
    station = run["station"]
    _, poses, held = station.poses.samples(run["context"])
    holding = held[:, station.object_names.index(carried)] > 0.5
    if not holding.any():
        return None
    return float(_angle_deg(poses[carried][holding, 2, 2]).max())


def orientation_error_deg(run, carried):
    """At the placement (the first recorded pose after the grasp let the
    carried object go), the end effector's angle to the learned "world"
    orientation mean at that time, over the axes the model holds tight
    there (variance under `TIGHT_ORIENTATION_VARIANCE`), degrees; None
    without a task model, a world orientation track or a release."""
    model = run.get("model")  # a baseline's run has no task model
    track = None if model is None else model.orientations.get("world")
    station = run["station"]
    times, poses, held = station.poses.samples(run["context"])
    holding = held[:, station.object_names.index(carried)] > 0.5
    released = np.flatnonzero(holding[:-1] & ~holding[1:])
    if track is None or not released.size:
        return None
    k = int(released[0]) + 1
    R = poses["end_effector"][k, :3, :3]
    error = log_map(R @ track.mean(times[k]).T)
    tight = track.variance(times[k]) < TIGHT_ORIENTATION_VARIANCE
    return float(np.degrees(np.linalg.norm(error[tight])))


def sponge_angle_deg(run, board, task):
    """The largest angle, while the sponge touches the board, between the
    end effector's +z axis (the tool's approach direction) and the
    direction into the board (-NORMAL), degrees; None without contact."""
    _, poses, _ = run["station"].poses.samples(run["context"])
    X = poses["end_effector"]
    contact = in_contact(
        board, X[:, :3, 3], task.sponge_radius, task.contact_tolerance
    )
    if not contact.any():
        return None
    return float(_angle_deg(X[contact, :3, 2] @ -NORMAL).max())


def obstacle_cells(board, obstacles, u, v):
    """Board cells covered by the obstacles' outlines (seen from -x)."""
    cells = np.stack(np.meshgrid(u, v, indexing="ij"), axis=-1)
    blocked = np.zeros(cells.shape[:2], dtype=bool)
    for obstacle in obstacles:
        cu, cv, out = board.coordinates(np.asarray(obstacle.position, float))
        offset = np.abs(cells - [cu, cv])
        if obstacle.shape == "box":
            half = np.asarray(obstacle.size[1:]) / 2
            blocked |= np.all(offset <= half, axis=-1)
        else:  # where the ball meets (or overhangs) the board plane
            radius = np.sqrt(
                max(obstacle.size[0] ** 2 - max(-out, 0) ** 2, 0.0)
            )
            blocked |= np.hypot(*np.moveaxis(offset, -1, 0)) <= radius
    return blocked


def task_metrics(scenario, run):
    """The task's own success measures (placement or coverage)."""
    if scenario.task == "whiteboard":
        return coverage_metrics(scenario, run)
    return placement_metrics(scenario, run)


def path_distance_to_demos(log, aligned_demos):
    """RMS distance of the reproduced end-effector path to each demo's.

    Each aligned demonstration is on model time; the reproduction's log is
    sampled at the same times. Returns one distance per demonstration, m.
    """
    out = []
    for demo in aligned_demos:
        t = np.clip(demo.time, log.time[0], log.time[-1])
        path = np.column_stack(
            [np.interp(t, log.time, log.end_effector[:, k]) for k in range(3)]
        )
        out.append(
            float(
                np.sqrt(
                    np.mean(np.sum((path - demo.end_effector) ** 2, axis=1))
                )
            )
        )
    return out


def measure(scenario, run):
    """The task's metrics of a run, with clearance where there are
    obstacles: a run that touches an obstacle does not succeed."""
    metrics = task_metrics(scenario, run)
    if scenario.reproduction.obstacles:
        clearance = run["station"].clearance
        per_body = clearance.per_body(run["context"])
        metrics["min_clearance_m"] = float(min(per_body.values()))
        metrics["clearance_per_link_m"] = {
            k: float(v) for k, v in per_body.items()
        }
        metrics["success"] = bool(
            metrics["success"] and metrics["min_clearance_m"] > 0
        )
    return metrics


def success_criteria(scenario, metrics):
    """Each part of the success rule the metrics were judged by (as
    `placement_metrics`, `coverage_metrics` and `measure` apply it), for the
    run's page and `metrics.json`'s `success_criteria`.

    Returns:
        A list of {"metric", "value", "rule", "threshold", "passed"}
        ("rule" one of ">=", "<=", "==", ">", or "absent" for a global
        run that found no plan: its one criterion, `planning_failure`);
        `success` is true exactly when every one passed.
    """
    config = scenario.success
    if "planning_failure" in metrics:
        rules = [("planning_failure", "absent", None)]
    elif scenario.task == "whiteboard":
        rules = [("coverage", ">=", config.min_coverage)]
        if "obstacle_area_contact_fraction" in metrics:
            rules.append(("obstacle_area_contact_fraction", "==", 0.0))
    else:
        rules = [
            ("grasps", ">=", 1),
            ("drops", "==", 0),
            ("released", "==", True),
            ("placement_error_m", "<=", config.placement_tolerance),
            ("placement_height_error_m", "<=", PLACE_HEIGHT_TOLERANCE),
            ("tilt_deg", "<=", config.upright_tolerance_deg),
        ]
    if "min_clearance_m" in metrics and scenario.reproduction.obstacles:
        rules.append(("min_clearance_m", ">", 0.0))
    tests = {
        ">=": lambda a, b: a >= b,
        "<=": lambda a, b: a <= b,
        "==": lambda a, b: a == b,
        ">": lambda a, b: a > b,
    }
    out = []
    for metric, rule, threshold in rules:
        value = metrics.get(metric)
        if rule == "absent":
            passed = value is None
        else:  # not measured or not finite (NaN compares false): failed
            passed = value is not None and bool(tests[rule](value, threshold))
        out.append(
            {
                "metric": metric,
                "value": value,
                "rule": rule,
                "threshold": threshold,
                "passed": passed,
            }
        )
    return out


def marker_capture_metrics(captures, demos, work, *, name, figures=INLINE):
    """Accuracy of the marker capture against the logged ground truth.

    Means over the demonstrations of `MarkerRecorder.accuracy`; writes
    the ground-truth demonstrations to `demos_truth/` and `capture.png`
    (estimated vs true end-effector path and joint angles of the first
    demonstration; `name`, the scenario's, in its title; drawn by
    `figures`, a `figure_process.Figures`).
    """
    from drake_imitation.experiments import plots

    for i, c in enumerate(captures):
        c["truth"].save(work / "demos_truth" / f"demo_{i:03d}.npz")
    accuracies = [c["accuracy"] for c in captures]

    def mean(key):
        return float(np.mean([a[key] for a in accuracies]))

    names = list(accuracies[0]["compound_lost_fraction"])
    frames = sum(a["frames"] for a in accuracies)
    out = {
        "marker_position_rmse_m": mean("marker_position_rmse_m"),
        "single_marker_position_rmse_m": mean("single_marker_position_rmse_m"),
        "joint_angle_rmse_rad": mean("joint_angle_rmse_rad"),
        "end_effector_rmse_m": mean("end_effector_rmse_m"),
        "end_effector_rotation_rmse_deg": mean(
            "end_effector_rotation_rmse_deg"
        ),
        "object_position_rmse_m": mean("object_position_rmse_m"),
        "compound_lost_fraction": {
            n: float(
                np.mean([a["compound_lost_fraction"][n] for a in accuracies])
            )
            for n in names
        },
        "capture_frames": int(frames),
        "capture_frames_dropped_fraction": float(
            sum(a["frames_dropped"] for a in accuracies) / max(frames, 1)
        ),
        "tracker_fps": mean("tracker_fps"),
        "capture_wall_s": [float(c["wall_s"]) for c in captures],
        # Wall-clock time of capture (render, track, record) over the
        # demonstration's own duration.
        "capture_over_duration": float(
            np.median(
                [
                    c["wall_s"] / d.duration
                    for c, d in zip(captures, demos, strict=True)
                ]
            )
        ),
        "capture_per_demo": [
            {
                k: a[k]
                for k in (
                    "marker_position_rmse_m",
                    "joint_angle_rmse_rad",
                    "end_effector_rmse_m",
                    "object_position_rmse_m",
                )
            }
            for a in accuracies
        ],
    }
    figures.draw(
        plots.plot_capture,
        demos[0],
        captures[0]["truth"],
        work / "capture.png",
        name=name,
    )
    return out
