"""Marker-based demonstration capture in Drake (Sec. IV-A).

What a real motion-capture rig would do, in simulation: fiducial markers
rendered on the demonstrator's arm segments and on the objects, a camera
(`RgbdSensor` + `RenderEngineVtk`) with optional noise, blur and dropped
frames, the `MarkerTracker` that turns images into marker, compound and
Kalman-filtered poses, and the `MarkerRecorder` that turns those into a
`Demonstration` through the anthropomorphic arm model, logging the ground
truth beside it.

Wiring into a world (see `add_marker_capture` for all of it at once):

1. Before `plant.Finalize()`: `mounts = add_markers_to_plant(plant,
   marker_set, model_instances)` (marker visuals on the bodies).
2. After it: `camera = add_camera(builder, scene_graph, CameraConfig())`.
3. `tracker = builder.AddSystem(MarkerTracker(marker_set, camera))`,
   connect `camera.image_output` -> tracker `color_image`.
4. `MarkerRecorder`: connect the tracker's outputs, the commander's
   `gripper_command`, and for ground truth the arm's positions, the
   objects' positions and `plant.get_body_poses_output_port()`.

Rendering note (measured, tests/test_markers.py): Drake 1.51's
RenderEngineVtk draws the scene half a pixel up and to the left of the
projection by `CameraInfo`'s intrinsics in OpenCV's pixel-centre convention
(`CameraInfo` puts cx at (W - 1) / 2; the image behaves as if it were at
W / 2 - 1). `Camera.camera_matrix` is the matrix that matches the images
(the simulated camera's "calibration"); `RENDER_PIXEL_OFFSET` is that
shift.
"""

import dataclasses
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.geometry import (
    ClippingRange,
    ColorRenderCamera,
    DepthRange,
    DepthRenderCamera,
    GeometryInstance,
    IllustrationProperties,
    MakeRenderEngineVtk,
    Mesh,
    PerceptionProperties,
    RenderCameraCore,
    RenderEngineVtkParams,
    SceneGraph,
)
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.framework import LeafSystem
from pydrake.systems.sensors import CameraInfo, ImageRgba8U, RgbdSensor

from drake_imitation.core.capture.arm_model import ArmModel
from drake_imitation.core.capture.compounds import (
    MarkerCompound,
    MarkerObservation,
    assign_observations,
    cuff_compound,
    fit_compound_pose,
    fuse_compound,
    invert,
    marker_owners,
    rotation_angle,
    slerp,
    transform,
)
from drake_imitation.core.capture.kalman import PositionKalmanFilter, rts_smooth
from drake_imitation.core.capture.markers import (
    MarkerDetector,
    get_dictionary,
    marker_texture,
    texture_cells,
)
from drake_imitation.core.demonstration import Demonstration
from drake_imitation.errors import ImitationError, ScenarioError

#: Shift (pixels, both axes) of RenderEngineVtk's images against CameraInfo.
RENDER_PIXEL_OFFSET = 0.5
#: Default marker dictionary (the issue: a 4x4 ArUco dictionary).
DEFAULT_DICTIONARY = "DICT_4X4_50"
#: Texture pixels per marker cell.
TEXTURE_PIXELS_PER_CELL = 16
#: Thickness (m) of a marker plate.
PLATE_THICKNESS = 0.002
#: How long (s) a compound's last pose helps to resolve IPPE's ambiguity.
HISTORY_S = 1.0
#: Reprojection error (px) by which the other IPPE pose may be worse.
AMBIGUITY_PX = 0.5
#: RMS reprojection error (px) of a compound fit above which one of its
#: markers is taken for an outlier (well-seen fits: 0.05-0.3 px).
OUTLIER_PX = 0.8
#: Rotation (rad) of a body between frames that counts as one standard
#: deviation when a fit is chosen by its continuity with the track (over
#: k frames: sqrt(k) times it, a random walk of the angular velocity).
TURN_PER_FRAME = 0.3
#: Frames of a joint point kept (`MarkerTracker` joints), and needed before
#: it is used; its play (m, standard deviation).
JOINT_SAMPLES = 300
JOINT_MIN_SAMPLES = 10
JOINT_PLAY_M = 0.004
#: RMS reprojection error (px) of the best fit above which a compound's
#: markers are not used at all in that frame.
REJECT_PX = 2.0
#: Kalman q (m^2/s^3) and initial velocity spread (m/s) of static compounds.
STATIC_PSD = 1e-10
STATIC_VELOCITY_STD = 1e-6


# ------------------------------------------------------------- the markers


@dataclasses.dataclass
class MarkerSet:
    """Which markers exist, where they are fixed, what they track.

    Attributes:
        dictionary: Aruco dictionary name of every marker.
        compounds: mapping compound name -> `MarkerCompound` (its X_SM are
            in the frame of `bodies[name]`).
        bodies: mapping compound name -> (model instance name or None, body
            name) of the body it is fixed to.
    """

    dictionary: str
    compounds: dict
    bodies: dict

    def __post_init__(self):
        get_dictionary(self.dictionary)
        marker_owners(self.compounds.values())  # no id twice
        size = get_dictionary(self.dictionary).bytesList.shape[0]
        for c in self.compounds.values():
            for i in c.ids:
                if not 0 <= i < size:
                    raise ScenarioError(
                        f"marker id {i} of compound {c.name!r} is not in "
                        f"{self.dictionary} (ids 0..{size - 1})")
        missing = set(self.compounds) - set(self.bodies)
        if missing:
            raise ScenarioError(
                f"marker compounds {sorted(missing)} name no body")

    @property
    def lengths(self):
        """mapping marker id -> side of its black square (m)."""
        return {i: L for c in self.compounds.values()
                for i, L in c.lengths.items()}

    @property
    def owners(self):
        """mapping marker id -> compound name."""
        return marker_owners(self.compounds.values())


def arm_compounds(model_instance=None, *, first_id=0):
    """The paper's three cuffs of 4 markers on models/human_arm.sdf.

    Upper arm: ids first_id..+3, 8 cm markers 0.20 m below the shoulder;
    forearm: +4..+7, 7 cm markers 0.17 m below the elbow; hand: +8..+11,
    6 cm markers 0.03 m below the wrist. Each on 4 orthogonal faces around
    the segment axis, outside the segment's surface and far enough from it
    that neighbouring plates (marker plus quiet zone) do not intersect.

    Args:
        model_instance: Name of the arm's model instance (None: the body
            name alone must be unique in the plant).
        first_id: First marker id.

    Returns:
        (mapping name -> `MarkerCompound`, mapping name -> body).
    """
    spec = {
        "upper_arm": (0.056, 0.20, 0.08),
        "forearm": (0.050, 0.17, 0.07),
        "hand": (0.056, 0.03, 0.06),
    }
    compounds, bodies = {}, {}
    for k, (name, (half, offset, length)) in enumerate(spec.items()):
        ids = range(first_id + 4 * k, first_id + 4 * k + 4)
        compounds[name] = cuff_compound(
            name, ids, half_width=half, axial_offset=offset,
            marker_length=length)
        bodies[name] = (model_instance, name)
    return compounds, bodies


def top_marker_compound(name, marker_id, *, height, marker_length):
    """One marker lying face up on top of an object, its centre `height`
    (m) above the body origin (the cup: 0.05; the target pad: 0.002)."""
    X = transform(p=[0.0, 0.0, height + 0.5 * PLATE_THICKNESS])
    return MarkerCompound(name, {int(marker_id): X},
                          {int(marker_id): float(marker_length)})


def _write_marker_mesh(folder, dictionary, marker_id, length):
    """Writes a textured thin plate (.obj, .mtl, .png); returns the .obj.

    The plate's front face (+z of M) carries the marker with its quiet
    zone; every other face samples the white quiet zone.
    """
    inner, total = texture_cells(dictionary)
    image = marker_texture(dictionary, marker_id,
                           total * TEXTURE_PIXELS_PER_CELL)
    stem = f"{dictionary}_{marker_id}_{int(round(length * 1e5))}"
    png, mtl, obj = (folder / f"{stem}.{x}" for x in ("png", "mtl", "obj"))
    if obj.exists():
        return obj
    cv2.imwrite(str(png), image)
    mtl.write_text(
        f"newmtl marker\nKa 1 1 1\nKd 1 1 1\nKs 0 0 0\nd 1\nillum 1\n"
        f"map_Kd {png.name}\n")
    h = 0.5 * length * total / inner
    t = PLATE_THICKNESS
    v = [(-h, -h, 0), (h, -h, 0), (h, h, 0), (-h, h, 0),
         (-h, -h, -t), (h, -h, -t), (h, h, -t), (-h, h, -t)]
    white = 0.5 / total  # inside the quiet zone
    lines = [f"mtllib {mtl.name}", "usemtl marker"]
    lines += [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in v]
    lines += ["vt 0 0", "vt 1 0", "vt 1 1", "vt 0 1", f"vt {white} {white}"]
    lines += ["vn 0 0 1", "vn 0 0 -1", "vn 1 0 0", "vn -1 0 0", "vn 0 1 0",
              "vn 0 -1 0"]
    lines.append("f 1/1/1 2/2/1 3/3/1 4/4/1")
    faces = [((8, 7, 6, 5), 2), ((2, 6, 7, 3), 3), ((1, 4, 8, 5), 4),
             ((4, 3, 7, 8), 5), ((1, 5, 6, 2), 6)]
    for f, n in faces:
        lines.append("f " + " ".join(f"{i}/5/{n}" for i in f))
    tmp = obj.with_suffix(".obj.tmp")
    tmp.write_text("\n".join(lines) + "\n")
    tmp.replace(obj)
    return obj


def marker_cache_dir(folder=None):
    """The folder for marker textures: `folder` (created) or a new
    temporary one (kept for the process's lifetime)."""
    if folder is None:
        return Path(tempfile.mkdtemp(prefix="drake_imitation_markers_"))
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    return folder


def add_markers_to_plant(plant, marker_set, cache_dir=None):
    """Registers every marker as a textured visual on its body.

    Call before `plant.Finalize()`. Each marker is a thin plate (.obj with
    a .mtl naming the marker's .png), with illustration properties
    (Meshcat) and perception properties (cameras).

    Args:
        plant: The MultibodyPlant (not finalized), with a SceneGraph.
        marker_set: The `MarkerSet`.
        cache_dir: Folder for the generated meshes and textures (created);
            None for a temporary folder.

    Returns:
        mapping marker id -> (BodyIndex, (4, 4) X_BM): where each marker is,
        for the ground truth (`true_marker_poses`).

    Raises:
        ScenarioError: A compound names a body the plant does not have.
    """
    folder = marker_cache_dir(cache_dir)
    mounts = {}
    for name, compound in marker_set.compounds.items():
        instance_name, body_name = marker_set.bodies[name]
        try:
            if instance_name is None:
                body = plant.GetBodyByName(body_name)
            else:
                body = plant.GetBodyByName(
                    body_name, plant.GetModelInstanceByName(instance_name))
        except RuntimeError as e:
            raise ScenarioError(
                f"marker compound {name!r}: no body {body_name!r}"
                f"{'' if instance_name is None else ' in ' + instance_name}"
                f": {e}") from None
        for marker_id in compound.ids:
            X_BM = np.asarray(compound.X_SM[marker_id], dtype=float)
            obj = _write_marker_mesh(
                folder, marker_set.dictionary, marker_id,
                compound.lengths[marker_id])
            gi = GeometryInstance(
                RigidTransform(X_BM), Mesh(str(obj)),
                f"marker_{marker_set.dictionary}_{marker_id}")
            gi.set_illustration_properties(IllustrationProperties())
            gi.set_perception_properties(PerceptionProperties())
            plant.RegisterVisualGeometry(body, gi)
            mounts[marker_id] = (body.index(), X_BM)
    return mounts


def true_marker_poses(body_poses, mounts):
    """mapping id -> (4, 4) X_WM from the plant's `body_poses` output."""
    return {i: body_poses[int(b)].GetAsMatrix4() @ X_BM
            for i, (b, X_BM) in mounts.items()}


# -------------------------------------------------------------- the camera


@dataclasses.dataclass
class CameraConfig:
    """A camera looking at the scene.

    Attributes:
        position: (3,) camera centre in the world (m).
        target: (3,) point the optical axis passes through (m).
        up: (3,) world direction that appears up in the image.
        width, height: Resolution (pixels).
        fov_y: Vertical field of view (rad), used if `focal` is None.
        focal: (fx, fy) in pixels, or None.
        center: (cx, cy) in pixels (OpenCV convention), or None for the
            image centre.
        rate: Frames per second.
        noise_sigma: Standard deviation of Gaussian pixel noise (grey
            levels of 0..255), 0 for none.
        blur_sigma: Standard deviation (pixels) of a Gaussian blur, 0 for
            none.
        drop_probability: Chance that a frame is lost.
        seed: Seed of the noise and the drops.
        renderer: Name of the SceneGraph renderer (added if missing).
        near, far: Clipping range (m).
    """

    position: tuple = (1.3, -1.0, 1.5)
    target: tuple = (0.25, -0.05, 0.95)
    up: tuple = (0.0, 0.0, 1.0)
    width: int = 640
    height: int = 480
    fov_y: float = np.radians(35.0)
    focal: tuple = None
    center: tuple = None
    rate: float = 30.0
    noise_sigma: float = 0.0
    blur_sigma: float = 0.0
    drop_probability: float = 0.0
    seed: int = 0
    renderer: str = "marker_camera_vtk"
    near: float = 0.05
    far: float = 10.0

    def __post_init__(self):
        if self.width < 16 or self.height < 16:
            raise ScenarioError(
                f"camera resolution {self.width}x{self.height} is too small")
        if not self.rate > 0:
            raise ScenarioError(f"camera rate must be > 0, got {self.rate}")
        if not 0 <= self.drop_probability < 1:
            raise ScenarioError(
                "camera drop_probability must be in [0, 1), got "
                f"{self.drop_probability}")
        if self.noise_sigma < 0 or self.blur_sigma < 0:
            raise ScenarioError("camera noise and blur must be >= 0")


def look_at(position, target, up=(0.0, 0.0, 1.0)):
    """(4, 4) X_WC of a camera at `position` looking at `target` (OpenCV
    camera frame: z forward, x right, y down)."""
    p = np.asarray(position, dtype=float)
    z = np.asarray(target, dtype=float) - p
    if np.linalg.norm(z) < 1e-9:
        raise ScenarioError("camera target equals its position")
    z /= np.linalg.norm(z)
    x = np.cross(z, np.asarray(up, dtype=float))
    if np.linalg.norm(x) < 1e-9:
        raise ScenarioError("camera 'up' is parallel to the optical axis")
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    return transform(np.column_stack([x, y, z]), p)


def camera_info(config):
    """The `CameraInfo` of a `CameraConfig`."""
    if config.focal is None:
        if config.center is not None:
            fy = 0.5 * config.height / np.tan(0.5 * config.fov_y)
            return CameraInfo(config.width, config.height, fy, fy,
                              *config.center)
        return CameraInfo(config.width, config.height, config.fov_y)
    cx, cy = (config.center if config.center is not None else (
        config.width / 2 - 0.5, config.height / 2 - 0.5))
    return CameraInfo(config.width, config.height, *config.focal, cx, cy)


@dataclasses.dataclass
class Camera:
    """A camera added by `add_camera`.

    Attributes:
        sensor: The RgbdSensor.
        imperfections: The `CameraImperfections` system after it.
        image_output: Output port of the (imperfect) colour image.
        camera_matrix: (3, 3) K matching the rendered images (OpenCV).
        dist_coeffs: (5,) zeros (the renderer has no lens distortion).
        X_WC: (4, 4) pose of the camera frame in the world.
        config: The `CameraConfig`.
    """

    sensor: object
    imperfections: object
    image_output: object
    camera_matrix: np.ndarray
    dist_coeffs: np.ndarray
    X_WC: np.ndarray
    config: CameraConfig


def rendered_camera_matrix(info):
    """(3, 3) K of images rendered by RenderEngineVtk for `info`."""
    K = np.array(info.intrinsic_matrix(), dtype=float)
    K[0, 2] -= RENDER_PIXEL_OFFSET
    K[1, 2] -= RENDER_PIXEL_OFFSET
    return K


class CameraImperfections(LeafSystem):
    """Pixel noise, blur and dropped frames after a camera.

    Stateless: frame k = round(t * rate) draws its noise and its drop from
    a generator seeded with (seed, k), so every evaluation of one frame
    gives the same image. A dropped frame is an image with no pixels
    (0 x 0): "nothing arrived".

    .. pydrake_system::

        name: CameraImperfections
        input_ports:
        - color_image
        output_ports:
        - color_image

    Args:
        config: The `CameraConfig` (noise_sigma, blur_sigma,
            drop_probability, seed, rate).
    """

    def __init__(self, config):
        LeafSystem.__init__(self)
        self._config = config
        model = AbstractValue.Make(ImageRgba8U(config.width, config.height))
        self._input = self.DeclareAbstractInputPort("color_image", model)
        self.DeclareAbstractOutputPort(
            "color_image", lambda: AbstractValue.Make(ImageRgba8U(0, 0)),
            self._Calc)

    def _Calc(self, context, output):
        c = self._config
        frame = int(round(context.get_time() * c.rate))
        rng = np.random.default_rng([c.seed, frame])
        if c.drop_probability > 0 and rng.random() < c.drop_probability:
            output.set_value(ImageRgba8U(0, 0))
            return
        image = self._input.Eval(context)
        if c.noise_sigma <= 0 and c.blur_sigma <= 0:
            output.set_value(image)
            return
        rgb = np.array(image.data[:, :, :3], dtype=np.float32)
        if c.blur_sigma > 0:
            rgb = cv2.GaussianBlur(rgb, (0, 0), c.blur_sigma)
        if c.noise_sigma > 0:
            rgb += rng.normal(0.0, c.noise_sigma, rgb.shape).astype(
                np.float32)
        out = ImageRgba8U(image.width(), image.height())
        out.mutable_data[:, :, :3] = np.clip(rgb + 0.5, 0, 255).astype(
            np.uint8)
        out.mutable_data[:, :, 3] = 255
        output.set_value(out)


def add_camera(builder, scene_graph, config=None):
    """Adds a colour camera with RenderEngineVtk and its imperfections.

    Call after the plant is finalized (its geometry registered). Adds the
    renderer `config.renderer` to the SceneGraph if it has none of that
    name (VTK renders headless, no display needed).

    Args:
        builder: The DiagramBuilder holding `scene_graph`.
        scene_graph: The SceneGraph.
        config: A `CameraConfig` (defaults: 640x480, 35 deg, 30 Hz, about
            1.5 m from the arm and the table's workspace).

    Returns:
        A `Camera`; connect `camera.image_output` to a tracker.
    """
    config = CameraConfig() if config is None else config
    if not scene_graph.HasRenderer(config.renderer):
        scene_graph.AddRenderer(
            config.renderer, MakeRenderEngineVtk(RenderEngineVtkParams()))
    info = camera_info(config)
    X_WC = look_at(config.position, config.target, config.up)
    core = RenderCameraCore(
        config.renderer, info, ClippingRange(config.near, config.far),
        RigidTransform())
    sensor = builder.AddNamedSystem("marker_camera", RgbdSensor(
        SceneGraph.world_frame_id(), RigidTransform(X_WC),
        ColorRenderCamera(core, False),
        DepthRenderCamera(core, DepthRange(config.near * 1.01,
                                           config.far * 0.99))))
    builder.Connect(scene_graph.get_query_output_port(),
                    sensor.query_object_input_port())
    imperfect = builder.AddNamedSystem(
        "marker_camera_imperfections", CameraImperfections(config))
    builder.Connect(sensor.color_image_output_port(),
                    imperfect.get_input_port())
    return Camera(
        sensor=sensor, imperfections=imperfect,
        image_output=imperfect.get_output_port(),
        camera_matrix=rendered_camera_matrix(info), dist_coeffs=np.zeros(5),
        X_WC=X_WC, config=config)


# ------------------------------------------------------------- the tracker


@dataclasses.dataclass
class MarkerEstimate:
    """One marker in one frame (`marker_poses` output).

    Attributes:
        X_WM: (4, 4) marker pose in the world (m): X_WS X_SM of its
            compound's tracked pose (its corners fitted together with the
            compound's other seen markers), or its own if not used.
        visibility: Degree of visibility in [0, 1].
        covariance: (6, 6) of (rotation, translation) in the world frame,
            of the marker's own pose estimate.
        X_WM_single: (4, 4) the pose from this marker's corners alone.
        used: Whether the compound fusion used it (visibility above the
            tracker's `min_visibility`).
    """

    X_WM: np.ndarray
    visibility: float
    covariance: np.ndarray
    X_WM_single: np.ndarray = None
    used: bool = True


@dataclasses.dataclass
class TrackedCompound:
    """A compound's state (`compound_poses` output).

    Attributes:
        X_WS: (4, 4) last measured pose (its rotation is held while the
            compound is lost), or None before the first sighting.
        visibility: Summed visibility in the last frame (0 if not seen).
        covariance: (6, 6) of the last measurement (world frame), or None.
        seen: Whether the last frame showed it.
        position: (3,) Kalman-filtered position of the body origin (m).
        position_covariance: (3, 3) its covariance (m^2).
        frames: Frames processed (dropped ones included).
        frames_lost: Frames in which it was not seen.
        marker_ids: Markers used in the last frame.
        measurement: (time s, position (3,) m, covariance (3, 3) m^2) of
            the position measurement the Kalman filter took in the last
            frame that had one: the markers' fit (fused with the joint
            prediction where the compound is a `joints` child) or, while
            hidden, the joint prediction alone; or None.
    """

    X_WS: np.ndarray
    visibility: float
    covariance: np.ndarray
    seen: bool
    position: np.ndarray
    position_covariance: np.ndarray
    frames: int
    frames_lost: int
    marker_ids: tuple
    measurement: tuple = None

    @property
    def initialized(self):
        """Whether the compound has been seen at least once."""
        return self.X_WS is not None


class _TrackerState:
    """The tracker's abstract state (copied by Drake as a whole)."""

    def __init__(self, names):
        self.filters = {n: PositionKalmanFilter() for n in names}
        self.compounds = {}
        self.markers = {}
        self.last_time = None
        self.joints = {}  # child compound -> recent joint points in parent
        self.stats = dict(frames=0, frames_dropped=0, unknown_markers=0,
                          frame_time=None, processing_s=0.0)

    def __deepcopy__(self, memo):
        import copy
        new = _TrackerState.__new__(_TrackerState)
        new.filters = {n: copy.copy(f) for n, f in self.filters.items()}
        for f in new.filters.values():
            f.x, f.P = f.x.copy(), f.P.copy()
        new.compounds = dict(self.compounds)
        new.markers = dict(self.markers)
        new.last_time = self.last_time
        new.stats = dict(self.stats)
        new.joints = {n: list(v) for n, v in self.joints.items()}
        return new


class MarkerTracker(LeafSystem):
    """Markers, compounds and filtered positions from camera images.

    Every 1 / rate seconds: detect the markers (`MarkerDetector`), put each
    seen marker into the world (X_WM = X_WC X_CM, covariances rotated
    alike), fuse each compound's markers by visibility
    (`fuse_compound`), fit the compound's pose to the corners of all its
    used markers from there (`fit_compound_pose`, `_fit`: outlier markers,
    IPPE's ambiguity), fuse a `joints` child's position with the joint
    point its parent predicts, and run each compound's constant-velocity
    Kalman filter (prediction every frame, update when measured). A frame
    with no pixels (a dropped frame) is a prediction only. A marker id of
    no compound is ignored and counted (`tracking_stats`).

    .. pydrake_system::

        name: MarkerTracker
        input_ports:
        - color_image
        output_ports:
        - marker_poses
        - compound_poses
        - filtered_positions
        - tracking_stats

    - color_image: ImageRgba8U.
    - marker_poses: dict id -> `MarkerEstimate` of the last frame (X_WM
      from its compound's fit; X_WM_single from its own corners; `used`
      False for markers too poorly seen to be fused).
    - compound_poses: dict name -> `TrackedCompound`.
    - filtered_positions: dict name -> ((3,) position m, (3, 3) covariance
      m^2) of the Kalman filters (zeros and a unit covariance before the
      first sighting).
    - tracking_stats: dict with frames, frames_dropped, unknown_markers
      (detections of ids of no compound), frame_time (s, of the last
      frame) and processing_s (total time spent on images).

    Args:
        marker_set: The `MarkerSet`.
        camera_matrix: (3, 3) K of the images (`Camera.camera_matrix`).
        X_WC: (4, 4) camera pose in the world.
        rate: Frames per second (the camera's).
        dist_coeffs: Distortion coefficients or None.
        image_size: (width, height) of the images, for the input's model.
        acceleration_psd: q of the Kalman filters (m^2/s^3).
        min_visibility: Markers below it are not fused.
        sigma_px: Corner noise (pixels) for the marker covariances.
        position_floor_m: Standard deviation (m) added to every measured
            position's covariance (unmodelled errors).
        static_compounds: Compounds known not to move (welded objects):
            their filters are constant-position (q and the initial velocity
            spread near zero), so that they average every sighting and
            hold still while hidden instead of drifting on a velocity
            estimated from noise.
        joints: mapping child compound -> parent compound whose body
            origins are joint centres of a chain (the arm: forearm ->
            upper_arm, hand -> forearm): the child's origin is a fixed
            point of the parent's body. The tracker learns that point (the
            median over the last `JOINT_SAMPLES` frames that saw both) and
            uses it as a prior when it chooses between a single marker's
            two poses (`_fit`): the mirrored pose of a hand marker puts the
            wrist 10 cm off the forearm's end.
    """

    def __init__(self, marker_set, camera_matrix, X_WC, rate, *,
                 dist_coeffs=None, image_size=(640, 480),
                 acceleration_psd=0.5, min_visibility=0.05, sigma_px=0.3,
                 position_floor_m=0.002, static_compounds=(), joints=None):
        LeafSystem.__init__(self)
        self._set = marker_set
        self._joints = dict(joints or {})
        for child, parent in self._joints.items():
            if child not in marker_set.compounds or \
                    parent not in marker_set.compounds:
                raise ImitationError(
                    f"MarkerTracker: joint {child!r} -> {parent!r} names a "
                    f"compound not in the marker set "
                    f"({sorted(marker_set.compounds)})")
        self._K = np.asarray(camera_matrix, dtype=float)
        self._D = None if dist_coeffs is None else np.asarray(dist_coeffs)
        self._X_WC = np.asarray(X_WC, dtype=float)
        self._rate = float(rate)
        self._owners = marker_set.owners
        self._lengths = marker_set.lengths
        self._detector = MarkerDetector(
            marker_set.dictionary, sigma_px=sigma_px)
        self._min_visibility = float(min_visibility)
        self._floor = float(position_floor_m) ** 2 * np.eye(3)
        self._names = list(marker_set.compounds)
        self._q = float(acceleration_psd)
        self._input = self.DeclareAbstractInputPort(
            "color_image", AbstractValue.Make(ImageRgba8U(*image_size)))
        state = _TrackerState(self._names)
        static = set(static_compounds)
        unknown = static - set(self._names)
        if unknown:
            raise ImitationError(
                f"MarkerTracker: static compounds {sorted(unknown)} are not "
                f"in the marker set ({self._names})")
        for n, f in state.filters.items():
            f.q = STATIC_PSD if n in static else self._q
            if n in static:
                f.initial_velocity_std = STATIC_VELOCITY_STD
        self._state = self.DeclareAbstractState(AbstractValue.Make(state))
        self.DeclarePeriodicUnrestrictedUpdateEvent(
            1.0 / self._rate, 0.0, self._Update)
        self.DeclareForcedUnrestrictedUpdateEvent(self._Update)
        deps = {self.abstract_state_ticket(self._state)}
        self.DeclareAbstractOutputPort(
            "marker_poses", lambda: AbstractValue.Make({}),
            lambda c, o: o.set_value(dict(self._get(c).markers)),
            prerequisites_of_calc=deps)
        self.DeclareAbstractOutputPort(
            "compound_poses", lambda: AbstractValue.Make({}),
            self._CalcCompounds, prerequisites_of_calc=deps)
        self.DeclareAbstractOutputPort(
            "filtered_positions", lambda: AbstractValue.Make({}),
            self._CalcFiltered, prerequisites_of_calc=deps)
        self.DeclareAbstractOutputPort(
            "tracking_stats", lambda: AbstractValue.Make({}),
            lambda c, o: o.set_value(dict(self._get(c).stats)),
            prerequisites_of_calc=deps)

    @classmethod
    def from_camera(cls, marker_set, camera, **kwargs):
        """A tracker matching a `Camera` from `add_camera`."""
        c = camera.config
        return cls(marker_set, camera.camera_matrix, camera.X_WC, c.rate,
                   dist_coeffs=camera.dist_coeffs,
                   image_size=(c.width, c.height), **kwargs)

    def _get(self, context):
        return context.get_abstract_state(int(self._state)).get_value()

    def _CalcCompounds(self, context, output):
        s = self._get(context)
        out = {}
        for n in self._names:
            f = s.filters[n]
            last = s.compounds.get(n)
            out[n] = TrackedCompound(
                X_WS=None if last is None else last["X_WS"],
                visibility=0.0 if last is None else last["visibility"],
                covariance=None if last is None else last["covariance"],
                seen=False if last is None else last["seen"],
                position=f.position, position_covariance=(
                    f.position_covariance),
                frames=s.stats["frames"],
                frames_lost=s.stats.get("lost_" + n, 0),
                marker_ids=() if last is None else last["marker_ids"],
                measurement=None if last is None else last.get(
                    "measurement"),
            )
        output.set_value(out)

    def _CalcFiltered(self, context, output):
        s = self._get(context)
        output.set_value({n: (f.position, f.position_covariance)
                          for n, f in s.filters.items()})

    def process(self, state, image, t):
        """Processes one image at time t into `state` (a `_TrackerState`);
        public for benchmarks and tests."""
        start = time.perf_counter()
        dt = 0.0 if state.last_time is None else max(0.0, t - state.last_time)
        state.last_time = t
        state.stats["frames"] += 1
        state.stats["frame_time"] = t
        for f in state.filters.values():
            f.predict(dt)
        pixels = np.asarray(image.data) if isinstance(
            image, ImageRgba8U) else np.asarray(image)
        observations, detections = [], []
        if pixels.size == 0:
            state.stats["frames_dropped"] += 1
        else:
            detections, unknown = self._detector.detect(
                pixels, self._K, self._D, self._lengths,
                return_unknown=True)
            state.stats["unknown_markers"] += len(unknown)
            for d in detections:
                observations.append(MarkerObservation(
                    id=d.id, X_WM=self._choose_pose(state, d, t),
                    visibility=d.visibility,
                    covariance=self._to_world(d.covariance)))
        by_id = {d.id: d for d in detections}
        single = {o.id: o for o in observations}
        state.markers = {}
        by_compound, _ = assign_observations(observations, self._owners)
        for n in self._names:
            self._track_compound(state, n, t, by_compound.get(n, []), by_id,
                                 single)
        for i, o in single.items():
            if i not in state.markers:  # too poorly seen to be used
                state.markers[i] = MarkerEstimate(
                    o.X_WM, o.visibility, o.covariance, X_WM_single=o.X_WM,
                    used=False)
        state.markers = dict(sorted(state.markers.items()))
        state.stats["processing_s"] += time.perf_counter() - start
        return state

    def _track_compound(self, state, n, t, observations, by_id, single):
        """One compound in one frame: fuse, fit, chain, filter."""
        compound = self._set.compounds[n]
        estimate = fuse_compound(observations, compound,
                                 min_visibility=self._min_visibility)
        last = state.compounds.get(n)
        fit = None
        if estimate is not None:
            fit = self._fit(state, n, estimate,
                            [by_id[i] for i in estimate.marker_ids], t)
            if fit is not None and fit.rms_px > REJECT_PX:
                # Corners no pose explains (a marker half hidden): no
                # measurement this frame rather than a wrong one.
                state.stats["rejected_" + n] = state.stats.get(
                    "rejected_" + n, 0) + 1
                estimate = None
        joint = self._joint_prior_world(state, n, t)
        if estimate is None:
            state.stats["lost_" + n] = state.stats.get("lost_" + n, 0) + 1
            if last is None:
                return
            measurement = None
            if joint is not None:
                # Hidden, but its parent was seen: its origin is where the
                # joint is.
                measurement = (t, joint[0], joint[1])
                state.filters[n].update(joint[0], joint[1])
            state.compounds[n] = dict(last, seen=False, visibility=0.0,
                                      marker_ids=(), measurement=measurement)
            return
        X_WS, covariance = estimate.X_WS, estimate.covariance
        rms = max(by_id[i].reprojection_error_px
                  for i in estimate.marker_ids)
        if fit is not None:
            X_WS = self._X_WC @ fit.X_CS
            covariance = self._to_world(fit.covariance)
            rms = fit.rms_px
        parent = self._joints.get(n)
        if parent is not None and self._parent_seen(state, parent, t):
            point = invert(state.compounds[parent]["X_WS"]) @ np.append(
                X_WS[:3, 3], 1)
            samples = state.joints.setdefault(n, [])
            samples.append(point[:3])
            del samples[:-JOINT_SAMPLES]
        z, R = X_WS[:3, 3], covariance[3:, 3:] + self._floor
        if joint is not None:
            # The joint's prediction and the markers' measurement, fused in
            # information form: a lone marker's distance along the ray is
            # its weak direction, the parent's pose fixes it.
            info_z, info_j = np.linalg.inv(R), np.linalg.inv(joint[1])
            R = np.linalg.inv(info_z + info_j)
            R = 0.5 * (R + R.T)
            z = R @ (info_z @ z + info_j @ joint[0])
            X_WS = X_WS.copy()
            X_WS[:3, 3] = z
        for i in estimate.marker_ids:
            o = single[i]
            state.markers[i] = MarkerEstimate(
                X_WS @ compound.X_SM[i], o.visibility, o.covariance,
                X_WM_single=o.X_WM)
        state.filters[n].update(z, R)
        state.compounds[n] = dict(
            X_WS=X_WS, visibility=estimate.visibility,
            covariance=covariance, seen=True,
            marker_ids=estimate.marker_ids, time=t, rms_px=rms,
            measurement=(t, z, R))

    @staticmethod
    def _parent_seen(state, parent, t):
        seen = state.compounds.get(parent)
        return seen is not None and seen.get("time") == t and bool(
            seen.get("seen"))

    def _joint_prior_world(self, state, name, t):
        """(position (3,), covariance (3, 3)) in the world of the
        compound's origin as its parent's joint point, or None (no parent,
        parent not seen in this frame, too few samples)."""
        parent = self._joints.get(name)
        samples = state.joints.get(name, [])
        if parent is None or len(samples) < JOINT_MIN_SAMPLES or \
                not self._parent_seen(state, parent, t):
            return None
        seen = state.compounds[parent]
        point = np.median(np.array(samples), axis=0)
        X_WP = seen["X_WS"]
        r = X_WP[:3, :3] @ point
        # The parent's pose uncertainty carried to the point, plus the
        # joint's own play (and the error of the learned point).
        A = np.hstack([-np.array([[0, -r[2], r[1]], [r[2], 0, -r[0]],
                                  [-r[1], r[0], 0]]), np.eye(3)])
        P = A @ seen["covariance"] @ A.T + (
            JOINT_PLAY_M**2 * np.eye(3) + self._floor)
        return r + X_WP[:3, 3], 0.5 * (P + P.T)

    def _joint_prior(self, state, name, t):
        """`_joint_prior_world` in the camera frame, or None."""
        joint = self._joint_prior_world(state, name, t)
        if joint is None:
            return None
        R_CW = self._X_WC[:3, :3].T
        return (R_CW @ (joint[0] - self._X_WC[:3, 3]),
                R_CW @ joint[1] @ R_CW.T)

    def _to_world(self, covariance):
        """A (6, 6) camera-frame pose covariance in the world frame."""
        A = np.zeros((6, 6))
        A[:3, :3] = A[3:, 3:] = self._X_WC[:3, :3]
        return A @ covariance @ A.T

    def _fit(self, state, name, estimate, detections, t):
        """The compound's pose fitted to all its seen markers' corners
        (`fit_compound_pose`), or None if no start converged.

        Starts: the interpolated pose and, per marker, both IPPE poses
        carried to the body. If the best fit of several markers leaves more
        than `OUTLIER_PX`, each marker is left out in turn (a marker whose
        corners disagree with the others': half hidden or edge-on). If the
        compound was seen within `HISTORY_S`, the fit (of those within
        `REJECT_PX`) of least surprise is taken: its excess squared
        reprojection error over the best fit's (in units of the corner
        noise) plus the squared Mahalanobis distance of its position from
        the Kalman prediction plus its squared turn from the last rotation
        (in units of `TURN_PER_FRAME` per frame), i.e. -2 log of its
        posterior up to a constant. This resolves a single marker's
        two-fold IPPE ambiguity, whose mirrored pose can fit slightly-off
        corners better. Otherwise the best fit.
        """
        compound = self._set.compounds[name]
        X_CW = invert(self._X_WC)
        starts = [X_CW @ estimate.X_WS]
        # Several markers: their joint fit has one clear minimum, found
        # from the interpolated pose or the most visible marker's; one
        # marker: both of its IPPE poses.
        best = max(detections, key=lambda d: d.visibility)
        for d in detections if len(detections) == 1 else [best]:
            X_MS = invert(compound.X_SM[d.id])
            starts.append(d.X_CM @ X_MS)
            if d.X_CM_alternative is not None and len(detections) == 1:
                starts.append(d.X_CM_alternative @ X_MS)
        corners = {d.id: d.corners for d in detections}
        fits = fit_compound_pose(compound, corners, self._K, self._D, starts,
                                 sigma_px=self._detector.sigma_px)
        if not fits:
            return None
        if len(corners) > 1 and fits[0].rms_px > OUTLIER_PX:
            # A marker that disagrees with the others (its corners are
            # wrong: half hidden, or too oblique): leave each out in turn.
            for d in detections:
                rest = {i: c for i, c in corners.items() if i != d.id}
                fits += fit_compound_pose(
                    compound, rest, self._K, self._D, starts,
                    sigma_px=self._detector.sigma_px)
            fits.sort(key=lambda f: (f.rms_px > OUTLIER_PX, -len(
                f.marker_ids), f.rms_px))
            fits = [f for f in fits if f.marker_ids == fits[0].marker_ids]
        last = state.compounds.get(name)
        track = state.filters[name]
        joint = self._joint_prior(state, name, t)
        if len(fits) > 1 and joint is not None and (
                last is None or t - last.get("time", -np.inf) > HISTORY_S):
            p_joint, P_joint = joint
            plausible = [f for f in fits if f.rms_px <= REJECT_PX] or fits[:1]

            def off_joint(f):
                d = f.X_CS[:3, 3] - p_joint
                return float(d @ np.linalg.solve(
                    P_joint + f.covariance[3:, 3:], d))

            return min(plausible, key=off_joint)
        if len(fits) == 1 or last is None or not track.initialized or \
                t - last.get("time", -np.inf) > HISTORY_S:
            return fits[0]
        # Seen before: the fit that explains the corners and continues the
        # track best (a body cannot turn over in one frame, nor jump).
        R_last = X_CW[:3, :3] @ last["X_WS"][:3, :3]
        p_pred = X_CW[:3, :3] @ track.position + X_CW[:3, 3]
        P_pred = X_CW[:3, :3] @ track.position_covariance @ X_CW[:3, :3].T
        frames = max(1.0, (t - last["time"]) * self._rate)
        sigma = max(self._detector.sigma_px, fits[0].rms_px)

        def surprise(f):
            corners = 2 * 4 * len(f.marker_ids)
            misfit = corners * (f.rms_px**2 - fits[0].rms_px**2) / sigma**2
            d = f.X_CS[:3, 3] - p_pred
            S = P_pred + f.covariance[3:, 3:] + self._floor
            turn = rotation_angle(R_last.T @ f.X_CS[:3, :3]) / (
                TURN_PER_FRAME * np.sqrt(frames))
            score = misfit + float(d @ np.linalg.solve(S, d)) + turn**2
            if joint is not None:
                dj = f.X_CS[:3, 3] - joint[0]
                score += float(dj @ np.linalg.solve(
                    joint[1] + f.covariance[3:, 3:], dj))
            return score

        plausible = [f for f in fits if f.rms_px <= REJECT_PX] or fits[:1]
        return min(plausible, key=surprise)

    def _choose_pose(self, state, detection, t):
        """X_WM of a detection, resolving IPPE's two-fold ambiguity.

        Of the two square-marker solutions, the one whose implied body
        rotation is nearer the compound's last one (if seen within
        `HISTORY_S`) is taken, as long as its reprojection error is within
        `AMBIGUITY_PX` of the best; otherwise the best-fitting one.
        """
        X = self._X_WC @ detection.X_CM
        if detection.X_CM_alternative is None or (
                detection.alternative_error_px
                > detection.reprojection_error_px + AMBIGUITY_PX):
            return X
        name = self._owners.get(detection.id)
        last = state.compounds.get(name)
        if last is None or t - last.get("time", -np.inf) > HISTORY_S:
            return X
        X_alt = self._X_WC @ detection.X_CM_alternative
        X_MS = invert(self._set.compounds[name].X_SM[detection.id])
        R_last = last["X_WS"][:3, :3]
        angle = rotation_angle(R_last.T @ (X @ X_MS)[:3, :3])
        angle_alt = rotation_angle(R_last.T @ (X_alt @ X_MS)[:3, :3])
        return X_alt if angle_alt < angle else X

    def _Update(self, context, state):
        import copy
        s = copy.deepcopy(self._get(context))
        image = self._input.Eval(context)
        self.process(s, image, context.get_time())
        state.get_mutable_abstract_state(int(self._state)).set_value(s)


# ------------------------------------------------------------ the recorder


class MarkerRecorder(LeafSystem):
    """Builds a `Demonstration` from the tracker, with ground truth beside.

    Samples at `rate` (like `DemonstrationRecorder`), once every arm
    compound and object has been seen: joint angles from the arm model
    (joint centres, the compounds' rotations), the end effector, the
    objects' positions, the gripper command; and the truth from the plant
    (joint positions, object positions, marker poses).

    Offline smoothing (`smooth`, the default): besides the samples, every
    camera frame's compound measurements are logged (`frame_rate`), and
    `demonstration()` replaces the tracker's causal Kalman estimates by
    Rauch-Tung-Striebel smoothed ones over the whole recording
    (`kalman.rts_smooth`, same motion model and measurements as the
    tracker's filters: `TrackedCompound.measurement`); a rotation not
    measured at a sample (compound hidden) is
    interpolated (slerp) between the frames that saw it before and after.
    The joint angles are then computed from the smoothed joint centres by
    a fresh copy of the arm model. A demonstration is recorded as a whole
    before it is learned from, so using the frames after each sample is
    fair; the online estimates stay available (`smooth=False`).

    .. pydrake_system::

        name: MarkerRecorder
        input_ports:
        - marker_poses
        - compound_poses
        - tracking_stats
        - gripper_command
        - arm_positions
        - object_positions
        - body_poses

    The last three are the ground truth (the same `arm_positions` and
    `object_positions` as `DemonstrationRecorder` takes, and the plant's
    `body_poses`); leave them unconnected if there is none (no accuracy).

    Args:
        arm_model: An `ArmModel` (shoulder position, lengths or
            calibration).
        object_names: Objects, in `object_positions` order; each must be a
            compound of the tracker's `MarkerSet`.
        rate: Samples per second.
        mounts: `add_markers_to_plant`'s result, for the true marker poses
            (or None).
        arm_compounds: Names of the upper arm, forearm and hand compounds.
        num_joints: Size of `arm_positions`.
        truth_kinematics: Something with `position(q)` giving the true end
            effector (e.g. `PlantKinematics`), or None.
        offset: Time (s) of the first sample. Drake applies the tracker's
            update due at t at the start of the step after t, after the
            publish events at t; sampling a little later (default 0.1 ms)
            lets each sample see the camera frame of the same instant
            instead of the one before (sample times that are multiples of
            the camera period; the lag of the truth is then 0.1 ms).
        frame_rate: The camera's frame rate, for the frame log (None: no
            log, no smoothing).
        smooth: Whether `demonstration()` and `accuracy()` smooth by
            default.
        acceleration_psd: q (m^2/s^3) of the smoother's motion model.
        static_compounds: Compounds that do not move (smoothed with the
            tracker's near-constant-position model).
    """

    def __init__(self, arm_model, object_names, rate, *, mounts=None,
                 arm_compounds=("upper_arm", "forearm", "hand"),
                 num_joints=7, truth_kinematics=None, offset=1e-4,
                 frame_rate=None, smooth=True, acceleration_psd=0.5,
                 static_compounds=()):
        LeafSystem.__init__(self)
        import copy
        self._arm = arm_model
        self._arm_pristine = copy.deepcopy(arm_model)
        self._names = list(object_names)
        self._segments = tuple(arm_compounds)
        self._mounts = mounts
        self._truth_kinematics = truth_kinematics
        empty = AbstractValue.Make({})
        self._markers = self.DeclareAbstractInputPort("marker_poses", empty)
        self._compounds = self.DeclareAbstractInputPort(
            "compound_poses", empty)
        self._stats = self.DeclareAbstractInputPort("tracking_stats", empty)
        self._grip = self.DeclareVectorInputPort("gripper_command", 1)
        self._q_true = self.DeclareVectorInputPort(
            "arm_positions", num_joints)
        self._objects_true = self.DeclareVectorInputPort(
            "object_positions", 3 * len(self._names))
        self._body_poses = self.DeclareAbstractInputPort(
            "body_poses", AbstractValue.Make([RigidTransform()]))
        self._offset = float(offset)
        self.DeclarePeriodicPublishEvent(1.0 / rate, self._offset,
                                         self._Sample)
        self._smooth = bool(smooth) and frame_rate is not None
        self._q = float(acceleration_psd)
        self._static = set(static_compounds)
        if frame_rate is not None:
            self.DeclarePeriodicPublishEvent(1.0 / frame_rate, self._offset,
                                             self._Frame)
        self._samples = []
        self._sample_rotations = []
        self._frames = []
        self._truth = []
        self._marker_errors = []
        self._single_marker_errors = []
        self._last_stats = {}

    def _fresh_frame(self, context, stats):
        t = context.get_time()
        return stats.get("frame_time") is not None and abs(
            stats["frame_time"] - t) <= self._offset + 1e-9

    def _Frame(self, context):
        stats = self._stats.Eval(context)
        if not self._fresh_frame(context, stats):
            return
        t = float(stats["frame_time"])
        if self._frames and self._frames[-1][0] >= t:
            return
        entry = {}
        for n, c in self._compounds.Eval(context).items():
            m = c.measurement
            if m is not None and abs(m[0] - t) <= 1e-9:
                entry[n] = (np.array(m[1]), c.X_WS[:3, :3].copy()
                            if c.seen else None, np.array(m[2]))
        self._frames.append((t, entry))

    def _Sample(self, context):
        compounds = self._compounds.Eval(context)
        stats = self._stats.Eval(context)
        self._last_stats = dict(stats)
        needed = list(self._segments) + self._names
        missing = [n for n in needed if n not in compounds]
        if missing:
            raise ImitationError(
                f"MarkerRecorder: the tracker has no compound {missing} "
                f"(it has {sorted(compounds)})")
        if not all(compounds[n].initialized for n in needed):
            return
        upper, fore, hand = (compounds[n] for n in self._segments)
        q = self._arm.joint_angles(
            fore.position, hand.position, hand.X_WS[:3, :3],
            upper.X_WS[:3, :3])
        ee = self._arm.end_effector(hand.position, hand.X_WS[:3, :3])
        objects = np.array([compounds[n].position for n in self._names])
        grip = float(self._grip.Eval(context)[0]) if self._grip.HasValue(
            context) else 0.0
        t = context.get_time()
        self._samples.append((t, q, ee, objects, grip))
        self._sample_rotations.append(
            (stats.get("frame_time"), upper.X_WS[:3, :3].copy(),
             hand.X_WS[:3, :3].copy()))
        if self._q_true.HasValue(context):
            q_true = self._q_true.Eval(context).copy()
            ee_true = (self._truth_kinematics.position(q_true).copy()
                       if self._truth_kinematics is not None else None)
            objects_true = self._objects_true.Eval(context).reshape(
                -1, 3).copy() if self._objects_true.HasValue(
                    context) else None
            self._truth.append((t, q_true, ee_true, objects_true))
        if self._mounts is not None and self._body_poses.HasValue(context) \
                and self._fresh_frame(context, stats):
            truth = true_marker_poses(
                self._body_poses.Eval(context), self._mounts)
            for i, m in self._markers.Eval(context).items():
                if i in truth and getattr(m, "used", True):
                    self._marker_errors.append(np.linalg.norm(
                        m.X_WM[:3, 3] - truth[i][:3, 3]))
                    single = m.X_WM if m.X_WM_single is None else \
                        m.X_WM_single
                    self._single_marker_errors.append(np.linalg.norm(
                        single[:3, 3] - truth[i][:3, 3]))

    @property
    def num_samples(self):
        """Samples taken so far."""
        return len(self._samples)

    def _smoothed_samples(self):
        """The samples with smoothed positions (class docstring)."""
        import copy

        times = np.array([f[0] for f in self._frames])
        index = {round(t * 1e6): k for k, t in enumerate(times)}
        smoothed = {}
        for n in list(self._segments) + self._names:
            z = np.full((len(times), 3), np.nan)
            R = np.tile(np.eye(3), (len(times), 1, 1))
            for k, (_, entry) in enumerate(self._frames):
                if n in entry:
                    z[k], R[k] = entry[n][0], entry[n][2]
            static = n in self._static
            smoothed[n], _ = rts_smooth(
                times, z, R,
                acceleration_psd=STATIC_PSD if static else self._q,
                initial_velocity_std=STATIC_VELOCITY_STD if static else 0.5)
        upper_name, fore_name, hand_name = self._segments
        arm = copy.deepcopy(self._arm_pristine)
        out = []
        for (t, q, ee, objects, grip), (frame_t, R_up, R_hand) in zip(
                self._samples, self._sample_rotations, strict=True):
            k = None if frame_t is None else index.get(round(frame_t * 1e6))
            if k is None or not all(np.isfinite(smoothed[n][k]).all()
                                    for n in smoothed):
                out.append((t, q, ee, objects, grip))
                continue
            R_up = self._rotation_at(upper_name, k, R_up)
            R_hand = self._rotation_at(hand_name, k, R_hand)
            wrist = smoothed[hand_name][k]
            q = arm.joint_angles(smoothed[fore_name][k], wrist, R_hand, R_up)
            ee = arm.end_effector(wrist, R_hand)
            objects = np.array([smoothed[n][k] for n in self._names])
            out.append((t, q, ee, objects, grip))
        return out

    def _rotation_at(self, name, k, fallback):
        """The compound's rotation at frame k: measured there, else slerped
        between the nearest frames before and after that saw it."""
        def measured(j):
            entry = self._frames[j][1]
            return name in entry and entry[name][1] is not None

        if measured(k):
            return self._frames[k][1][name][1]
        before = next((j for j in range(k - 1, -1, -1) if measured(j)), None)
        after = next((j for j in range(k + 1, len(self._frames))
                      if measured(j)), None)
        if before is None or after is None:
            return fallback
        t0, t1, t = (self._frames[j][0] for j in (before, after, k))
        return slerp(self._frames[before][1][name][1],
                     self._frames[after][1][name][1], (t - t0) / (t1 - t0))

    def _estimates(self, smooth):
        smooth = self._smooth if smooth is None else bool(smooth)
        if smooth and self._frames:
            return self._smoothed_samples()
        return self._samples

    def demonstration(self, smooth=None):
        """The estimated samples as a `Demonstration` (time from 0).

        Args:
            smooth: Smoothed (True) or the tracker's causal estimates
                (False); None: the recorder's `smooth` setting.
        """
        if len(self._samples) < 2:
            raise ImitationError(
                f"MarkerRecorder: {len(self._samples)} samples; the arm "
                "compounds or an object were never seen together")
        t, q, ee, objects, grip = zip(*self._estimates(smooth), strict=True)
        objects = np.array(objects)
        return Demonstration(
            time=np.asarray(t) - t[0], end_effector=np.array(ee),
            objects={n: objects[:, i] for i, n in enumerate(self._names)},
            joints=np.array(q), gripper=np.clip(grip, 0.0, 1.0))

    def accuracy(self, smooth=None):
        """Estimate vs ground truth so far.

        Args:
            smooth: As for `demonstration`.

        Returns:
            dict: marker_position_rmse_m (the tracker's estimate of every
            marker it used, X_WS X_SM of its compound's fit, in frames that
            coincided with a sample), single_marker_position_rmse_m (the
            same markers, each from its own corners alone),
            joint_angle_rmse_rad, end_effector_rmse_m,
            object_position_rmse_m (of the demonstration's samples; each
            NaN without truth), compound_lost_fraction (name -> fraction of
            processed frames in which it was not seen, dropped frames
            included), frames, frames_dropped, unknown_markers,
            tracker_fps, smoothed.
        """
        out = {"marker_position_rmse_m": _rmse(self._marker_errors),
               "single_marker_position_rmse_m": _rmse(
                   self._single_marker_errors)}
        truth = {s[0]: s for s in self._truth}
        dq, de, do = [], [], []
        for t, q, ee, objects, _ in self._estimates(smooth):
            if t not in truth:
                continue
            _, q_true, ee_true, objects_true = truth[t]
            dq.append(q - q_true)
            if ee_true is not None:
                de.append(np.linalg.norm(ee - ee_true))
            if objects_true is not None:
                do.extend(np.linalg.norm(objects - objects_true, axis=1))
        out["joint_angle_rmse_rad"] = float(np.sqrt(np.mean(
            np.square(dq)))) if dq else float("nan")
        out["end_effector_rmse_m"] = _rmse(de)
        out["object_position_rmse_m"] = _rmse(do)
        s = self._last_stats
        frames = max(1, s.get("frames", 0))
        out["compound_lost_fraction"] = {
            n: s.get("lost_" + n, 0) / frames
            for n in list(self._segments) + self._names}
        out["frames"] = s.get("frames", 0)
        out["frames_dropped"] = s.get("frames_dropped", 0)
        out["unknown_markers"] = s.get("unknown_markers", 0)
        busy = s.get("processing_s", 0.0)
        out["tracker_fps"] = s.get("frames", 0) / busy if busy else float(
            "nan")
        out["smoothed"] = bool(
            (self._smooth if smooth is None else smooth) and self._frames)
        return out


def _rmse(errors):
    return float(np.sqrt(np.mean(np.square(errors)))) if len(
        errors) else float("nan")


# --------------------------------------------------------- all at once


@dataclasses.dataclass
class MarkerCapture:
    """Handles of `add_marker_capture`.

    Attributes:
        camera: The `Camera`.
        tracker: The `MarkerTracker`.
        recorder: The `MarkerRecorder`.
    """

    camera: Camera
    tracker: MarkerTracker
    recorder: MarkerRecorder


def add_marker_capture(builder, plant, scene_graph, marker_set, mounts,
                       arm_model, object_names, *, camera_config=None,
                       record_rate=5.0, truth_kinematics=None,
                       static_compounds=()):
    """Camera + tracker + recorder, wired to each other and to the plant.

    `mounts` comes from `add_markers_to_plant` (called before Finalize).
    Connected here: the camera to the scene graph, the tracker to the
    camera, the recorder to the tracker and to `plant`'s body poses. Left
    to the caller: the recorder's `gripper_command` and, for ground truth,
    `arm_positions` and `object_positions`. `static_compounds`: see
    `MarkerTracker`; the arm's compounds (`arm_compounds`' names), where
    present, are its `joints` chain.

    Returns:
        A `MarkerCapture`.
    """
    camera = add_camera(builder, scene_graph, camera_config)
    chain = {"forearm": "upper_arm", "hand": "forearm"}
    joints = {c: p for c, p in chain.items()
              if c in marker_set.compounds and p in marker_set.compounds}
    tracker = builder.AddNamedSystem(
        "marker_tracker", MarkerTracker.from_camera(
            marker_set, camera, static_compounds=static_compounds,
            joints=joints))
    builder.Connect(camera.image_output, tracker.GetInputPort("color_image"))
    recorder = builder.AddNamedSystem("marker_recorder", MarkerRecorder(
        arm_model, object_names, record_rate, mounts=mounts,
        truth_kinematics=truth_kinematics, frame_rate=camera.config.rate,
        static_compounds=static_compounds))
    for name in ("marker_poses", "compound_poses", "tracking_stats"):
        builder.Connect(tracker.GetOutputPort(name),
                        recorder.GetInputPort(name))
    builder.Connect(plant.get_body_poses_output_port(),
                    recorder.GetInputPort("body_poses"))
    return MarkerCapture(camera=camera, tracker=tracker, recorder=recorder)


def arm_model_for(base_position, base_rpy_deg=(0.0, 0.0, 0.0), **kwargs):
    """An `ArmModel` for a human arm welded at `base_position`."""
    from pydrake.math import RollPitchYaw
    R = RotationMatrix(RollPitchYaw(np.radians(base_rpy_deg))).matrix()
    return ArmModel(np.asarray(base_position, dtype=float), R_WB=R, **kwargs)
