"""Validating a loaded scenario: what the YAML schema cannot say.

Every number finite and inside its range (`limits`), the fields fitting
together (objects and their placements, the carried object and the goal,
obstacles clear of every placed object, the capture settings, the
planner, the whiteboard). It reads the scenario and never changes it.
"""

import numpy as np

from drake_imitation.core.learning import ESTIMATORS
from drake_imitation.errors import ImitationError, ScenarioError
from drake_imitation.station.limits import check_numbers
from drake_imitation.station.models import directive_files
from drake_imitation.station.scenario import (
    CAPTURE_MODES,
    CORNERS,
    PERSON_MODES,
    REPRODUCTION_MODES,
    TASKS,
)


def _check_vector(value, where, field, size=3):
    v = np.asarray(value, dtype=float)
    if v.shape != (size,) or not np.all(np.isfinite(v)):
        raise ScenarioError(
            f"{where}: {field}: expected {size} finite numbers, got {value!r}"
        )


def _check_positive(value, where, field):
    if not (np.isfinite(value) and value > 0):
        raise ScenarioError(f"{where}: {field}: must be > 0, got {value!r}")


def validate_scenario(scenario, where):
    """Checks what the YAML schema cannot; raises ScenarioError.

    Every number first (finite, and inside its range of `limits.LIMITS`),
    then how the fields fit together. The scenario is the one loading
    completed (`loading.complete_scenario`: absolute model paths, the
    whiteboard's corner objects); it is read, never changed.
    """
    check_numbers(scenario, where)
    directive_files(scenario.directives, where)
    for key in ("demonstrator", "imitator"):
        arm = getattr(scenario, key)
        _check_vector(arm.base_position, where, f"{key}.base_position")
        _check_vector(arm.base_rpy_deg, where, f"{key}.base_rpy_deg")
        _check_vector(
            arm.end_effector_rpy_deg, where, f"{key}.end_effector_rpy_deg"
        )
    if scenario.task not in TASKS:
        raise ScenarioError(
            f"{where}: task: unknown task {scenario.task!r} (known: "
            f"{', '.join(TASKS)})"
        )
    if scenario.task == "whiteboard":
        _validate_whiteboard(scenario, where)
    names = [o.name for o in scenario.objects]
    if not names:
        raise ScenarioError(f"{where}: objects: at least one is needed")
    for i, obj in enumerate(scenario.objects):
        if not obj.name or names.count(obj.name) > 1:
            raise ScenarioError(
                f"{where}: objects[{i}].name: must be unique and non-empty, "
                f"got {obj.name!r}"
            )
    demo = scenario.demonstration
    for field, value, what, known in (
        (
            "learning.estimator",
            scenario.learning.estimator,
            "estimator",
            ESTIMATORS,
        ),
        ("demonstration.capture", demo.capture, "mode", CAPTURE_MODES),
        ("demonstration.person", demo.person, "person", PERSON_MODES),
    ):
        if value not in known:
            raise ScenarioError(
                f"{where}: {field}: unknown {what} {value!r} (known: "
                f"{', '.join(repr(k) for k in known)})"
            )
    if demo.capture == "markers":
        _validate_capture(scenario, where, names)
    if demo.capture == "video":
        _validate_video(scenario, where, names)
    for role in ("carried", "goal"):
        if (
            scenario.task == "pick_and_place"
            and getattr(demo, role) not in names
        ):
            raise ScenarioError(
                f"{where}: demonstration.{role}: no object named "
                f"{getattr(demo, role)!r} (objects: {names})"
            )
    if scenario.task == "pick_and_place" and demo.carried == demo.goal:
        raise ScenarioError(
            f"{where}: demonstration.goal: {demo.goal!r} is also the carried"
            f" object (demonstration.carried); the goal is where it is "
            f"placed"
        )
    if len(demo.duration) != 2 or not 0 < demo.duration[0] <= demo.duration[1]:
        raise ScenarioError(
            f"{where}: demonstration.duration: expected [low, high] seconds "
            f"with 0 < low <= high, got {demo.duration!r}"
        )
    for section, placements in (
        ("demonstration", demo.placements),
        ("reproduction", scenario.reproduction.placements),
    ):
        if scenario.task == "whiteboard":
            continue  # the corners' positions come from the boards
        if section == "demonstration" and demo.capture == "video":
            continue  # the video shows where they were
        for name in names:
            if name not in placements:
                raise ScenarioError(
                    f"{where}: {section}.placements: no position for "
                    f"object {name!r}"
                )
        for name in placements:
            if name not in names:
                raise ScenarioError(
                    f"{where}: {section}.placements.{name}: no such object "
                    f"(objects: {names})"
                )
    for name, box in demo.placements.items():
        field = f"demonstration.placements.{name}"
        _check_vector(box.low, where, field + ".low")
        _check_vector(box.high, where, field + ".high")
        if np.any(np.asarray(box.low) > np.asarray(box.high)):
            raise ScenarioError(f"{where}: {field}: low must be <= high")
    for name, p in scenario.reproduction.placements.items():
        _check_vector(p, where, f"reproduction.placements.{name}")
    _validate_obstacles(scenario, where)
    _validate_planner(scenario.reproduction, where)
    if scenario.grasp.break_distance <= scenario.grasp.reach:
        raise ScenarioError(
            f"{where}: grasp.break_distance: {scenario.grasp.break_distance}"
            f" must exceed grasp.reach ({scenario.grasp.reach}): a grasp "
            f"draws the object in from up to reach away, and would count "
            f"as a drop"
        )
    return scenario


def _validate_video(scenario, where, names):
    """Checks the `video` section (only when capture is video): the rig
    reads and has the scenario's objects, the segments and gripper."""
    from drake_imitation.core.capture.rig_file import load_rig
    from drake_imitation.core.capture.video_capture import GRIPPER_MODES

    video = scenario.video
    if scenario.task != "pick_and_place":
        raise ScenarioError(
            f"{where}: demonstration.capture: 'video' is supported for "
            f"pick_and_place only"
        )
    try:
        rig = load_rig(video.rig)
    except ImitationError as e:
        raise ScenarioError(f"{where}: video.rig: {e}") from None
    if rig.object_names != names:
        raise ScenarioError(
            f"{where}: video.rig: {video.rig} has objects "
            f"{rig.object_names}, the scenario {names}; they must be the "
            f"same, in the same order"
        )
    for k, span in enumerate(video.segments):
        if len(span) != 2 or not span[0] < span[1]:
            raise ScenarioError(
                f"{where}: video.segments[{k}]: must be [start, end] "
                f"seconds with start < end, got {span}"
            )
    if video.gripper not in GRIPPER_MODES:
        raise ScenarioError(
            f"{where}: video.gripper: unknown {video.gripper!r} (known: "
            f"{', '.join(repr(m) for m in GRIPPER_MODES)})"
        )
    if video.gripper == "annotations" and not video.grasps:
        raise ScenarioError(
            f"{where}: video.grasps: needed for video.gripper: annotations"
        )


def _validate_capture(scenario, where, names):
    """Checks the `capture` section (only when capture is markers)."""
    from drake_imitation.errors import ImitationError

    config = scenario.capture
    if scenario.task != "pick_and_place":
        raise ScenarioError(
            f"{where}: demonstration.capture: 'markers' is supported for "
            f"the pick_and_place task only, not {scenario.task!r}"
        )
    try:
        from drake_imitation.core.capture.dictionaries import get_dictionary

        get_dictionary(config.dictionary)
    except ImitationError as e:
        raise ScenarioError(f"{where}: capture.dictionary: {e}") from None
    camera = config.camera
    for key in ("position", "target", "up"):
        _check_vector(getattr(camera, key), where, f"capture.camera.{key}")
    axis = np.subtract(camera.target, camera.position)
    if np.linalg.norm(axis) < 1e-9:
        raise ScenarioError(
            f"{where}: capture.camera.target: equals capture.camera.position"
            f" (the camera must look somewhere)"
        )
    if np.linalg.norm(np.cross(axis, camera.up)) < 1e-9 * np.linalg.norm(axis):
        raise ScenarioError(
            f"{where}: capture.camera.up: {list(camera.up)} is parallel to "
            f"the optical axis (target - position) or zero"
        )
    ratio = camera.rate / scenario.demonstration.sample_rate
    if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
        raise ScenarioError(
            f"{where}: capture.camera.rate: {camera.rate} Hz must be a "
            f"multiple of demonstration.sample_rate "
            f"({scenario.demonstration.sample_rate} Hz), so that every "
            f"sample has a frame"
        )
    for name in names:
        if name not in config.objects:
            raise ScenarioError(
                f"{where}: capture.objects: no markers for object {name!r} "
                f"(every object must be seen by the camera)"
            )
    for name, markers in config.objects.items():
        field = f"capture.objects.{name}"
        if name not in names:
            raise ScenarioError(
                f"{where}: {field}: no such object (objects: {names})"
            )
        if markers.top_length == 0 and markers.cuff_length == 0:
            raise ScenarioError(
                f"{where}: {field}: no marker (top_length and cuff_length "
                f"are both 0)"
            )
        if markers.cuff_length > 0:
            _check_positive(
                markers.cuff_half_width, where, f"{field}.cuff_half_width"
            )


def _validate_obstacles(scenario, where):
    names = [o.name for o in scenario.reproduction.obstacles]
    for i, obstacle in enumerate(scenario.reproduction.obstacles):
        field = f"reproduction.obstacles[{i}]"
        if not obstacle.name or names.count(obstacle.name) > 1:
            raise ScenarioError(
                f"{where}: {field}.name: must be unique and non-empty, got "
                f"{obstacle.name!r}"
            )
        sizes = {"box": 3, "sphere": 1}
        if obstacle.shape not in sizes:
            raise ScenarioError(
                f"{where}: {field}.shape: unknown shape {obstacle.shape!r} "
                f"(known: 'box', 'sphere')"
            )
        _check_vector(
            obstacle.size, where, f"{field}.size", sizes[obstacle.shape]
        )
        _check_vector(obstacle.position, where, f"{field}.position")
        if scenario.task != "pick_and_place":
            continue  # the board's obstacles lie on the board by design
        demo = scenario.demonstration
        for name, at in scenario.reproduction.placements.items():
            if name == demo.goal:
                # The carried object stands on the goal when placed.
                bottom = np.asarray(at, float)
            else:
                # An object's origin is at its mid-height.
                bottom = np.asarray(at, float) - [0.0, 0.0, demo.place_height]
            if _overlaps_placed(obstacle, bottom, demo.place_height):
                what = "the target" if name == demo.goal else "the object"
                raise ScenarioError(
                    f"{where}: {field}: overlaps {what} {name!r} at "
                    f"{list(at)}; the task cannot be done there"
                )


def _validate_planner(reproduction, where):
    if reproduction.mode not in REPRODUCTION_MODES:
        raise ScenarioError(
            f"{where}: reproduction.mode: unknown mode {reproduction.mode!r}"
            f" (known: {', '.join(REPRODUCTION_MODES)})"
        )
    planner = reproduction.planner
    try:
        planner.validate()
    except ImitationError as e:
        raise ScenarioError(f"{where}: reproduction.planner: {e}") from None


# How far an obstacle must stay from an object's vertical axis: the
# shipped cup's radius (3.5 cm) and 5 mm.
PLACED_CLEARANCE = 0.04


def _overlaps_placed(obstacle, bottom, place_height):
    """Whether the obstacle comes within PLACED_CLEARANCE of an object's
    vertical axis, from `bottom` up to twice the height a placed object's
    origin is held at (the cup's origin is at its mid-height)."""
    axis = np.asarray(bottom, float) + np.outer(
        np.linspace(0.0, 2.0 * place_height, 11), [0.0, 0.0, 1.0]
    )
    offset = np.abs(axis - obstacle.position)
    if obstacle.shape == "sphere":
        gap = np.linalg.norm(offset, axis=1) - obstacle.size[0]
    else:
        gap = np.linalg.norm(
            np.maximum(offset - np.asarray(obstacle.size) / 2, 0.0), axis=1
        )
    return bool(gap.min() <= PLACED_CLEARANCE)


def reproduced_board(scenario, where="scenario"):
    """The reproduction's `whiteboard.Board` (raises ScenarioError)."""
    from drake_imitation.core.tasks.whiteboard import Board

    config = scenario.whiteboard.reproduced
    try:
        if config.corners:
            return Board.from_corners(config.corners)
        return Board(tuple(config.center), config.width, config.height)
    except ImitationError as e:
        raise ScenarioError(f"{where}: whiteboard.reproduced: {e}") from None


def _validate_whiteboard(scenario, where):
    config = scenario.whiteboard
    if [o.name for o in scenario.objects] != list(CORNERS):
        raise ScenarioError(
            f"{where}: objects: the whiteboard task's objects are its four "
            f"corner markers {list(CORNERS)}"
        )
    span = config.demonstrated
    _check_vector(span.center.low, where, "whiteboard.demonstrated.center.low")
    _check_vector(
        span.center.high, where, "whiteboard.demonstrated.center.high"
    )
    for key in ("width", "height"):
        value = getattr(span, key)
        if len(value) != 2 or not 0 < value[0] <= value[1]:
            raise ScenarioError(
                f"{where}: whiteboard.demonstrated.{key}: expected [low, "
                f"high] metres with 0 < low <= high, got {value!r}"
            )
    reproduced_board(scenario, where)
