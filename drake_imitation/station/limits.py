"""The range of every number in a scenario, checked when it loads.

Every number must be finite, and every number field has a range here:
what makes physical sense, and for sizes and rates, what a run can do in
reasonable time (50 demonstrations of up to 2 min each, a 10 us time
step, a 10 kHz controller: each of these alone makes a run of about an
hour on a 2-core machine). A value outside its range is a `ScenarioError`
naming the field, the value and the range, before anything runs.

Fields are named by dotted path; `[]` stands for any list index and `*`
for any mapping key (an object's or an obstacle's name).
"""

import dataclasses
import math
import re

from drake_imitation.errors import ScenarioError

# Coordinates of anything in the world, metres.
_WORLD = "[-10, 10]"
_SEED = "[0, 2147483647]"

_ARM = {
    "base_position[]": _WORLD,
    "base_rpy_deg[]": "[-360, 360]",
    "end_effector_rpy_deg[]": "[-360, 360]",
    # The arm's own joint limits are checked on its model (station).
    "initial_positions[]": "[-50, 50]",
    "kp": "(0, 1e5]",
    "kd": "[0, 1e4]",
    "effort_limit": "(0, 1e5]",
}
_PLANNER = {
    "narrow_samples": "[0, 10000]",
    "narrow_sigma": "(0, 1]",
    "wide_samples": "[0, 10000]",
    "wide_extent[]": "[0, 2]",
    "connect_radius": "(0, 2]",
    "smoothness_sigma": "(0, 10]",
    "damping": "[0, 100]",
    "pin_radius": "(0, 1]",
    "budget_s": "(0, 3600]",
    "seed": _SEED,
    "time_steps": "[2, 2000]",
    "trust_radius": "(0, 10]",
    "padding": "[0, 0.5]",
    "carried_radius": "(0, 0.5]",
}
_CAMERA = {
    "position[]": _WORLD,
    "target[]": _WORLD,
    "up[]": _WORLD,
    "width": "[16, 4096]",
    "height": "[16, 4096]",
    "fov_y_deg": "(0, 180)",
    "rate": "(0, 240]",
    "noise_sigma": "[0, 255]",
    "blur_sigma": "[0, 50]",
    "drop_probability": "[0, 1)",
    "seed": _SEED,
}


def _prefixed(prefix, table):
    return {f"{prefix}.{k}": v for k, v in table.items()}


LIMITS = {
    **_prefixed("demonstrator", _ARM),
    **_prefixed("imitator", _ARM),
    "demonstration.num_demonstrations": "[1, 50]",
    "demonstration.seed": _SEED,
    "demonstration.sample_rate": "[0.5, 100]",
    "demonstration.placements.*.low[]": _WORLD,
    "demonstration.placements.*.high[]": _WORLD,
    "demonstration.place_height": "[0, 0.5]",
    "demonstration.duration[]": "[1, 120]",
    "demonstration.speed_variation": "[0, 1.5]",
    "demonstration.path_deviation": "[0, 0.1]",
    "demonstration.placement_noise": "[0, 0.05]",
    "demonstration.lift_height": "[0, 0.5]",
    "demonstration.approach_height": "[0, 0.5]",
    **_prefixed("capture.camera", _CAMERA),
    "capture.objects.*.top_height": "[-1, 1]",
    "capture.objects.*.top_length": "[0, 1]",
    "capture.objects.*.cuff_half_width": "[0, 1]",
    "capture.objects.*.cuff_height": "[-1, 1]",
    "capture.objects.*.cuff_length": "[0, 1]",
    "capture.hand_length": "(0, 0.5]",
    "capture.calibration_frames": "[1, 1000]",
    # Spans of a video, seconds from its start (a day at most).
    "video.segments[][]": "[0, 86400]",
    "whiteboard.demonstrated.center.low[]": _WORLD,
    "whiteboard.demonstrated.center.high[]": _WORLD,
    "whiteboard.demonstrated.width[]": "(0, 5]",
    "whiteboard.demonstrated.height[]": "(0, 5]",
    "whiteboard.reproduced.center[]": _WORLD,
    "whiteboard.reproduced.width": "(0, 5]",
    "whiteboard.reproduced.height": "(0, 5]",
    "whiteboard.reproduced.corners[][]": _WORLD,
    "whiteboard.strokes": "[1, 50]",
    "whiteboard.sponge_radius": "(0, 0.5]",
    "whiteboard.contact_tolerance": "(0, 0.1]",
    "whiteboard.approach_distance": "(0, 1]",
    "learning.bandwidth": "[0.01, 10]",
    "learning.relation_variance_floor": "(0, 1]",
    "learning.joint_variance_floor": "(0, 10]",
    "learning.orientation_variance_floor": "(0, 10]",
    **_prefixed("reproduction.planner", _PLANNER),
    "reproduction.placements.*[]": _WORLD,
    "reproduction.damping": "[0, 100]",
    "reproduction.rest_variance": "(0, 1e6]",
    "reproduction.controller_rate": "[1, 10000]",
    "reproduction.max_speed": "(0, 100]",
    "reproduction.max_turn_rate": "(0, 1000]",
    "reproduction.extra_time": "[0, 60]",
    "reproduction.obstacles[].size[]": "(0, 5]",
    "reproduction.obstacles[].position[]": _WORLD,
    "reproduction.obstacles[].appear_time": "[0, 3600]",
    "reproduction.obstacles[].alpha": "(0, 1]",
    "reproduction.obstacles[].beta": "(0, 1]",
    "reproduction.obstacles[].length_scale": "(0, 100]",
    "grasp.reach": "(0, 0.5]",
    "grasp.break_distance": "(0, 1]",
    "success.placement_tolerance": "(0, 1]",
    "success.upright_tolerance_deg": "(0, 180]",
    "success.min_coverage": "[0, 1]",
    "time_step": "[1e-5, 0.01]",
}

_INTERVAL = re.compile(r"^([\[(])\s*([^,]+),\s*([^\])]+)([\])])$")


def parse_interval(text):
    """(low, high, low_closed, high_closed) of "[a, b)" and the like."""
    match = _INTERVAL.match(text)
    if match is None:
        raise ValueError(f"not an interval: {text!r}")
    opening, low, high, closing = match.groups()
    return float(low), float(high), opening == "[", closing == "]"


def _inside(value, interval):
    low, high, low_closed, high_closed = parse_interval(interval)
    above = value >= low if low_closed else value > low
    below = value <= high if high_closed else value < high
    return above and below


def numbers(node, path="", pattern=""):
    """Yields (path, pattern, value) for every number in a scenario tree:
    `path` names the field as a user would ("reproduction.obstacles[0]
    .alpha"), `pattern` as `LIMITS` does ("reproduction.obstacles[]
    .alpha"). Drake's own types (model directives) are not walked."""
    if isinstance(node, bool) or isinstance(node, str):
        return
    if isinstance(node, (int, float)):
        yield path, pattern, node
    elif dataclasses.is_dataclass(node):
        if not type(node).__module__.startswith("drake_imitation"):
            return
        for field in dataclasses.fields(node):
            if field.name == "directives":
                continue
            yield from numbers(
                getattr(node, field.name),
                _join(path, field.name),
                _join(pattern, field.name),
            )
    elif isinstance(node, (list, tuple)):
        for i, item in enumerate(node):
            yield from numbers(item, f"{path}[{i}]", f"{pattern}[]")
    elif isinstance(node, dict):
        for key, item in node.items():
            yield from numbers(item, _join(path, str(key)), _join(pattern, "*"))


def _join(prefix, name):
    return f"{prefix}.{name}" if prefix else name


def check_numbers(scenario, where):
    """Every number finite and inside its `LIMITS` range.

    Raises:
        ScenarioError: naming the field, the value and the range.
    """
    for path, pattern, value in numbers(scenario):
        if not math.isfinite(value):
            raise ScenarioError(
                f"{where}: {path}: must be a finite number, got {value!r}"
            )
        interval = LIMITS.get(pattern)
        if interval is not None and not _inside(value, interval):
            raise ScenarioError(
                f"{where}: {path}: {value!r} is outside its range "
                f"{interval} (drake_imitation/station/limits.py)"
            )
