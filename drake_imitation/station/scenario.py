"""Scenarios: what is demonstrated, learned and reproduced, from YAML.

A scenario is one plain dataclass tree loaded with Drake's
`yaml_load_typed`, so unknown fields and wrong types are rejected. The
static scene (table, anything welded) is Drake's own model directives.
Every field says its meaning and unit.
"""

import dataclasses
import re
import typing
from pathlib import Path

import numpy as np
import yaml
from pydrake.common.yaml import yaml_load_typed
from pydrake.multibody.parsing import (
    LoadModelDirectives,
    ModelDirective,
    PackageMap,
)

from drake_imitation.core.planning.roadmap import PlannerSettings
from drake_imitation.errors import ImitationError, ScenarioError
from drake_imitation.station.limits import check_numbers

MODELS_DIR = Path(__file__).resolve().parents[2] / "models"
TASKS = ("pick_and_place", "whiteboard")
CAPTURE_MODES = ("ground_truth", "markers")
REPRODUCTION_MODES = ("incremental", "global")
CORNERS = tuple(f"corner_{i}" for i in range(4))
PACKAGE_XML = MODELS_DIR / "package.xml"


def _vec(*values):
    return dataclasses.field(default_factory=lambda: list(values))


@dataclasses.dataclass
class ArmConfig:
    """An arm (demonstrator's or imitator's) and where it stands."""

    # Model file: package://drake_imitation/..., or a path relative to the
    # scenario file.
    file: str = "package://drake_imitation/human_arm.sdf"
    # Frame of the model welded to the world.
    base_frame: str = "base"
    # Frame whose origin is the end effector x_E (tool or grasp point).
    end_effector_frame: str = "tool"
    # World position of the base frame, metres.
    base_position: list[float] = _vec(0.0, 0.0, 0.0)
    # World orientation of the base frame, roll-pitch-yaw in degrees.
    base_rpy_deg: list[float] = _vec(0.0, 0.0, 0.0)
    # Joint positions at the start, radians (one per joint).
    initial_positions: list[float] = dataclasses.field(default_factory=list)
    # Joint-level position control gains: N m / rad and N m s / rad.
    kp: float = 800.0
    kd: float = 60.0


@dataclasses.dataclass
class SceneObject:
    """An object whose relation to the end effector is learned."""

    # Relation name (what `TaskModel.relations` is keyed by).
    name: str = ""
    # Model file with a single body.
    file: str = ""
    # True: a free body (it can be grasped and falls); False: welded.
    free: bool = False


@dataclasses.dataclass
class Box:
    """An axis-aligned box of positions, metres: sampled uniformly."""

    low: list[float] = _vec(0.0, 0.0, 0.0)
    high: list[float] = _vec(0.0, 0.0, 0.0)


@dataclasses.dataclass
class DemonstrationConfig:
    """The simulated person demonstrating pick-and-place."""

    # Number of demonstrations recorded.
    num_demonstrations: int = 4
    # Seed of everything random in the demonstrations.
    seed: int = 0
    # Capture rate, Hz (the paper: 5 Hz).
    sample_rate: float = 5.0
    # How demonstrations are captured: "ground_truth" (the simulated state)
    # or "markers" (camera images -> marker tracker -> arm model; the
    # camera and markers are set in the scenario's `capture` section).
    capture: str = "ground_truth"
    # Object positions (body origin, world) per demonstration, by name.
    placements: dict[str, Box] = dataclasses.field(default_factory=dict)
    # The object carried and the object it is placed at.
    carried: str = "cup"
    goal: str = "target"
    # Height of the carried object's origin above the goal when placed, m.
    place_height: float = 0.05
    # Range of the whole demonstration's duration, seconds.
    duration: list[float] = _vec(5.5, 7.5)
    # Per-segment speed-profile variation: the segment's phase is raised
    # to a power exp(u), u uniform in [-speed_variation, speed_variation].
    speed_variation: float = 0.3
    # Amplitude (standard deviation) of smooth sideways path deviations, m.
    path_deviation: float = 0.01
    # Standard deviation of where the hand grasps and places, m.
    placement_noise: float = 0.003
    # Height of the lift above the grasp and of the approach, m.
    lift_height: float = 0.12
    approach_height: float = 0.08


@dataclasses.dataclass
class CameraSettings:
    """The demonstrations' camera (used by `capture: markers` only)."""

    # Camera centre in the world, metres (about 1.5 m from the workspace).
    position: list[float] = _vec(1.3, -1.0, 1.5)
    # Point the optical axis passes through, metres.
    target: list[float] = _vec(0.25, -0.05, 0.95)
    # World direction that appears up in the image.
    up: list[float] = _vec(0.0, 0.0, 1.0)
    # Resolution, pixels.
    width: int = 640
    height: int = 480
    # Vertical field of view, degrees.
    fov_y_deg: float = 35.0
    # Frames per second (a multiple of demonstration.sample_rate).
    rate: float = 30.0
    # Standard deviation of Gaussian pixel noise, grey levels (0..255).
    noise_sigma: float = 0.0
    # Standard deviation of a Gaussian blur, pixels (0: none).
    blur_sigma: float = 0.0
    # Probability that a frame is lost, in [0, 1).
    drop_probability: float = 0.0
    # Seed of the noise and the frame drops (the demonstration's index is
    # added, so every demonstration has its own).
    seed: int = 0


@dataclasses.dataclass
class ObjectMarkers:
    """Markers fixed on one object, in its body frame (metres)."""

    # One marker lying face up, its face top_height above the body origin;
    # top_length is the side of its black square (0: no top marker).
    top_height: float = 0.0
    top_length: float = 0.06
    # A cuff of 4 markers on 4 faces around the body's z axis, their faces
    # cuff_half_width from the axis, centred cuff_height above the origin,
    # black squares of side cuff_length (0: no cuff).
    cuff_half_width: float = 0.04
    cuff_height: float = 0.0
    cuff_length: float = 0.0


@dataclasses.dataclass
class CaptureConfig:
    """Marker-based capture of the demonstrations (Sec. IV-A).

    The demonstrator wears the paper's three cuffs of 4 markers (upper
    arm, forearm, hand: ids 0-11); each object carries the markers of
    `objects` (ids from 12 on, in the order of the scenario's objects).
    Only the demonstrations are filmed; the reproduction reads the objects'
    positions from the simulated world.
    """

    # OpenCV aruco dictionary of every marker ("DICT_4X4_50",
    # "DICT_APRILTAG_36h11", ...).
    dictionary: str = "DICT_4X4_50"
    camera: CameraSettings = dataclasses.field(default_factory=CameraSettings)
    # Markers per object name (every object needs an entry).
    objects: dict[str, ObjectMarkers] = dataclasses.field(
        default_factory=dict)
    # Demonstrator's hand: wrist centre to the end effector, metres.
    hand_length: float = 0.08
    # Frames from which the arm's segment lengths are calibrated.
    calibration_frames: int = 10
    # Folder for the generated marker meshes and textures ("" for a
    # temporary folder).
    cache_dir: str = ""


@dataclasses.dataclass
class BoardConfig:
    """An upright board facing -x (see `whiteboard.Board`)."""

    # World position of the centre of the surface, metres.
    center: list[float] = _vec(0.46, -0.05, 1.05)
    # Extent along the viewer's right (-y) and upwards (+z), metres.
    width: float = 0.34
    height: float = 0.26
    # Instead of center/size: the four corners (bottom-left, bottom-right,
    # top-right, top-left as seen from -x), metres.
    corners: list[list[float]] = dataclasses.field(default_factory=list)


@dataclasses.dataclass
class BoardRange:
    """Boards of the demonstrations, sampled uniformly."""

    center: Box = dataclasses.field(default_factory=lambda: Box(
        low=[0.44, -0.08, 1.02], high=[0.48, -0.02, 1.08]))
    # [low, high] metres.
    width: list[float] = _vec(0.28, 0.38)
    height: list[float] = _vec(0.22, 0.30)


@dataclasses.dataclass
class WhiteboardConfig:
    """The whiteboard-cleaning task (Fig. 8, 9): relations to 4 corners."""

    demonstrated: BoardRange = dataclasses.field(default_factory=BoardRange)
    reproduced: BoardConfig = dataclasses.field(default_factory=BoardConfig)
    # Up-and-down pairs of the zig-zag, the same in every demonstration.
    strokes: int = 4
    # Round sponge on the end effector: footprint radius, metres; it touches
    # the board when its surface is within contact_tolerance of the plane.
    sponge_radius: float = 0.04
    contact_tolerance: float = 0.01
    # How far in front of the board the sponge comes before touching, m.
    approach_distance: float = 0.08
    # Model of the corner markers.
    corner_file: str = "package://drake_imitation/corner_marker.sdf"


@dataclasses.dataclass
class LearningConfig:
    """Alignment and Parzen estimation (Sec. IV-B, IV-C)."""

    # Parzen window h, seconds (Eq. 7-9).
    bandwidth: float = 0.2
    # Align the demonstrations by DDTW first.
    align: bool = True
    # Variance floors: m^2 for relations, rad^2 for joints.
    relation_variance_floor: float = 1e-5
    joint_variance_floor: float = 1e-4


@dataclasses.dataclass
class ObstacleConfig:
    """An obstacle that no demonstration had (Sec. V-B).

    It stands in the world from the start (it has real collision geometry);
    the robot sees it, and its constraints act, from `appear_time` on.
    """

    # Name (unique among obstacles).
    name: str = "obstacle"
    # "box" (size: 3 edge lengths) or "sphere" (size: [radius]), metres.
    shape: str = "box"
    size: list[float] = _vec(0.06, 0.06, 0.06)
    # World position of the centre, metres.
    position: list[float] = _vec(0.0, 0.0, 0.0)
    # When the robot first sees it, seconds from the start.
    appear_time: float = 0.0
    # Eq. 17-18: desired distance alpha (m), variance at contact beta (m^2),
    # distance scale of the variance growth (m; the paper: 1).
    alpha: float = 0.05
    beta: float = 1e-4
    length_scale: float = 1.0


@dataclasses.dataclass
class PlannerConfig(PlannerSettings):
    """The global reproduction (Sec. V-C): a time-layered roadmap + A*.

    The sampling and search fields (offsets, connect_radius,
    smoothness_sigma, pin_radius, budget_s, seed) are those of
    `global_reproduction.PlannerSettings`, documented there.
    """

    wide_extent: list[float] = _vec(0.15, 0.15, 0.25)
    # Wall-clock seconds the search may take.
    budget_s: float = 120.0
    # Time steps T of the plan over the model's duration.
    time_steps: int = 100
    # Refine the A* plan by a QP within a trust region of this many rad
    # around it (plan_refinement.py); false: follow the A* plan itself.
    refine: bool = True
    trust_radius: float = 0.1
    # Distance to an obstacle counted as collision while planning, metres.
    padding: float = 0.01
    # A carried object is checked as a sphere of this radius around its
    # held position, metres.
    carried_radius: float = 0.06


@dataclasses.dataclass
class ReproductionConfig:
    """The reproduction: incremental (Sec. V-A, B) or global (Sec. V-C)."""

    # "incremental" (the RelationController, step by step) or "global"
    # (the whole task planned at once, then followed).
    mode: str = "incremental"
    planner: PlannerConfig = dataclasses.field(default_factory=PlannerConfig)

    # Object positions (body origin, world) in the new situation, metres.
    placements: dict[str, list[float]] = dataclasses.field(
        default_factory=dict)
    # Use the learned joint relation (only for a human-like imitator).
    joint_constraints: bool = True
    # Damping lambda of the damped least squares (Eq. 12-13).
    damping: float = 0.1
    # Variance of the per-step stay-put prior per joint, rad^2.
    rest_variance: float = 1.0
    # Controller update rate, Hz.
    controller_rate: float = 200.0
    # Simulated time after the model's duration, seconds.
    extra_time: float = 1.0
    # Obstacles in the new situation, and whether their constraints are
    # used (off: the robot ignores them, to show what they avoid).
    obstacles: list[ObstacleConfig] = dataclasses.field(default_factory=list)
    obstacle_constraints: bool = True


@dataclasses.dataclass
class GraspConfig:
    """When the gripper holds an object (see `grasp.GraspLatch`)."""

    # The object is grasped when the gripper closes with the object's
    # origin within this distance of the end effector, metres.
    reach: float = 0.03
    # The grasp breaks (the object is dropped) beyond this distance, m.
    break_distance: float = 0.06
    # Stiffness and damping of the holding spring: N/m, N s/m.
    stiffness: float = 2000.0
    damping: float = 40.0
    # Rotational stiffness and damping: N m/rad, N m s/rad.
    rotational_stiffness: float = 2.0
    rotational_damping: float = 0.05


@dataclasses.dataclass
class SuccessConfig:
    """When a pick-and-place counts as done."""

    # Largest horizontal distance of the placed object from the goal, m.
    placement_tolerance: float = 0.02
    # Largest tilt of the placed object, degrees.
    upright_tolerance_deg: float = 10.0
    # Whiteboard: smallest fraction of the board's area swept in contact
    # (outside obstacles).
    min_coverage: float = 0.9


@dataclasses.dataclass
class Scenario:
    """Demonstrate -> learn -> reproduce -> measure."""

    # "pick_and_place" or "whiteboard".
    task: str = "pick_and_place"
    # Static scene (table, ...) as Drake model directives.
    directives: list[ModelDirective] = dataclasses.field(default_factory=list)
    # The objects related to the end effector.
    objects: list[SceneObject] = dataclasses.field(default_factory=list)
    # The person's arm and the robot's arm.
    demonstrator: ArmConfig = dataclasses.field(default_factory=ArmConfig)
    imitator: ArmConfig = dataclasses.field(default_factory=ArmConfig)
    demonstration: DemonstrationConfig = dataclasses.field(
        default_factory=DemonstrationConfig)
    learning: LearningConfig = dataclasses.field(
        default_factory=LearningConfig)
    reproduction: ReproductionConfig = dataclasses.field(
        default_factory=ReproductionConfig)
    grasp: GraspConfig = dataclasses.field(default_factory=GraspConfig)
    whiteboard: WhiteboardConfig = dataclasses.field(
        default_factory=WhiteboardConfig)
    success: SuccessConfig = dataclasses.field(default_factory=SuccessConfig)
    # Camera and markers of `demonstration.capture: markers`.
    capture: CaptureConfig = dataclasses.field(default_factory=CaptureConfig)
    # Time step of the discrete MultibodyPlant, seconds.
    time_step: float = 0.001
    # Where the scenario was read from (set by `load_scenario`).
    source_path: str = ""


class ScenarioYamlLoader(yaml.SafeLoader):
    """PyYAML's safe loader, read the way Drake's `yaml_load_typed` reads:

    - floats as YAML 1.2 has them (`1e-5` is a float; PyYAML's YAML 1.1
      rules made it a string),
    - a key given twice in one mapping is an error (Drake keeps the last
      one silently).
    """

    def construct_mapping(self, node, deep=False):
        seen = {}
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=deep)
            if key in seen:
                raise yaml.constructor.ConstructorError(
                    None, None, f"duplicate key {key!r} (first on line "
                    f"{seen[key] + 1})", key_node.start_mark)
            seen[key] = key_node.start_mark.line
        return super().construct_mapping(node, deep=deep)


ScenarioYamlLoader.yaml_implicit_resolvers = {
    first: [(tag, regexp) for tag, regexp in resolvers
            if tag != "tag:yaml.org,2002:float"]
    for first, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()
}
ScenarioYamlLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"""^(?:[-+]?(?:[0-9]+\.[0-9]*|\.[0-9]+)(?:[eE][-+]?[0-9]+)?
                    |[-+]?[0-9]+[eE][-+]?[0-9]+
                    |[-+]?\.(?:inf|Inf|INF)
                    |\.(?:nan|NaN|NAN))$""", re.VERBOSE),
    list("-+0123456789."))
# The YAML 1.2 float patterns above overlap the int pattern only where an
# exponent or a point is present, so the int resolver (kept, after the
# float one) still reads plain integers.


def read_scenario_text(path=None, *, data=None):
    """(parsed YAML, text) of a scenario file, or of YAML text `data`.

    Raises:
        ScenarioError: the file cannot be read, is not UTF-8 text or not
            YAML, or repeats a key (naming the file and the line).
    """
    where = str(path) if path is not None else "<scenario text>"
    if path is not None:
        try:
            raw = Path(path).read_bytes()
        except OSError as e:
            raise ScenarioError(
                f"{where}: cannot read: {e.strerror}") from None
        try:
            text = raw.decode("utf-8")
        except UnicodeDecodeError as e:
            raise ScenarioError(
                f"{where}: not UTF-8 text (byte {e.start}: "
                f"{raw[e.start:e.start + 1]!r}); a scenario is a YAML file"
            ) from None
    else:
        text = data
    if "\0" in text:
        raise ScenarioError(
            f"{where}: holds a NUL character at offset {text.index(chr(0))};"
            f" a scenario is a YAML text file")
    try:
        return yaml.load(text, Loader=ScenarioYamlLoader), text
    except yaml.YAMLError as e:
        raise ScenarioError(f"{where}: {yaml_problem(e)}") from None


def yaml_problem(error):
    """A PyYAML error in one line: where it is and what is wrong."""
    mark = getattr(error, "context_mark", None) or getattr(
        error, "problem_mark", None)
    what = ", ".join(p for p in (getattr(error, "context", None),
                                 getattr(error, "problem", None)) if p)
    where = (f"line {mark.line + 1}, column {mark.column + 1}: "
             if mark is not None else "")
    return f"{where}not valid YAML: {what or error}"


def load_scenario(path=None, *, data=None):
    """Loads and validates a scenario.

    Args:
        path: A YAML file.
        data: YAML text instead of a file (for tests).

    Returns:
        A validated `Scenario`; relative model paths are made absolute.

    Raises:
        ScenarioError: naming the file and the field.
    """
    where = str(path) if path is not None else "<scenario text>"
    raw, text = read_scenario_text(path, data=data)
    problem = find_schema_problem(Scenario, {} if raw is None else raw)
    if problem:
        raise ScenarioError(f"{where}: {problem}")
    try:
        scenario = yaml_load_typed(schema=Scenario, data=text)
    except (RuntimeError, ValueError, TypeError) as e:
        raise ScenarioError(f"{where}: {e}") from None
    base = Path(path).resolve().parent if path is not None else Path.cwd()
    scenario.source_path = where
    validate_scenario(scenario, where, base)
    try:
        from drake_imitation.station.station import check_arms

        check_arms(scenario)
    except ScenarioError as e:
        raise ScenarioError(f"{where}: {e}") from None
    return scenario


def find_schema_problem(schema, data, path=""):
    """The first place where YAML data does not fit a dataclass schema.

    Drake's `yaml_load_typed` rejects the same data, but its messages do not
    always say where; this walks the data and names the field.

    Returns:
        A message naming the field ("reproduction.bogus: unknown field
        ..."), or None if the data fits (as far as plain types go; Drake's
        own config types, such as model directives, are left to Drake).
    """
    where = path or "the scenario"
    if dataclasses.is_dataclass(schema):
        if not isinstance(data, dict):
            return f"{where}: expected a mapping, got {_kind(data)}"
        hints = typing.get_type_hints(schema)
        for key, value in data.items():
            field = f"{path}.{key}" if path else str(key)
            if key not in hints:
                return (f"{field}: unknown field (known: "
                        f"{', '.join(hints)})")
            problem = find_schema_problem(hints[key], value, field)
            if problem:
                return problem
        return None
    origin, args = typing.get_origin(schema), typing.get_args(schema)
    if origin is list:
        if not isinstance(data, list):
            return f"{where}: expected a list, got {_kind(data)}"
        for i, item in enumerate(data):
            problem = find_schema_problem(args[0], item, f"{path}[{i}]")
            if problem:
                return problem
        return None
    if origin is dict:
        if not isinstance(data, dict):
            return f"{where}: expected a mapping, got {_kind(data)}"
        for key, value in data.items():
            problem = find_schema_problem(args[1], value, f"{path}.{key}")
            if problem:
                return problem
        return None
    expected = {float: (int, float), int: (int,), bool: (bool,), str: (str,)}
    if schema in expected:
        wrong_bool = isinstance(data, bool) and schema is not bool
        if wrong_bool or not isinstance(data, expected[schema]):
            return (f"{where}: expected {schema.__name__}, got "
                    f"{_kind(data)} {data!r}")
    return None


def _kind(data):
    return {dict: "a mapping", list: "a list"}.get(
        type(data), type(data).__name__)


def resolve_model_file(file, where, field, base=None):
    """Returns an absolute path for a model file named in a scenario."""
    base = Path.cwd() if base is None else Path(base)
    if file.startswith("package://"):
        package, _, rest = file[len("package://"):].partition("/")
        if package == "drake_models":
            raise ScenarioError(
                f"{where}: {field}: {file!r}: Drake downloads "
                f"package://drake_models at run time, which does not work "
                f"offline; use a model under models/ "
                f"(package://drake_imitation/...)")
        package_map = _package_map()
        if not package_map.Contains(package):
            raise ScenarioError(
                f"{where}: {field}: unknown package '{package}' in {file!r}"
            )
        resolved = Path(package_map.GetPath(package)) / rest
    else:
        resolved = (base / file).resolve()
    if not resolved.is_file():
        raise ScenarioError(f"{where}: {field}: model file {file!r} not found")
    return str(resolved)


# How deep `add_directives` may nest.
MAX_DIRECTIVE_DEPTH = 16


def _package_map():
    package_map = PackageMap.MakeEmpty()
    package_map.AddPackageXml(str(PACKAGE_XML))
    return package_map


def directive_files(directives, where, field="directives", _stack=()):
    """Every file the model directives read, included directives first.

    Walks `add_directives` files recursively, the way Drake will, before
    Drake does: a file that includes itself (directly or through others)
    would make Drake recurse until it crashes.

    Returns:
        The resolved paths of every `add_model` and `add_directives` file.

    Raises:
        ScenarioError: a file that cannot be resolved or read, or an
            inclusion cycle, naming the directive and the files.
    """
    files = []
    package_map = _package_map()
    for i, directive in enumerate(directives):
        name = f"{field}[{i}]"
        for kind in ("add_model", "add_directives"):
            item = getattr(directive, kind)
            if item is None:
                continue
            try:
                path = str(Path(package_map.ResolveUrl(item.file)).resolve())
            except RuntimeError as e:
                raise ScenarioError(
                    f"{where}: {name}.{kind}.file: {item.file!r}: "
                    f"{str(e).removeprefix('error: ')}") from None
            if not Path(path).is_file():
                raise ScenarioError(
                    f"{where}: {name}.{kind}.file: {item.file!r} not found")
            files.append(path)
            if kind == "add_model":
                continue
            if path in _stack or len(_stack) >= MAX_DIRECTIVE_DEPTH:
                chain = " -> ".join((*_stack, path))
                raise ScenarioError(
                    f"{where}: {name}.add_directives.file: {item.file!r} "
                    f"includes itself ({chain})" if path in _stack else
                    f"{where}: {name}.add_directives: nested more than "
                    f"{MAX_DIRECTIVE_DEPTH} deep ({chain})")
            try:
                included = LoadModelDirectives(path).directives
            except RuntimeError as e:
                raise ScenarioError(
                    f"{where}: {name}.add_directives.file: {path}: cannot "
                    f"load: {e}") from None
            files += directive_files(included, where, path, (*_stack, path))
    return files


def scenario_inputs(scenario):
    """Every file a run of a loaded `scenario` reads: the scenario file
    itself, the arms' and objects' models (the whiteboard's corner markers
    among them) and the directives' files (an output folder must not hold
    any of them)."""
    files = [scenario.source_path] if Path(
        scenario.source_path).is_file() else []
    files += [scenario.demonstrator.file, scenario.imitator.file]
    files += [o.file for o in scenario.objects]
    return files + directive_files(scenario.directives, scenario.source_path)


def _check_vector(value, where, field, size=3):
    v = np.asarray(value, dtype=float)
    if v.shape != (size,) or not np.all(np.isfinite(v)):
        raise ScenarioError(
            f"{where}: {field}: expected {size} finite numbers, got {value!r}"
        )


def _check_positive(value, where, field):
    if not (np.isfinite(value) and value > 0):
        raise ScenarioError(f"{where}: {field}: must be > 0, got {value!r}")


def validate_scenario(scenario, where, base=None):
    """Checks what the YAML schema cannot; raises ScenarioError.

    Every number first (finite, and inside its range of
    `scenario_limits.LIMITS`), then how the fields fit together.
    """
    check_numbers(scenario, where)
    directive_files(scenario.directives, where)
    for key in ("demonstrator", "imitator"):
        arm = getattr(scenario, key)
        arm.file = resolve_model_file(arm.file, where, f"{key}.file", base)
        _check_vector(arm.base_position, where, f"{key}.base_position")
        _check_vector(arm.base_rpy_deg, where, f"{key}.base_rpy_deg")
    if scenario.task not in TASKS:
        raise ScenarioError(
            f"{where}: task: unknown task {scenario.task!r} (known: "
            f"{', '.join(TASKS)})")
    if scenario.task == "whiteboard":
        _validate_whiteboard(scenario, where, base)
    names = [o.name for o in scenario.objects]
    if not names:
        raise ScenarioError(f"{where}: objects: at least one is needed")
    for i, obj in enumerate(scenario.objects):
        if not obj.name or names.count(obj.name) > 1:
            raise ScenarioError(
                f"{where}: objects[{i}].name: must be unique and non-empty, "
                f"got {obj.name!r}"
            )
        obj.file = resolve_model_file(
            obj.file, where, f"objects[{i}].file", base)
    demo = scenario.demonstration
    if demo.capture not in CAPTURE_MODES:
        raise ScenarioError(
            f"{where}: demonstration.capture: unknown mode "
            f"{demo.capture!r} (known: "
            f"{', '.join(repr(m) for m in CAPTURE_MODES)})"
        )
    if demo.capture == "markers":
        _validate_capture(scenario, where, names)
    for role in ("carried", "goal"):
        if scenario.task == "pick_and_place" and getattr(
                demo, role) not in names:
            raise ScenarioError(
                f"{where}: demonstration.{role}: no object named "
                f"{getattr(demo, role)!r} (objects: {names})"
            )
    if scenario.task == "pick_and_place" and demo.carried == demo.goal:
        raise ScenarioError(
            f"{where}: demonstration.goal: {demo.goal!r} is also the carried"
            f" object (demonstration.carried); the goal is where it is "
            f"placed")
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
            f" must exceed grasp.reach ({scenario.grasp.reach}), or every "
            f"grasp breaks at once")
    return scenario


def _validate_capture(scenario, where, names):
    """Checks the `capture` section (only when capture is markers)."""
    from drake_imitation.errors import ImitationError

    config = scenario.capture
    if scenario.task != "pick_and_place":
        raise ScenarioError(
            f"{where}: demonstration.capture: 'markers' is supported for "
            f"the pick_and_place task only, not {scenario.task!r}")
    try:
        from drake_imitation.core.capture.markers import get_dictionary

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
            f" (the camera must look somewhere)")
    if np.linalg.norm(np.cross(axis, camera.up)) < 1e-9 * np.linalg.norm(
            axis):
        raise ScenarioError(
            f"{where}: capture.camera.up: {list(camera.up)} is parallel to "
            f"the optical axis (target - position) or zero")
    ratio = camera.rate / scenario.demonstration.sample_rate
    if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
        raise ScenarioError(
            f"{where}: capture.camera.rate: {camera.rate} Hz must be a "
            f"multiple of demonstration.sample_rate "
            f"({scenario.demonstration.sample_rate} Hz), so that every "
            f"sample has a frame")
    for name in names:
        if name not in config.objects:
            raise ScenarioError(
                f"{where}: capture.objects: no markers for object {name!r} "
                f"(every object must be seen by the camera)")
    for name, markers in config.objects.items():
        field = f"capture.objects.{name}"
        if name not in names:
            raise ScenarioError(
                f"{where}: {field}: no such object (objects: {names})")
        if markers.top_length == 0 and markers.cuff_length == 0:
            raise ScenarioError(
                f"{where}: {field}: no marker (top_length and cuff_length "
                f"are both 0)")
        if markers.cuff_length > 0:
            _check_positive(markers.cuff_half_width, where,
                            f"{field}.cuff_half_width")


def _validate_obstacles(scenario, where):
    names = [o.name for o in scenario.reproduction.obstacles]
    for i, obstacle in enumerate(scenario.reproduction.obstacles):
        field = f"reproduction.obstacles[{i}]"
        if not obstacle.name or names.count(obstacle.name) > 1:
            raise ScenarioError(
                f"{where}: {field}.name: must be unique and non-empty, got "
                f"{obstacle.name!r}")
        sizes = {"box": 3, "sphere": 1}
        if obstacle.shape not in sizes:
            raise ScenarioError(
                f"{where}: {field}.shape: unknown shape {obstacle.shape!r} "
                f"(known: 'box', 'sphere')")
        _check_vector(obstacle.size, where, f"{field}.size",
                      sizes[obstacle.shape])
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
                what = ("the target" if name == demo.goal else "the object")
                raise ScenarioError(
                    f"{where}: {field}: overlaps {what} {name!r} at "
                    f"{list(at)}; the task cannot be done there")


def _validate_planner(reproduction, where):
    if reproduction.mode not in REPRODUCTION_MODES:
        raise ScenarioError(
            f"{where}: reproduction.mode: unknown mode {reproduction.mode!r}"
            f" (known: {', '.join(REPRODUCTION_MODES)})")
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
        np.linspace(0.0, 2.0 * place_height, 11), [0.0, 0.0, 1.0])
    offset = np.abs(axis - obstacle.position)
    if obstacle.shape == "sphere":
        gap = np.linalg.norm(offset, axis=1) - obstacle.size[0]
    else:
        gap = np.linalg.norm(np.maximum(
            offset - np.asarray(obstacle.size) / 2, 0.0), axis=1)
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


def _validate_whiteboard(scenario, where, base):
    config = scenario.whiteboard
    if scenario.objects:
        raise ScenarioError(
            f"{where}: objects: must be empty for the whiteboard task (its "
            f"objects are the four corner markers {list(CORNERS)})")
    if scenario.demonstration.placements or scenario.reproduction.placements:
        raise ScenarioError(
            f"{where}: placements: not used by the whiteboard task (the "
            f"corners come from whiteboard.demonstrated / reproduced)")
    file = resolve_model_file(config.corner_file, where,
                              "whiteboard.corner_file", base)
    scenario.objects = [SceneObject(name=n, file=file) for n in CORNERS]
    span = config.demonstrated
    _check_vector(span.center.low, where, "whiteboard.demonstrated.center.low")
    _check_vector(span.center.high, where,
                  "whiteboard.demonstrated.center.high")
    for key in ("width", "height"):
        value = getattr(span, key)
        if len(value) != 2 or not 0 < value[0] <= value[1]:
            raise ScenarioError(
                f"{where}: whiteboard.demonstrated.{key}: expected [low, "
                f"high] metres with 0 < low <= high, got {value!r}")
    reproduced_board(scenario, where)
