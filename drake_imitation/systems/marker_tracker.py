"""The marker tracker as a Drake system: a camera's images in, marker,
compound and filtered poses out (Sec. IV-A).

A thin wrapper: the math is `core.capture.tracking.CompoundTracker`, and
everything that changes between frames (its `TrackerState`) lives in this
system's abstract state in the Context, so a diagram simulated twice, or
in two contexts, tracks the same.
"""

import copy

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem
from pydrake.systems.sensors import ImageRgba8U

from drake_imitation.core.capture.tracking import CompoundTracker


class MarkerTracker(LeafSystem):
    """Runs a `CompoundTracker` on a camera's images, every 1 / rate s.

    .. pydrake_system::

        name: MarkerTracker
        input_ports:
        - color_image
        output_ports:
        - marker_poses
        - compound_poses
        - filtered_positions
        - tracking_stats

    - color_image: ImageRgba8U (an empty image is a dropped frame).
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
        image_size: (width, height) of the images, for the input's model.
        **settings: The `CompoundTracker`'s keywords (dist_coeffs,
            acceleration_psd, min_visibility, sigma_px, position_floor_m,
            static_compounds, joints, regions, detector_parameters,
            second_pass_scale). With `regions` (a
            `core.capture.regions.RegionPolicy`) tracking_stats also
            counts full_frames (whole-image searches) and region_pixels;
            with `second_pass_scale`, second_pass_markers.

    Attributes:
        tracking: The `CompoundTracker`.
    """

    def __init__(
        self,
        marker_set,
        camera_matrix,
        X_WC,
        rate,
        *,
        image_size=(640, 480),
        **settings,
    ):
        LeafSystem.__init__(self)
        self.tracking = CompoundTracker(
            marker_set, camera_matrix, X_WC, rate, **settings
        )
        self._input = self.DeclareAbstractInputPort(
            "color_image", AbstractValue.Make(ImageRgba8U(*image_size))
        )
        self._state = self.DeclareAbstractState(
            AbstractValue.Make(self.tracking.initial_state())
        )
        self.DeclarePeriodicUnrestrictedUpdateEvent(
            1.0 / float(rate), 0.0, self._Update
        )
        self.DeclareForcedUnrestrictedUpdateEvent(self._Update)
        deps = {self.abstract_state_ticket(self._state)}
        outputs = {
            "marker_poses": lambda s: dict(s.markers),
            "compound_poses": self.tracking.compounds,
            "filtered_positions": self.tracking.filtered,
            "tracking_stats": lambda s: dict(s.stats),
        }
        for name, calc in outputs.items():
            self.DeclareAbstractOutputPort(
                name,
                lambda: AbstractValue.Make({}),
                lambda context, output, calc=calc: output.set_value(
                    calc(self.tracker_state(context))
                ),
                prerequisites_of_calc=deps,
            )

    @classmethod
    def from_camera(cls, marker_set, camera, **settings):
        """A tracker matching a `Camera` from `systems.camera.add_camera`."""
        c = camera.config
        return cls(
            marker_set,
            camera.camera_matrix,
            camera.X_WC,
            c.rate,
            dist_coeffs=camera.dist_coeffs,
            image_size=(c.width, c.height),
            **settings,
        )

    def tracker_state(self, context):
        """The `TrackerState` in `context` (read only)."""
        return context.get_abstract_state(int(self._state)).get_value()

    def _Update(self, context, state):
        s = copy.deepcopy(self.tracker_state(context))
        image = self._input.Eval(context)
        self.tracking.process(s, np.asarray(image.data), context.get_time())
        state.get_mutable_abstract_state(int(self._state)).set_value(s)


__all__ = ["MarkerTracker"]
