"""Marker-based demonstration capture in Drake (Sec. IV-A).

What a real motion-capture rig would do, in simulation: fiducial markers
rendered on the demonstrator's arm segments and on the objects, a camera
(`RgbdSensor` + `RenderEngineVtk`) with optional noise, blur and dropped
frames, the `MarkerTracker` that turns images into marker, compound and
Kalman-filtered poses, and the `MarkerRecorder` that turns those into a
`Demonstration` through the anthropomorphic arm model, logging the ground
truth beside it.

Where each part lives: the marker rig (which markers, on which body) in
`core.capture.rig`, the tracker's math in `core.capture.tracking`, the
camera and the markers' visuals in `systems.camera`, the `MarkerTracker`
and `MarkerRecorder` systems in `systems`; this module wires them.

Wiring into a world (`add_marker_capture` does all of it at once):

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

import numpy as np
from pydrake.math import RotationMatrix

from drake_imitation.core.capture.arm_model import ArmModel
from drake_imitation.systems.camera import Camera, add_camera
from drake_imitation.systems.marker_recorder import MarkerRecorder
from drake_imitation.systems.marker_tracker import MarkerTracker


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


def add_marker_capture(
    builder,
    plant,
    scene_graph,
    marker_set,
    mounts,
    arm_model,
    object_names,
    *,
    camera_config=None,
    record_rate=5.0,
    truth_kinematics=None,
    static_compounds=(),
):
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
    joints = {
        c: p
        for c, p in chain.items()
        if c in marker_set.compounds and p in marker_set.compounds
    }
    tracker = builder.AddNamedSystem(
        "marker_tracker",
        MarkerTracker.from_camera(
            marker_set, camera, static_compounds=static_compounds, joints=joints
        ),
    )
    builder.Connect(camera.image_output, tracker.GetInputPort("color_image"))
    recorder = builder.AddNamedSystem(
        "marker_recorder",
        MarkerRecorder(
            arm_model,
            object_names,
            record_rate,
            mounts=mounts,
            truth_kinematics=truth_kinematics,
            frame_rate=camera.config.rate,
            static_compounds=static_compounds,
        ),
    )
    for name in ("marker_poses", "compound_poses", "tracking_stats"):
        builder.Connect(
            tracker.GetOutputPort(name), recorder.GetInputPort(name)
        )
    builder.Connect(
        plant.get_body_poses_output_port(), recorder.GetInputPort("body_poses")
    )
    return MarkerCapture(camera=camera, tracker=tracker, recorder=recorder)


def arm_model_for(base_position, base_rpy_deg=(0.0, 0.0, 0.0), **kwargs):
    """An `ArmModel` for a human arm welded at `base_position`."""
    from pydrake.math import RollPitchYaw

    R = RotationMatrix(RollPitchYaw(np.radians(base_rpy_deg))).matrix()
    return ArmModel(np.asarray(base_position, dtype=float), R_WB=R, **kwargs)
