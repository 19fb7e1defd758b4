"""The Meshcat replays of a run: `replay.html` (the reproduction) and
`replay_demos.html` (every demonstration, one after another).

Both are self-contained pages from `Meshcat.StaticHtml()`, with the
camera framed on the work area (the arm's base, the objects, the hand's
path, the obstacles) and Meshcat's controls open. The reproduction's page
also draws the hand path the learned relations ask for in its situation
(`fusion.relations_hand_path`); the obstacles are the plant's own visual
geometry. A Meshcat scene holds one animation, so the demonstrations share
one: each demonstration's world sits under its own path and is visible
only during its time window (`DemonstrationReplay.windows`).
"""

import numpy as np
from pydrake.geometry import Rgba

from drake_imitation.core.fusion import relations_hand_path
from drake_imitation.core.io.atomic_files import write_text_atomic

# Meshcat's default camera: a perspective camera of 75 degrees vertical
# field of view (three.js's `fov`), seeing the work area through the
# smaller of its two angles in a landscape window.
_FIELD_OF_VIEW_DEG = 75.0
# From the work area's centre toward the camera: in front of the arm (the
# arms reach along +x), to its right and above, so the arm, the table top
# and the objects are all seen. A board stands in front of the arm, its
# wiped face toward it: it is seen from the arm's right, on that side.
_VIEW_DIRECTIONS = {
    "pick_and_place": np.array([1.0, -0.6, 0.6]),
    "whiteboard": np.array([-0.5, -1.0, 0.6]),
}
# The work area's bounding sphere fills this fraction of the view height.
_FILL = 0.85
# At least this radius (m), so one point (a lone arm base) is still framed.
_MIN_RADIUS = 0.2

# Frames per second of the recordings (MeshcatVisualizer's default
# publish period is 1/64 s).
FRAMES_PER_SECOND = 64.0
# Seconds between two demonstrations in `replay_demos.html`.
DEMO_GAP_S = 0.5

MEAN_PATH = "learned_mean_hand_path"
_MEAN_PATH_COLOUR = Rgba(0.1, 0.75, 0.3, 1.0)
_DEMO_PATH_COLOUR = Rgba(0.95, 0.55, 0.1, 1.0)

# Opens Meshcat's control panel (its viewer starts it closed); the
# animation folder inside it opens when the animation loads.
_OPEN_CONTROLS = "<script>viewer.gui.open();</script>\n"


def camera_pose(points, task="pick_and_place"):
    """(camera position, target) framing `points`, (k, 3) metres: the
    target is the centre of their bounding box, the camera looks at it
    from the `task`'s side (`_VIEW_DIRECTIONS`), from where their bounding
    sphere fills `_FILL` of the view's height."""
    direction = _VIEW_DIRECTIONS[task] / np.linalg.norm(_VIEW_DIRECTIONS[task])
    points = np.asarray(points, dtype=float).reshape(-1, 3)
    points = points[np.isfinite(points).all(axis=1)]
    low, high = points.min(axis=0), points.max(axis=0)
    centre = 0.5 * (low + high)
    radius = max(0.5 * np.linalg.norm(high - low), _MIN_RADIUS)
    half_angle = 0.5 * np.radians(_FIELD_OF_VIEW_DEG) * _FILL
    distance = radius / np.sin(half_angle)
    return centre + distance * direction, centre


def frame_camera(meshcat, points, task="pick_and_place"):
    """Points Meshcat's camera at the work area spanned by `points`, from
    the `task`'s side."""
    camera, target = camera_pose(points, task)
    meshcat.SetCameraPose(camera, target)


def obstacle_points(obstacles):
    """The corners of the `ObstacleConfig`s' bounding boxes, (8k, 3)."""
    out = []
    for o in obstacles:
        half = (
            0.5 * np.asarray(o.size, float)
            if o.shape == "box"
            else np.full(3, float(o.size[0]))
        )
        signs = np.array(np.meshgrid(*[[-1.0, 1.0]] * 3)).reshape(3, -1).T
        out.extend(np.asarray(o.position, float) + signs * half)
    return np.reshape(out, (-1, 3))


def situation_points(arm, placements, obstacles=()):
    """The points of a world before it runs: the arm's base, the objects'
    placements and the obstacles' corners."""
    return np.vstack(
        [
            np.reshape(arm.base_position, (1, 3)),
            np.reshape(list(placements.values()), (-1, 3)),
            obstacle_points(obstacles),
        ]
    )


def run_points(log, station=None, samples=20):
    """The hand's and the objects' positions over a recorded run (a
    `Demonstration`), and with the run's `station` (a `Station` or a
    `VisualWorld`: its `plant` and `arm`) the origins of all the arm's
    bodies (its joints) at `samples` times."""
    points = [log.end_effector, *log.objects.values()]
    if station is not None and log.joints is not None:
        plant = station.plant
        context = plant.CreateDefaultContext()
        bodies = [plant.get_body(b) for b in plant.GetBodyIndices(station.arm)]
        count = min(samples, len(log.time))
        for k in np.linspace(0, len(log.time) - 1, count).astype(int):
            plant.SetPositions(context, station.arm, log.joints[k])
            points.append(
                [
                    plant.EvalBodyPoseInWorld(context, b).translation()
                    for b in bodies
                ]
            )
    return np.vstack(points)


def draw_mean_path(meshcat, model, log):
    """Draws the hand path the learned relations ask for (green) along the
    reproduction `log`, with the objects where the run moved them."""
    times = log.time[log.time <= model.duration]
    if len(times) < 2:
        return
    objects = {
        name: log.objects[name][: len(times)] for name in model.relations
    }
    path = relations_hand_path(model, times, objects)
    meshcat.SetLine(MEAN_PATH, path.T, 3.0, _MEAN_PATH_COLOUR)


def write_replay(meshcat, path):
    """Writes Meshcat's scene and animation as one self-contained page
    (atomically), its control panel open."""
    html = meshcat.StaticHtml()
    end = html.rfind("</body>")
    if end < 0:
        raise RuntimeError("Meshcat's StaticHtml has no </body>")
    write_text_atomic(path, html[:end] + _OPEN_CONTROLS + html[end:])


class DemonstrationReplay:
    """Records every demonstration into one Meshcat animation.

    Demonstration k's world is visualised under `prefix(k)` and plays
    in its time window, one after another with `DEMO_GAP_S` between;
    outside its window it is hidden. Use: `prefix` for the station's
    visualizer, `begin` before simulating it, `end` after, `write` once
    all are recorded.

    Args:
        meshcat: An empty Meshcat, used for this replay only.
        task: The scenario's task (the camera's side, `frame_camera`).
    """

    def __init__(self, meshcat, task="pick_and_place"):
        self.meshcat = meshcat
        self.task = task
        # (prefix, start s, end s) of each recorded demonstration.
        self.windows = []
        self._points = []
        self._start = 0.0
        meshcat.StartRecording(
            FRAMES_PER_SECOND, set_visualizations_while_recording=False
        )

    def prefix(self, k):
        """Demonstration k's path in the scene (under /drake)."""
        return f"demonstrations/demo_{k:03d}"

    def begin(self):
        """The next demonstration's simulated time 0 is the end of the
        previous window, plus the gap."""
        if self.windows:
            self._start = self.windows[-1][2] + DEMO_GAP_S
        self.meshcat.get_mutable_recording().set_start_time(-self._start)

    def end(self, duration, demo, situation, station):
        """Closes the window of the demonstration just simulated.

        Args:
            duration: Its simulated seconds.
            demo: Its recorded `Demonstration` (its hand path is drawn).
            situation: Its `situation_points`.
            station: Its `Station`, or the `VisualWorld` it was drawn
                in (the arm's bodies frame the camera).
        """
        prefix = self.prefix(len(self.windows))
        self.windows.append((prefix, self._start, self._start + duration))
        self.meshcat.SetLine(
            f"{prefix}/hand_path",
            demo.end_effector.T,
            2.0,
            _DEMO_PATH_COLOUR,
        )
        self._points.extend([situation, run_points(demo, station)])

    def write(self, path):
        """Publishes the animation (each world visible in its window only),
        frames the camera on every demonstration's work area, and writes
        the page."""
        recording = self.meshcat.get_mutable_recording()
        recording.set_start_time(0.0)
        for k, (prefix, start, end) in enumerate(self.windows):
            self.meshcat.SetProperty(prefix, "visible", k == 0, 0.0)
            if k > 0:
                self.meshcat.SetProperty(prefix, "visible", True, start)
            if k + 1 < len(self.windows):
                hide = end + 0.5 * DEMO_GAP_S
                self.meshcat.SetProperty(prefix, "visible", False, hide)
        self.meshcat.StopRecording()
        self.meshcat.PublishRecording()
        if self._points:
            frame_camera(self.meshcat, np.vstack(self._points), self.task)
        write_replay(self.meshcat, path)
