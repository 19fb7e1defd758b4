"""Shared scenes for the marker-capture tests: real Drake renderings.

A plant with the table, the human arm at the pick-and-place shoulder
position, a cup and a target pad (welded), the marker compounds of
`marker_capture.arm_compounds` plus one marker on top of each object, and
the default camera (640x480, about 1.5 m from the arm).
"""

import numpy as np
from pydrake.math import RigidTransform
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.systems.framework import DiagramBuilder

from drake_imitation.core.capture.rig import (
    MarkerSet,
    arm_compounds,
    top_marker_compound,
)
from drake_imitation.station.models import make_parser
from drake_imitation.systems.camera import add_camera, add_markers_to_plant
from drake_imitation.systems.marker_tracker import MarkerTracker

SHOULDER = np.array([0.0, 0.0, 1.12])
Q0 = np.array([0.2, 0.15, 0.0, 1.9, 0.0, 0.0, 0.0])
CUP = (0.33, -0.16, 0.77)
TARGET = (0.33, 0.14, 0.72)


def marker_set(dictionary="DICT_4X4_50"):
    compounds, bodies = arm_compounds("human_arm")
    compounds["cup"] = top_marker_compound(
        "cup", 12, height=0.05, marker_length=0.06
    )
    bodies["cup"] = ("cup", "cup")
    compounds["target"] = top_marker_compound(
        "target", 13, height=0.002, marker_length=0.08
    )
    bodies["target"] = ("target_pad", "target_pad")
    return MarkerSet(dictionary, compounds, bodies)


class Scene:
    """The built diagram and handles; `render(q)` gives an ImageRgba8U."""

    def __init__(
        self,
        cache_dir,
        *,
        dictionary="DICT_4X4_50",
        camera_config=None,
        with_arm=True,
        with_markers=True,
    ):
        builder = DiagramBuilder()
        plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
        parser = make_parser(plant)
        (table,) = parser.AddModels(url="package://drake_imitation/table.sdf")
        plant.WeldFrames(
            plant.world_frame(),
            plant.GetFrameByName("table", table),
            RigidTransform([0.5, 0.0, 0.72]),
        )
        self.arm = None
        if with_arm:
            (self.arm,) = parser.AddModels(
                url="package://drake_imitation/human_arm.sdf"
            )
            plant.WeldFrames(
                plant.world_frame(),
                plant.GetFrameByName("base", self.arm),
                RigidTransform(SHOULDER),
            )
        (cup,) = parser.AddModels(url="package://drake_imitation/cup.sdf")
        (pad,) = parser.AddModels(
            url="package://drake_imitation/target_pad.sdf"
        )
        plant.WeldFrames(
            plant.world_frame(),
            plant.GetFrameByName("cup", cup),
            RigidTransform(CUP),
        )
        plant.WeldFrames(
            plant.world_frame(),
            plant.GetFrameByName("target_pad", pad),
            RigidTransform(TARGET),
        )
        self.marker_set = marker_set(dictionary)
        self.mounts = {}
        if with_markers:
            self.mounts = add_markers_to_plant(
                plant, self.marker_set, cache_dir
            )
        plant.Finalize()
        self.camera = add_camera(builder, scene_graph, camera_config)
        self.tracker = builder.AddNamedSystem(
            "tracker", MarkerTracker.from_camera(self.marker_set, self.camera)
        )
        builder.Connect(
            self.camera.image_output, self.tracker.GetInputPort("color_image")
        )
        self.plant = plant
        self.diagram = builder.Build()
        self.context = self.diagram.CreateDefaultContext()
        self.plant_context = plant.GetMyContextFromRoot(self.context)

    def render(self, q=Q0, t=0.0):
        """The camera's (imperfect) image with the arm at q, at time t."""
        self.context.SetTime(t)
        if self.arm is not None:
            self.plant.SetPositions(self.plant_context, self.arm, q)
        return self.camera.image_output.Eval(
            self.camera.imperfections.GetMyContextFromRoot(self.context)
        )

    def true_marker_poses(self):
        """mapping id -> (4, 4) X_WM at the current configuration."""
        from drake_imitation.systems.camera import true_marker_poses

        return true_marker_poses(
            self.plant.get_body_poses_output_port().Eval(self.plant_context),
            self.mounts,
        )

    def projected_corners(self, marker_id):
        """(4, 2) true pixel corners of a marker (OpenCV's order)."""
        from drake_imitation.core.capture.markers import marker_object_points

        X_CM = (
            np.linalg.inv(self.camera.X_WC)
            @ self.true_marker_poses()[marker_id]
        )
        L = self.marker_set.lengths[marker_id]
        p = X_CM[:3, :3] @ marker_object_points(L).T + X_CM[:3, 3:4]
        uv = self.camera.camera_matrix @ p
        return (uv[:2] / uv[2]).T
