"""The demonstrations' camera in Drake, and the markers it films.

A rendered camera (`RgbdSensor` with `RenderEngineVtk`) looking at the
workspace, its imperfections (pixel noise, blur, dropped frames) as a
LeafSystem after it, its intrinsics as the images have them
(`rendered_camera_matrix`, see `RENDER_PIXEL_OFFSET`), and the markers'
textured plates registered as visuals on their bodies
(`add_markers_to_plant`), with their true poses for the ground truth.
"""

import dataclasses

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
from pydrake.math import RigidTransform
from pydrake.systems.framework import LeafSystem
from pydrake.systems.sensors import CameraInfo, ImageRgba8U, RgbdSensor

from drake_imitation.core.capture.compounds import (
    transform,
)
from drake_imitation.core.capture.rig import marker_cache_dir, write_marker_mesh
from drake_imitation.errors import ScenarioError

#: Shift (pixels, both axes) of RenderEngineVtk's images against CameraInfo.
RENDER_PIXEL_OFFSET = 0.5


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
                f"camera resolution {self.width}x{self.height} is too small"
            )
        if not self.rate > 0:
            raise ScenarioError(f"camera rate must be > 0, got {self.rate}")
        if not 0 <= self.drop_probability < 1:
            raise ScenarioError(
                "camera drop_probability must be in [0, 1), got "
                f"{self.drop_probability}"
            )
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
            return CameraInfo(
                config.width, config.height, fy, fy, *config.center
            )
        return CameraInfo(config.width, config.height, config.fov_y)
    cx, cy = (
        config.center
        if config.center is not None
        else (config.width / 2 - 0.5, config.height / 2 - 0.5)
    )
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
            "color_image",
            lambda: AbstractValue.Make(ImageRgba8U(0, 0)),
            self._Calc,
        )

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
            rgb += rng.normal(0.0, c.noise_sigma, rgb.shape).astype(np.float32)
        out = ImageRgba8U(image.width(), image.height())
        out.mutable_data[:, :, :3] = np.clip(rgb + 0.5, 0, 255).astype(np.uint8)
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
            config.renderer, MakeRenderEngineVtk(RenderEngineVtkParams())
        )
    info = camera_info(config)
    X_WC = look_at(config.position, config.target, config.up)
    core = RenderCameraCore(
        config.renderer,
        info,
        ClippingRange(config.near, config.far),
        RigidTransform(),
    )
    sensor = builder.AddNamedSystem(
        "marker_camera",
        RgbdSensor(
            SceneGraph.world_frame_id(),
            RigidTransform(X_WC),
            ColorRenderCamera(core, False),
            DepthRenderCamera(
                core, DepthRange(config.near * 1.01, config.far * 0.99)
            ),
        ),
    )
    builder.Connect(
        scene_graph.get_query_output_port(), sensor.query_object_input_port()
    )
    imperfect = builder.AddNamedSystem(
        "marker_camera_imperfections", CameraImperfections(config)
    )
    builder.Connect(
        sensor.color_image_output_port(), imperfect.get_input_port()
    )
    return Camera(
        sensor=sensor,
        imperfections=imperfect,
        image_output=imperfect.get_output_port(),
        camera_matrix=rendered_camera_matrix(info),
        dist_coeffs=np.zeros(5),
        X_WC=X_WC,
        config=config,
    )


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
                    body_name, plant.GetModelInstanceByName(instance_name)
                )
        except RuntimeError as e:
            raise ScenarioError(
                f"marker compound {name!r}: no body {body_name!r}"
                f"{'' if instance_name is None else ' in ' + instance_name}"
                f": {e}"
            ) from None
        for marker_id in compound.ids:
            X_BM = np.asarray(compound.X_SM[marker_id], dtype=float)
            obj = write_marker_mesh(
                folder,
                marker_set.dictionary,
                marker_id,
                compound.lengths[marker_id],
            )
            gi = GeometryInstance(
                RigidTransform(X_BM),
                Mesh(str(obj)),
                f"marker_{marker_set.dictionary}_{marker_id}",
            )
            gi.set_illustration_properties(IllustrationProperties())
            gi.set_perception_properties(PerceptionProperties())
            plant.RegisterVisualGeometry(body, gi)
            mounts[marker_id] = (body.index(), X_BM)
    return mounts


def true_marker_poses(body_poses, mounts):
    """mapping id -> (4, 4) X_WM from the plant's `body_poses` output."""
    return {
        i: body_poses[int(b)].GetAsMatrix4() @ X_BM
        for i, (b, X_BM) in mounts.items()
    }
