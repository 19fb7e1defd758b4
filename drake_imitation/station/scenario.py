"""Scenarios: what is demonstrated, learned and reproduced, from YAML.

A scenario is one plain dataclass tree loaded with Drake's
`yaml_load_typed`, so unknown fields and wrong types are rejected. The
static scene (table, anything welded) is Drake's own model directives.
Every field says its meaning and unit.
"""

import dataclasses

from pydrake.multibody.parsing import (
    ModelDirective,
)

from drake_imitation.core.planning.roadmap import PlannerSettings

TASKS = ("pick_and_place", "whiteboard")
CAPTURE_MODES = ("ground_truth", "markers", "video")
PERSON_MODES = ("kinematic", "dynamic")
REPRODUCTION_MODES = ("incremental", "global")
CORNERS = tuple(f"corner_{i}" for i in range(4))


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
    # The end effector's rotation, whose orientation is learned and
    # reproduced, relative to `end_effector_frame`: roll-pitch-yaw, degrees.
    # It maps this arm's hand onto the demonstrator's: [0, 90, 0] turns a
    # tool whose +z points down at a top grasp into the person's side grasp
    # (approach axis horizontal, x up).
    end_effector_rpy_deg: list[float] = _vec(0.0, 0.0, 0.0)
    # World position of the base frame, metres.
    base_position: list[float] = _vec(0.0, 0.0, 0.0)
    # World orientation of the base frame, roll-pitch-yaw in degrees.
    base_rpy_deg: list[float] = _vec(0.0, 0.0, 0.0)
    # Joint positions at the start, radians (one per joint).
    initial_positions: list[float] = dataclasses.field(default_factory=list)
    # Joint-level position control gains: N m / rad and N m s / rad.
    kp: float = 800.0
    kd: float = 60.0
    # Effort limit of the actuators added to joints the model gives none
    # (a URDF without <transmission>s takes each joint's <limit effort>
    # where it is positive; an MJCF joint without a <motor>), N m or N.
    effort_limit: float = 1000.0
    # The model's SRDF (as MoveIt uses): its disable_collisions pairs of
    # the arm's own links are filtered, and its passive joints are fixed
    # (see fixed_joints) ("" for none; a path relative to the scenario, or
    # package://).
    srdf: str = ""
    # Joints held at a position (rad, or m for a prismatic joint) and taken
    # out of the arm: welded there, without an actuator, and not among the
    # positions the controller commands (initial_positions leaves them
    # out). For fingers the task does not use, and passive joints; the
    # SRDF's <passive_joint>s are fixed at 0 unless named here.
    fixed_joints: dict[str, float] = dataclasses.field(default_factory=dict)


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
    # How demonstrations are captured: "ground_truth" (the simulated state),
    # "markers" (camera images -> marker tracker -> arm model; the camera
    # and markers are set in the scenario's `capture` section) or "video"
    # (a recorded video of a person wearing the marker rig, the scenario's
    # `video` section: nothing is simulated, num_demonstrations is the most
    # segments used and sample_rate their rate).
    capture: str = "ground_truth"
    # How the person performs: "kinematic" (the planned joints and the
    # grasp rule, no physics: the carried object moves with the hand, a
    # released one falls back to the height it started at) or "dynamic"
    # (a position-controlled arm in the simulated world, SAP contact, the
    # grasp's weld). Marker capture films the simulated world, so it is
    # always dynamic.
    person: str = "kinematic"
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
    objects: dict[str, ObjectMarkers] = dataclasses.field(default_factory=dict)
    # Demonstrator's hand: wrist centre to the end effector, metres.
    hand_length: float = 0.08
    # Frames from which the arm's segment lengths are calibrated.
    calibration_frames: int = 10
    # Folder for the generated marker meshes and textures ("" for a
    # temporary folder).
    cache_dir: str = ""


@dataclasses.dataclass
class VideoConfig:
    """Demonstrations from a video (`demonstration.capture: video`): what
    `drake-imitation capture` does, inside `simulate`. Paths are relative
    to the scenario file."""

    # The video (mp4, avi, ...; its `<video>.timestamps.csv` is read if it
    # exists) or a folder of images with a timestamps.csv.
    file: str = ""
    # Its camera file (OpenCV FileStorage or ROS camera_info YAML).
    camera: str = ""
    # The marker rig (YAML): its objects must be the scenario's, in order.
    rig: str = ""
    # The demonstrations' [start, end] spans in the video, seconds; empty:
    # cut where the hand rests.
    segments: list[list[float]] = dataclasses.field(default_factory=list)
    # The gripper signal: "derived" (from the objects' motion),
    # "annotations" (the `grasps` file of grasp and release times) or
    # "none".
    gripper: str = "derived"
    grasps: str = ""
    # A folder of the video's true demonstrations (`Demonstration` files
    # on the video's clock) to measure the capture against; "" for none.
    ground_truth: str = ""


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

    center: Box = dataclasses.field(
        default_factory=lambda: Box(
            low=[0.44, -0.08, 1.02], high=[0.48, -0.02, 1.08]
        )
    )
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
    """Alignment and kernel estimation (Sec. IV-B, IV-C)."""

    # Kernel window h, seconds (Eq. 7-9).
    bandwidth: float = 0.2
    # Align the demonstrations by DDTW first.
    align: bool = True
    # How the means and variances are estimated from the aligned samples:
    # "local_quadratic", the Parzen weights of Eq. 8 in a local parabola
    # (no lag and no curvature bias where the demonstrations still move at
    # their ends), "local_linear", in a local straight line (no lag), or
    # "parzen", the paper's Eq. 7-9 exactly.
    estimator: str = "local_quadratic"
    # Variance floors: m^2 for relations, rad^2 for joints.
    relation_variance_floor: float = 1e-5
    joint_variance_floor: float = 1e-4
    # Learn the end effector's orientation (absolute, and relative to each
    # object whose rotation was recorded) where the demonstrations have it.
    orientation: bool = True
    # Variance floor of the orientation tracks, rad^2 (per tangent axis).
    orientation_variance_floor: float = 1e-3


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
    smoothness_sigma, pin_radius, budget_s, seed) and their defaults are
    those of `core.planning.roadmap.PlannerSettings`, documented there;
    these are the scenario's own.
    """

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
    placements: dict[str, list[float]] = dataclasses.field(default_factory=dict)
    # Use the learned joint relation (only for a human-like imitator).
    joint_constraints: bool = True
    # Follow the learned orientation tracks (the angular rows of the
    # fusion), where the task model has any.
    orientation_constraints: bool = True
    # Damping lambda of the damped least squares (Eq. 12-13).
    damping: float = 0.1
    # Variance of the per-step stay-put prior per joint, rad^2.
    rest_variance: float = 1.0
    # The fastest the controller asks the end effector to move towards
    # where the relations want it, m/s (the orientation and the joints are
    # corrected in full meanwhile).
    max_speed: float = 2.0
    # The fastest it asks the end effector to turn towards each learned
    # orientation, rad/s.
    max_turn_rate: float = 3.0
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
    # The grasp breaks (the object is dropped) when the object is found
    # this far from where the grip holds it (the grip is a weld: only a
    # collision pushing it apart moves it), m.
    break_distance: float = 0.06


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
        default_factory=DemonstrationConfig
    )
    learning: LearningConfig = dataclasses.field(default_factory=LearningConfig)
    reproduction: ReproductionConfig = dataclasses.field(
        default_factory=ReproductionConfig
    )
    grasp: GraspConfig = dataclasses.field(default_factory=GraspConfig)
    whiteboard: WhiteboardConfig = dataclasses.field(
        default_factory=WhiteboardConfig
    )
    success: SuccessConfig = dataclasses.field(default_factory=SuccessConfig)
    # Camera and markers of `demonstration.capture: markers`.
    capture: CaptureConfig = dataclasses.field(default_factory=CaptureConfig)
    # The video of `demonstration.capture: video`.
    video: VideoConfig = dataclasses.field(default_factory=VideoConfig)
    # Time step of the discrete MultibodyPlant, seconds.
    time_step: float = 0.001
    # Where the scenario was read from (set by `load_scenario`).
    source_path: str = ""
