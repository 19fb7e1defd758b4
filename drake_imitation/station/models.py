"""The station's model helpers: where models live, and what adds them to a
plant.

Each function takes plain arguments (a plant, a scenario's config) and
knows nothing of the station's wiring: the arms (welded, their frames
checked, their actuators gained), the objects, the obstacles, the
whiteboard and the sponge, the static scene of model directives, and the
checks a scenario's models get when it loads (`check_arms`). Model files
resolve offline through `package://drake_imitation` (models/package.xml);
Drake's `package://drake_models` downloads at run time and is refused.
"""

import logging
import re
import xml.etree.ElementTree as ElementTree
from pathlib import Path

import numpy as np
from pydrake.common.eigen_geometry import AngleAxis
from pydrake.geometry import (
    Box,
    Sphere,
)
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.multibody.parsing import (
    LoadModelDirectives,
    ModelDirectives,
    PackageMap,
    Parser,
    ProcessModelDirectives,
)
from pydrake.multibody.plant import (
    AddMultibodyPlant,
    CoulombFriction,
    MultibodyPlant,
    MultibodyPlantConfig,
)
from pydrake.multibody.tree import (
    FixedOffsetFrame,
    SpatialInertia,
)
from pydrake.systems.framework import DiagramBuilder

from drake_imitation.errors import ScenarioError
from drake_imitation.station.srdf import (
    disabled_pairs,
    filter_pairs,
    passive_joints,
    self_contacts,
)
from drake_imitation.systems.collision_checking import ArmCollisionChecker
from drake_imitation.systems.plant_kinematics import PlantKinematics

MODELS_DIR = Path(__file__).resolve().parents[2] / "models"


PACKAGE_XML = MODELS_DIR / "package.xml"


def make_parser(plant):
    """A Parser that knows `package://drake_imitation`."""
    parser = Parser(plant)
    parser.package_map().AddPackageXml(str(PACKAGE_XML))
    parser.SetAutoRenaming(True)
    return parser


# An SDFormat file's references to other files: <uri> elements and
# `filename` attributes.
_SDF_REFERENCES = re.compile(r"<uri>\s*([^<]*?)\s*</uri>|filename\s*=")


def add_model_file(parser, file):
    """`parser.AddModels(file)`, an SDFormat file parsed from its text.

    Drake's SDFormat parser rebuilds SDFormat's whole element description
    (`sdf::init`) for every file it reads, about 30 ms, and not for a
    string (1-2 ms); a run builds a plant (or a controller plant) about
    thirty times. So an `.sdf` file whose every reference is a URL
    (`package://...`, `file://...`; none relative to the file, which a
    string cannot resolve) is read here and given to the parser as text:
    the same model. Any other file, and any file whose text the parser
    rejects, goes to `parser.AddModels(file)`, so an error names the file
    as before; a warning of the text's parse names the file too
    (`_NamedAs`).

    Returns:
        The added model instances.
    """
    path = Path(file)
    if path.suffix.lower() == ".sdf":
        try:
            text = path.read_text()
        except (OSError, UnicodeDecodeError):
            text = None
        if text is not None and all(
            m.group(1) is not None and "://" in m.group(1)
            for m in _SDF_REFERENCES.finditer(text)
        ):
            log = logging.getLogger("drake")
            named = _NamedAs(str(path))
            log.addFilter(named)
            try:
                return parser.AddModelsFromString(text, "sdf")
            except (RuntimeError, ValueError):
                # The file's own error, which names the file, from a plant
                # of its own (the failed parse may have added to this
                # one; the parser does not keep its plant alive).
                scratch = MultibodyPlant(0.0)
                make_parser(scratch).AddModels(file)
                raise
            finally:
                log.removeFilter(named)
    return parser.AddModels(file)


class _NamedAs(logging.Filter):
    """Names `path` in Drake's messages about a string it parses (which
    it calls `<literal-string>.sdf`)."""

    def __init__(self, path):
        super().__init__()
        self.path = path

    def filter(self, record):
        message = record.getMessage()
        if _LITERAL in message:
            record.msg, record.args = message.replace(_LITERAL, self.path), ()
        return True


_LITERAL = "<literal-string>.sdf"


def add_directives(plant, directives):
    """Adds the static scene of model directives; returns the parser.

    The directives are walked first (`directive_files`): one that includes
    itself would make Drake's parser recurse until it crashes.
    """
    directive_files(directives, "scenario")
    parser = make_parser(plant)
    try:
        ProcessModelDirectives(
            ModelDirectives(directives=directives), plant, parser
        )
    except (RuntimeError, ValueError) as e:
        raise ScenarioError(f"directives: cannot load: {e}") from None
    return parser


def arm_base_pose(arm_config):
    return RigidTransform(
        RollPitchYaw(np.radians(arm_config.base_rpy_deg)),
        np.asarray(arm_config.base_position, dtype=float),
    )


def add_arm(plant, arm_config, field):
    """Adds and welds an arm; checks its frames. Returns the instance."""
    parser = make_parser(plant)
    try:
        (arm,) = add_model_file(parser, arm_config.file)
    except (RuntimeError, ValueError) as e:
        raise ScenarioError(f"{field}.file: cannot load: {e}") from None
    for key in ("base_frame", "end_effector_frame"):
        name = getattr(arm_config, key)
        if not plant.HasFrameNamed(name, arm):
            raise ScenarioError(
                f"{field}.{key}: no frame {name!r} in model "
                f"{plant.GetModelInstanceName(arm)!r} ({arm_config.file})"
            )
    base = plant.GetFrameByName(arm_config.base_frame, arm)
    # A robot description often welds its base to the world itself (a URDF
    # link named "world"): the scenario's base pose replaces that weld.
    for index in plant.GetJointIndices(arm):
        joint = plant.get_joint(index)
        if (
            joint.parent_body().index() == plant.world_body().index()
            and joint.child_body().index() == base.body().index()
        ):
            plant.RemoveJoint(joint)
    try:
        plant.WeldFrames(plant.world_frame(), base, arm_base_pose(arm_config))
    except RuntimeError as e:
        raise ScenarioError(
            f"{field}.base_frame: cannot weld {arm_config.base_frame!r} to "
            f"the world: {e}"
        ) from None
    fix_joints(plant, arm, fixed_joint_positions(arm_config, field), field)
    add_missing_actuators(
        plant, arm, urdf_effort_limits(arm_config.file), arm_config.effort_limit
    )
    plant.AddFrame(
        FixedOffsetFrame(
            HAND_FRAME,
            plant.GetFrameByName(arm_config.end_effector_frame, arm),
            RigidTransform(
                RotationMatrix(
                    RollPitchYaw(np.radians(arm_config.end_effector_rpy_deg))
                )
            ),
        )
    )
    return arm


#: The frame `add_arm` adds on each arm: the end effector (`end_effector_
#: frame`) turned by `end_effector_rpy_deg`, whose origin is x_E and whose
#: rotation the orientation tracks learn and reproduce.
HAND_FRAME = "drake_imitation_end_effector"


def end_effector_frame(plant, arm):
    """The end-effector frame `add_arm` added to model instance `arm`."""
    return plant.GetFrameByName(HAND_FRAME, arm)


def fixed_joint_positions(arm_config, field):
    """The joints `add_arm` fixes, name -> position: the SRDF's passive
    joints at 0, then the scenario's `fixed_joints` (which win)."""
    passive = (
        passive_joints(arm_config.srdf, f"{field}.srdf")
        if arm_config.srdf
        else ()
    )
    return dict.fromkeys(passive, 0.0) | {
        name: float(q) for name, q in arm_config.fixed_joints.items()
    }


def fix_joints(plant, arm, positions, field):
    """Welds each named one-degree-of-freedom joint of `arm` at its
    position, with its actuator removed: the joint's frames on parent and
    child are welded by the joint's own transform there (a rotation about
    a revolute joint's axis, a shift along a prismatic joint's). Call
    after parsing and before `Finalize`.

    Args:
        positions: mapping joint name -> position, rad or m.
        field: The arm's scenario field, for messages.

    Raises:
        ScenarioError: naming `<field>.fixed_joints.<name>`: no such joint,
            not revolute or prismatic, or a position that is not finite or
            outside the joint's limits.
    """
    for name, position in positions.items():
        where = f"{field}.fixed_joints.{name}"
        if not plant.HasJointNamed(name, arm):
            raise ScenarioError(f"{where}: the arm has no joint {name!r}")
        joint = plant.GetJointByName(name, arm)
        kind = joint.type_name()
        if kind not in ("revolute", "prismatic"):
            raise ScenarioError(
                f"{where}: a {kind} joint cannot be fixed (revolute or "
                f"prismatic only)"
            )
        position = float(position)
        low = float(joint.position_lower_limits()[0])
        high = float(joint.position_upper_limits()[0])
        if not (np.isfinite(position) and low <= position <= high):
            raise ScenarioError(
                f"{where}: {position} is outside the joint's limits "
                f"[{low:.6g}, {high:.6g}]"
            )
        if kind == "revolute":
            pose = RigidTransform(
                RotationMatrix(AngleAxis(position, joint.revolute_axis()))
            )
        else:
            pose = RigidTransform(position * joint.translation_axis())
        # (every actuator: Drake lists them by model instance only after
        # Finalize)
        for index in plant.GetJointActuatorIndices():
            actuator = plant.get_joint_actuator(index)
            if actuator.joint().index() == joint.index():
                plant.RemoveJointActuator(actuator)
        parent, child = joint.frame_on_parent(), joint.frame_on_child()
        plant.RemoveJoint(joint)
        plant.WeldFrames(parent, child, pose)


def urdf_effort_limits(path):
    """Joint name -> the `<limit effort>` of a URDF file's joints (N m or
    N), where positive; {} for other formats. Drake's parser keeps a
    joint's effort only on the actuator of a `<transmission>`."""
    if not str(path).lower().endswith(".urdf"):
        return {}
    try:
        root = ElementTree.parse(path).getroot()
    except (OSError, ElementTree.ParseError):
        return {}  # the parser, which read it, has said what is wrong
    limits = {}
    for joint in root.iter("joint"):
        limit = joint.find("limit")
        try:
            effort = float(limit.get("effort", "0")) if limit is not None else 0
        except ValueError:
            continue
        if effort > 0 and joint.get("name"):
            limits[joint.get("name")] = effort
    return limits


def add_missing_actuators(plant, arm, model_limits, effort_limit):
    """Gives every joint of `arm` that moves and has no actuator one, for
    joint-level position control. Drake makes actuators only from a URDF's
    `<transmission>` elements, and robot descriptions often have none. The
    actuator's effort limit is the model's (`model_limits`, joint name ->
    N m or N: a URDF's `<limit effort>`), else the scenario's
    `effort_limit` (inf: none). Call after parsing and before
    `Finalize`."""
    actuated = {  # (by model instance, Drake lists them after Finalize)
        int(plant.get_joint_actuator(i).joint().index())
        for i in plant.GetJointActuatorIndices()
    }
    for index in plant.GetJointIndices(arm):
        joint = plant.get_joint(index)
        if joint.num_velocities() == 1 and int(index) not in actuated:
            plant.AddJointActuator(
                f"{joint.name()}_actuator",
                joint,
                float(model_limits.get(joint.name(), effort_limit)),
            )


def arm_joints(arm_config, field):
    """(name, lower, upper, velocity limit, effort limit) of each position
    of the arm, in position order, as the station will build it (effort
    from its actuator: the model's, or the scenario's where it had none)."""
    plant = MultibodyPlant(0.0)
    arm = add_arm(plant, arm_config, field)
    plant.Finalize()
    effort = {
        int(
            plant.get_joint_actuator(i).joint().index()
        ): plant.get_joint_actuator(i).effort_limit()
        for i in plant.GetJointActuatorIndices(arm)
    }
    rows = []
    joints = [plant.get_joint(i) for i in plant.GetJointIndices(arm)]
    for joint in sorted(joints, key=lambda j: j.position_start()):
        if joint.num_positions() != 1:
            continue
        rows.append(
            (
                joint.name(),
                float(joint.position_lower_limits()[0]),
                float(joint.position_upper_limits()[0]),
                float(joint.velocity_upper_limits()[0]),
                float(effort.get(int(joint.index()), np.inf)),
            )
        )
    return rows


def make_arm_kinematics(arm_config, field):
    """`PlantKinematics` of an arm alone (a controller plant)."""
    plant = MultibodyPlant(0.0)
    arm = add_arm(plant, arm_config, field)
    plant.Finalize()
    return PlantKinematics(plant, end_effector_frame(plant, arm))


def check_arms(scenario):
    """Checks every model of the scenario before any simulation is spent:
    the directives and the objects parse (each object a single body), the
    arms' frames exist, and their initial positions have the right length
    and lie within the joint limits.

    Raises:
        ScenarioError: naming the field.
    """
    plant = MultibodyPlant(0.0)
    parser = add_directives(plant, scenario.directives)
    for i, obj in enumerate(scenario.objects):
        field = f"objects[{i}].file"
        single_body(plant, add_object_model(parser, obj.file, field), field)
    for field in ("demonstrator", "imitator"):
        config = getattr(scenario, field)
        kinematics = make_arm_kinematics(config, field)
        q0 = initial_positions(config, kinematics.num_positions, field)
        low, high = (
            kinematics.position_lower_limits,
            kinematics.position_upper_limits,
        )
        outside = np.flatnonzero((q0 < low) | (q0 > high))
        if outside.size:
            j = int(outside[0])
            raise ScenarioError(
                f"{field}.initial_positions[{j}]: {q0[j]!r} rad is outside "
                f"the joint's limits [{low[j]:.4g}, {high[j]:.4g}]"
            )
        _check_no_self_contact(config, q0, field)


def _check_no_self_contact(arm_config, q0, field):
    """The arm alone, its SRDF's pairs filtered, at q0: no two of its own
    bodies may touch (Drake would simulate a contact of kilonewtons that
    holds joints still)."""
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlant(
        MultibodyPlantConfig(time_step=0.001), builder
    )
    arm = add_arm(plant, arm_config, field)
    plant.Finalize()
    if arm_config.srdf:
        pairs = disabled_pairs(arm_config.srdf, f"{field}.srdf")
        filter_pairs(plant, scene_graph, arm, pairs, f"{field}.srdf")
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    plant.SetPositions(plant.GetMyContextFromRoot(context), arm, q0)
    contacts = self_contacts(plant, scene_graph, arm, context)
    if contacts:
        a, b, d = min(contacts, key=lambda c: c[2])
        hint = (
            "its SRDF does not disable this pair"
            if arm_config.srdf
            else f"give the model's SRDF as {field}.srdf (robot descriptions "
            f"list such pairs there), or filter the pair"
        )
        raise ScenarioError(
            f"{field}.initial_positions: the arm's links {a!r} and {b!r} "
            f"are in contact ({-d * 1000:.1f} mm deep) at the initial pose; "
            f"{hint}"
        )


def initial_positions(arm_config, num_positions, field):
    q0 = np.asarray(arm_config.initial_positions, dtype=float)
    if q0.size == 0:
        return np.zeros(num_positions)
    if q0.shape != (num_positions,):
        raise ScenarioError(
            f"{field}.initial_positions: the arm has {num_positions} joints, "
            f"got {q0.size} values"
        )
    return q0


def add_object_model(parser, file, field):
    try:
        models = add_model_file(parser, file)
    except (RuntimeError, ValueError) as e:
        raise ScenarioError(f"{field}: cannot load {file}: {e}") from None
    if len(models) != 1:
        raise ScenarioError(
            f"{field}: {file} holds {len(models)} models; an object is one"
        )
    return models[0]


def add_obstacle(plant, config):
    """Adds a welded box or sphere obstacle; returns its GeometryId."""
    instance = plant.AddModelInstance(f"obstacle_{config.name}")
    inertia = SpatialInertia.SolidBoxWithMass(1.0, 0.1, 0.1, 0.1)
    body = plant.AddRigidBody(config.name, instance, inertia)
    plant.WeldFrames(
        plant.world_frame(),
        body.body_frame(),
        RigidTransform(np.asarray(config.position, float)),
    )
    shape = (
        Box(*config.size) if config.shape == "box" else Sphere(config.size[0])
    )
    geometry = plant.RegisterCollisionGeometry(
        body,
        RigidTransform(),
        shape,
        f"{config.name}_collision",
        CoulombFriction(0.5, 0.5),
    )
    plant.RegisterVisualGeometry(
        body,
        RigidTransform(),
        shape,
        f"{config.name}_visual",
        np.array([0.85, 0.2, 0.1, 0.7]),
    )
    return geometry


def arm_collision_checker(arm_config, obstacles, field="imitator", **settings):
    """An `ArmCollisionChecker` of a scenario's arm among `obstacles`
    (`ObstacleConfig`s); `settings` are the checker's keywords."""

    def arm_and_tool(plant):
        arm = add_arm(plant, arm_config, field)
        return arm, end_effector_frame(plant, arm)

    def obstacle_bodies(plant):
        for config in obstacles:
            add_obstacle(plant, config)
        return [plant.GetBodyByName(o.name) for o in obstacles]

    return ArmCollisionChecker(arm_and_tool, obstacle_bodies, **settings)


def add_board(plant, board):
    """Adds an upright whiteboard (welded, 1 cm thick behind its surface);
    returns its collision GeometryId."""
    from drake_imitation.core.tasks.whiteboard import NORMAL

    instance = plant.AddModelInstance("whiteboard")
    body = plant.AddRigidBody(
        "whiteboard",
        instance,
        SpatialInertia.SolidBoxWithMass(1.0, 0.01, 0.1, 0.1),
    )
    center = np.asarray(board.center) - 0.005 * NORMAL
    plant.WeldFrames(
        plant.world_frame(), body.body_frame(), RigidTransform(center)
    )
    shape = Box(0.01, board.width, board.height)
    plant.RegisterVisualGeometry(
        body,
        RigidTransform(),
        shape,
        "surface",
        np.array([0.97, 0.97, 0.97, 1.0]),
    )
    return plant.RegisterCollisionGeometry(
        body, RigidTransform(), shape, "surface", CoulombFriction(0.2, 0.2)
    )


def add_sponge(plant, tool_frame, radius):
    """A round sponge centred on the end effector; returns its GeometryId.

    A sphere, so that its footprint does not depend on how the wrist turns
    (only positions are learned)."""
    X_BT = tool_frame.GetFixedPoseInBodyFrame()
    body = tool_frame.body()
    plant.RegisterVisualGeometry(
        body, X_BT, Sphere(radius), "sponge", np.array([0.95, 0.8, 0.2, 1.0])
    )
    return plant.RegisterCollisionGeometry(
        body, X_BT, Sphere(radius), "sponge", CoulombFriction(0.2, 0.2)
    )


def single_body(plant, instance, field):
    bodies = plant.GetBodyIndices(instance)
    if len(bodies) != 1:
        raise ScenarioError(
            f"{field}: an object model must have exactly one body, "
            f"{plant.GetModelInstanceName(instance)!r} has {len(bodies)}"
        )
    return bodies


# How deep `add_directives` may nest.
MAX_DIRECTIVE_DEPTH = 16


def _package_map():
    package_map = PackageMap.MakeEmpty()
    package_map.AddPackageXml(str(PACKAGE_XML))
    return package_map


def resolve_model_file(file, where, field, base=None):
    """Returns an absolute path for a model file named in a scenario."""
    base = Path.cwd() if base is None else Path(base)
    if file.startswith("package://"):
        package, _, rest = file[len("package://") :].partition("/")
        if package == "drake_models":
            raise ScenarioError(
                f"{where}: {field}: {file!r}: Drake downloads "
                f"package://drake_models at run time, which does not work "
                f"offline; use a model under models/ "
                f"(package://drake_imitation/...)"
            )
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
    # The packages the station's parser knows: drake's own and ours.
    package_map = make_parser(MultibodyPlant(0.0)).package_map()
    for i, directive in enumerate(directives):
        name = f"{field}[{i}]"
        for kind in ("add_model", "add_directives"):
            item = getattr(directive, kind)
            if item is None:
                continue
            if item.file.startswith("package://drake_models/"):
                raise ScenarioError(
                    f"{where}: {name}.{kind}.file: {item.file!r}: Drake "
                    f"downloads package://drake_models at run time, which "
                    f"does not work offline; use a model under models/"
                )
            try:
                path = str(Path(package_map.ResolveUrl(item.file)).resolve())
            except RuntimeError as e:
                raise ScenarioError(
                    f"{where}: {name}.{kind}.file: {item.file!r}: "
                    f"{str(e).removeprefix('error: ')}"
                ) from None
            if not Path(path).is_file():
                raise ScenarioError(
                    f"{where}: {name}.{kind}.file: {item.file!r} not found"
                )
            files.append(path)
            if kind == "add_model":
                continue
            if path in _stack or len(_stack) >= MAX_DIRECTIVE_DEPTH:
                chain = " -> ".join((*_stack, path))
                raise ScenarioError(
                    f"{where}: {name}.add_directives.file: {item.file!r} "
                    f"includes itself ({chain})"
                    if path in _stack
                    else f"{where}: {name}.add_directives: nested more than "
                    f"{MAX_DIRECTIVE_DEPTH} deep ({chain})"
                )
            try:
                included = LoadModelDirectives(path).directives
            except RuntimeError as e:
                raise ScenarioError(
                    f"{where}: {name}.add_directives.file: {path}: cannot "
                    f"load: {e}"
                ) from None
            files += directive_files(included, where, path, (*_stack, path))
    return files


def scenario_inputs(scenario):
    """Every file a run of a loaded `scenario` reads: the scenario file
    itself, the arms' and objects' models (the whiteboard's corner markers
    among them) and the directives' files (an output folder must not hold
    any of them)."""
    files = (
        [scenario.source_path] if Path(scenario.source_path).is_file() else []
    )
    for arm in (scenario.demonstrator, scenario.imitator):
        files += [arm.file] + ([arm.srdf] if arm.srdf else [])
    files += [o.file for o in scenario.objects]
    if scenario.demonstration.capture == "video":
        video = scenario.video
        files += [
            f for f in (video.file, video.camera, video.rig, video.grasps) if f
        ]
        sidecar = Path(video.file + ".timestamps.csv")
        files += [str(sidecar)] if sidecar.is_file() else []
        if video.ground_truth:
            files.append(video.ground_truth)
    return files + directive_files(scenario.directives, scenario.source_path)
