"""Learning a task (Sec. IV-B, IV-C): the demonstrations aligned by DDTW,
then every relation, the joints and the gripper smoothed into time-indexed
Gaussians, and the end effector's orientations into rotation tracks
(`learn_task`)."""

import functools
import itertools
import math
from collections.abc import Sequence

import numpy as np

from drake_imitation.core import alignment
from drake_imitation.core.demonstration import (
    WORLD,
    Demonstration,
    check_compatible,
)
from drake_imitation.core.local_polynomial import (
    local_polynomial_mean_variance,
    local_polynomial_rotation_mean_variance,
)
from drake_imitation.core.parzen import (
    check_positive,
    parzen_mean_variance,
    parzen_rotation_mean_variance,
)
from drake_imitation.core.relations import (
    MAX_GRID_POINTS,
    GaussianTrack,
    RotationTrack,
    TaskModel,
)
from drake_imitation.core.rotations import quaternion_to_matrix
from drake_imitation.errors import (
    DemonstrationError,
    ImitationError,
)


def _local_polynomial(degree):
    return (
        functools.partial(local_polynomial_mean_variance, degree=degree),
        functools.partial(
            local_polynomial_rotation_mean_variance, degree=degree
        ),
    )


#: The estimators `learn_task` offers: name -> (vector estimator, rotation
#: estimator), each with the signature of `parzen.parzen_mean_variance`.
#: "local_linear" has no lag where a motion is still moving at the ends of
#: the time axis; "local_quadratic", the default, has no curvature bias
#: there either (`local_polynomial`); "parzen" is the paper's Eq. 7-9
#: exactly. The default was measured against the others: the leave-one-out
#: study of `experiments.leave_one_out` (end errors 2.2, 9.2 and 19 mm)
#: and every shipped scenario (coverage of the whiteboards up 0.01-0.02,
#: every other metric within 0.6 mm).
ESTIMATORS = {
    "local_linear": _local_polynomial(1),
    "local_quadratic": _local_polynomial(2),
    "parzen": (parzen_mean_variance, parzen_rotation_mean_variance),
}
DEFAULT_ESTIMATOR = "local_quadratic"


def _check_floor(value, name):
    try:
        value = float(value)
    except (TypeError, ValueError):
        raise ImitationError(
            f"{name} must be a number, got {value!r}"
        ) from None
    if not (math.isfinite(value) and value >= 0.0):
        raise ImitationError(f"{name} must be >= 0, got {value}")
    return value


# The learned tracks' grid: at most relations.MAX_GRID_POINTS times, and
# this many Parzen weights (grid times x samples, one float each) in the
# kernel matrix.


MAX_KERNEL_ELEMENTS = 50_000_000


def _check_bandwidth_fits(bandwidth, times):
    """The Parzen window must be narrower than the task and wide enough to
    reach a sample from every time between two of them."""
    duration = float(times[-1] - times[0])
    if bandwidth > duration / 2:
        raise ImitationError(
            f"bandwidth {bandwidth:.6g} s is more than half the reference "
            f"demonstration ({duration:.6g} s): the window would average "
            f"the whole task into one mean"
        )
    spacing = float(np.max(np.diff(times)))
    if bandwidth < spacing / 20:
        raise ImitationError(
            f"bandwidth {bandwidth:.6g} s is under a twentieth of the "
            f"largest sample spacing ({spacing:.6g} s): between samples the"
            f" Parzen window would hold no weight"
        )


def learn_task(
    demos: Sequence[Demonstration],
    bandwidth: float = 0.2,
    align: bool = True,
    relation_variance_floor: float = 1e-5,
    joint_variance_floor: float = 1e-4,
    gripper_variance_floor: float = 1e-4,
    grid_step: float | None = None,
    orientation: bool = True,
    orientation_variance_floor: float = 1e-3,
    estimator: str = DEFAULT_ESTIMATOR,
) -> TaskModel:
    """Learns a `TaskModel` from demonstrations (Sec. IV-B and IV-C).

    1. Validates the demonstrations (`check_compatible`).
    2. With `align=True` and more than one demonstration, maps all onto the
       medoid's time axis with DDTW (`alignment.align`, on speed-normalised
       shape features; see `drake_imitation.core.alignment`). With `align=False`
       the demonstrations must already share a time axis: the same number of
       samples and the same times measured from each one's first sample
       (within 1 us); they are not resampled (use
       `Demonstration.resampled` beforehand if needed). The reference is then
       demonstration 0.
    3. For every object the relation samples l = x_i - x_E, and the joint
       angles and gripper command, are smoothed into time-indexed means and
       variances on the grid 0, step, ..., duration of model time (time
       from the reference's first sample), by the `estimator`: the Parzen
       weights of Eq. 8 in a local parabola ("local_quadratic", the
       default: no lag and no curvature bias at the two ends of the time
       axis), in a local straight line ("local_linear": no lag), or the
       paper's locally constant Eq. 7-9 ("parzen").
    4. With `orientation=True` and demonstrations that carry an
       end-effector orientation, the rotation tracks (`RotationTrack`) on
       the same grid, from the same aligned demonstrations, by the same
       estimator on SO(3): "world" of R_WE, and for
       every object with `object_orientations` that object's track of
       R_OE = R_WO^T R_WE.
    5. Each variance is raised to its floor: variance = max(variance, floor),
       so a relation all demonstrations agree on never becomes infinitely
       stiff.

    Args:
        demos: A non-empty sequence of `Demonstration`s with the same
            objects, all or none with joints (same m), all or none with a
            gripper command.
        bandwidth: Parzen window size h, seconds, > 0.
        align: Whether to time-align with DDTW first.
        relation_variance_floor: Minimum relation variance, m^2.
        joint_variance_floor: Minimum joint variance, rad^2.
        gripper_variance_floor: Minimum gripper-command variance.
        grid_step: Grid spacing of the learned tracks, seconds; None for
            min(bandwidth / 4, reference duration / (T - 1)). The grid
            spans [0, duration] in equal steps no longer than this.
        orientation: Whether to learn the orientation tracks (when the
            demonstrations have orientations; otherwise none are learned).
        orientation_variance_floor: Minimum per-axis rotation variance,
            rad^2; the default 1e-3 rad^2 is a standard deviation of
            1.8 degrees.
        estimator: "local_quadratic" (the default), "local_linear" or
            "parzen" (`ESTIMATORS`).

    Returns:
        The `TaskModel`; `duration` is the reference's duration.

    Raises:
        DemonstrationError: The demonstrations are incompatible (the message
            names the demonstration index), or with `align=False` their time
            axes differ.
        ImitationError: bandwidth, grid_step, a floor or the estimator is
            invalid; the bandwidth is wider than half the task or too
            narrow for the sample spacing; the grid would exceed
            `MAX_GRID_POINTS` or `MAX_KERNEL_ELEMENTS`.
    """
    bandwidth = check_positive(bandwidth, "bandwidth", " s")
    floors = {
        name: _check_floor(value, name)
        for name, value in (
            ("relation_variance_floor", relation_variance_floor),
            ("joint_variance_floor", joint_variance_floor),
            ("gripper_variance_floor", gripper_variance_floor),
            ("orientation_variance_floor", orientation_variance_floor),
        )
    }
    if grid_step is not None:
        grid_step = check_positive(grid_step, "grid_step", " s")
    if estimator not in ESTIMATORS:
        raise ImitationError(
            f"estimator must be one of {', '.join(ESTIMATORS)}, got "
            f"{estimator!r}"
        )
    vector_estimator, rotation_estimator = ESTIMATORS[estimator]
    demos = check_compatible(demos)
    if align and len(demos) > 1:
        demos = alignment.align(demos)
    elif not align:
        _check_common_time_axis(demos)
    reference = demos[0]
    times = reference.time - reference.time[0]
    duration = float(times[-1])
    _check_bandwidth_fits(bandwidth, times)
    if grid_step is None:
        grid_step = min(bandwidth / 4.0, duration / (len(times) - 1))
    num_steps = max(1, math.ceil(duration / grid_step - 1e-9))
    if num_steps + 1 > MAX_GRID_POINTS or (
        (num_steps + 1) * len(times) > MAX_KERNEL_ELEMENTS
    ):
        raise ImitationError(
            f"the learned grid would have {num_steps + 1} times (duration "
            f"{duration:.6g} s in steps of {grid_step:.3g} s) against "
            f"{len(times)} samples; at most {MAX_GRID_POINTS} times and "
            f"{MAX_KERNEL_ELEMENTS} kernel weights: raise the bandwidth or "
            f"grid_step, or resample the demonstrations"
        )
    grid = np.linspace(0.0, duration, num_steps + 1)

    names = reference.object_names
    channels = [
        np.stack([d.objects[n] - d.end_effector for d in demos]) for n in names
    ]
    if reference.joints is not None:
        channels.append(np.stack([d.joints for d in demos]))
    if reference.gripper is not None:
        channels.append(np.stack([d.gripper[:, None] for d in demos]))
    if channels:
        # One kernel matrix for every channel.
        means, variances = vector_estimator(
            times, np.concatenate(channels, axis=2), grid, bandwidth
        )
    bounds = np.cumsum([0] + [c.shape[2] for c in channels])
    columns = iter(slice(a, b) for a, b in itertools.pairwise(bounds))

    def next_track(floor):
        cols = next(columns)
        return GaussianTrack(
            grid, means[:, cols], np.maximum(variances[:, cols], floor)
        )

    relations = {
        n: next_track(floors["relation_variance_floor"]) for n in names
    }
    joints = gripper = None
    if reference.joints is not None:
        joints = next_track(floors["joint_variance_floor"])
    if reference.gripper is not None:
        gripper = next_track(floors["gripper_variance_floor"])
    orientations = {}
    if orientation and reference.orientation is not None:
        orientations = _learn_orientations(
            demos,
            times,
            grid,
            bandwidth,
            floors["orientation_variance_floor"],
            rotation_estimator,
        )
    return TaskModel(
        duration=duration,
        relations=relations,
        joints=joints,
        gripper=gripper,
        bandwidth=bandwidth,
        num_demonstrations=len(demos),
        orientations=orientations,
        estimator=estimator,
    )


def _learn_orientations(demos, times, grid, bandwidth, floor, estimator):
    """The "world" track of R_WE and, per object with an orientation, the
    track of R_OE = R_WO^T R_WE, from aligned demonstrations.

    Returns:
        A dict frame name -> `RotationTrack` on `grid`.
    """
    world = np.stack([quaternion_to_matrix(d.orientation) for d in demos])
    frames = {WORLD: world}
    for name in demos[0].object_orientations:
        objects = np.stack(
            [quaternion_to_matrix(d.object_orientations[name]) for d in demos]
        )
        frames[name] = np.swapaxes(objects, -1, -2) @ world
    tracks = {}
    for name, rotations in frames.items():
        means, variances = estimator(times, rotations, grid, bandwidth)
        tracks[name] = RotationTrack(grid, means, np.maximum(variances, floor))
    return tracks


def _check_common_time_axis(demos):
    first = demos[0].time - demos[0].time[0]
    for k, demo in enumerate(demos[1:], start=1):
        times = demo.time - demo.time[0]
        if times.shape != first.shape:
            raise DemonstrationError(
                f"demonstration {k} has {times.shape[0]} samples but "
                f"demonstration 0 has {first.shape[0]}; with align=False all "
                "must share one time axis (align them, or resample with "
                "Demonstration.resampled)"
            )
        error = np.abs(times - first)
        if (error > 1e-6).any():
            i = int(np.argmax(error > 1e-6))
            raise DemonstrationError(
                f"demonstration {k}: time[{i}] is {times[i]} s after its "
                f"first sample but {first[i]} s in demonstration 0; with "
                "align=False all must share one time axis"
            )
