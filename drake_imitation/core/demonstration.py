"""One recorded demonstration of a task (Sec. IV-A), and its `.npz` file.

A demonstration holds, per sample, the demonstrator's end-effector position,
the position of every object of the scene, and optionally the demonstrator's
joint angles, gripper command, the end effector's orientation in the world
and the orientations of the objects whose frames are known (unit
quaternions (w, x, y, z), see `rotations`). Everything is validated on
construction, so code further down the pipeline can rely on finite,
consistent arrays.

The file is a versioned `.npz` (`npz_files`), like the task model's.
"""

import os
import types
from collections.abc import Mapping, Sequence

import numpy as np
from numpy.typing import ArrayLike

from drake_imitation.core.io.npz_files import read_versioned_npz, write_npz
from drake_imitation.core.rotations import (
    interpolate_rotations,
    matrix_to_quaternion,
    quaternion_to_matrix,
    unit_quaternions,
)
from drake_imitation.errors import DemonstrationError, ModelFileError

#: Version of the demonstration `.npz` layout written by `Demonstration.save`
#: (2: optional orientations).
FORMAT_VERSION = 2
#: The versions `Demonstration.load` reads (1: positions only).
READABLE_VERSIONS = (1, 2)
#: How far a quaternion's norm may be from 1 (it is then normalised).
QUATERNION_NORM_TOLERANCE = 1e-3
#: The name of the frame of the end effector's own orientation track; no
#: object with an orientation may have it.
WORLD = "world"
#: The `kind` tag of a demonstration file.
KIND = "drake_imitation.Demonstration"

_OBJECT_PREFIX = "object/"
_OBJECT_ORIENTATION_PREFIX = "object_orientation/"
#: The longest demonstration accepted, seconds (the learned model's grid
#: and the reproduction scale with it).
MAX_DURATION_S = 3600.0
#: The most samples a demonstration is resampled to (`alignment.
#: normalize_time`, the bag reader): an hour at about 280 Hz.
MAX_RESAMPLED_SAMPLES = 1_000_000


def _format_index(index):
    return "[" + ", ".join(str(int(i)) for i in index) + "]"


def as_float_array(value, field, error=DemonstrationError):
    """Returns `value` as a new float64 array, or raises naming `field`."""
    try:
        raw = np.asarray(value)
    except (TypeError, ValueError) as e:
        raise error(f"{field} is not a numeric array ({e})") from None
    if raw.dtype.kind not in "biuf":
        raise error(f"{field} must hold real numbers, got dtype {raw.dtype}")
    return np.array(raw, dtype=np.float64)


def _check_finite(array, field, error=DemonstrationError):
    """Raises naming the first NaN or infinite entry of `array`."""
    bad = ~np.isfinite(array)
    if bad.any():
        index = tuple(np.argwhere(bad)[0])
        value = array[index]
        what = "NaN" if np.isnan(value) else f"{value}"
        raise error(f"{field}{_format_index(index)} is {what}")


def first_non_increasing(time):
    """The first index k with time[k] <= time[k - 1], or None."""
    bad = np.flatnonzero(np.diff(time) <= 0)
    return int(bad[0]) + 1 if bad.size else None


def _check_time(time, field="time", error=DemonstrationError):
    """Validates a time axis: 1-D, at least 2 samples, finite, increasing.

    Args:
        time: The candidate time axis, seconds.
        field: The name used in error messages.
        error: The exception class raised.

    Returns:
        The time axis as a new float64 array, shape (T,).
    """
    time = as_float_array(time, field, error)
    if time.ndim != 1:
        raise error(f"{field} must have shape (T,), got {time.shape}")
    if time.shape[0] < 2:
        raise error(f"{field} needs at least 2 samples, got {time.shape[0]}")
    _check_finite(time, field, error)
    if time[-1] - time[0] > MAX_DURATION_S:
        raise error(
            f"{field} spans {time[-1] - time[0]:.6g} s; a demonstration "
            f"lasts at most {MAX_DURATION_S:.0f} s"
        )
    k = first_non_increasing(time)
    if k is not None:
        raise error(
            f"{field}[{k}] = {time[k]} s is not greater than "
            f"{field}[{k - 1}] = {time[k - 1]} s (time must be strictly "
            "increasing)"
        )
    return time


def _check_samples(value, field, num_samples, width):
    """Validates a (T, width) array (width None: any width >= 1)."""
    array = as_float_array(value, field)
    expected = f"(T, {width})" if width is not None else "(T, m)"
    if array.ndim != 2 or (width is not None and array.shape[1] != width):
        raise DemonstrationError(
            f"{field} must have shape {expected}, got {array.shape}"
        )
    if array.shape[1] < 1:
        raise DemonstrationError(f"{field} has no columns")
    if array.shape[0] != num_samples:
        raise DemonstrationError(
            f"{field} has {array.shape[0]} samples but time has {num_samples}"
        )
    _check_finite(array, field)
    return array


def _check_quaternions(value, field, num_samples):
    """Validates a (T, 4) array of quaternions and normalises each row.

    Returns:
        A new float64 array, shape (T, 4), every row of norm 1.
    """
    array = _check_samples(value, field, num_samples, 4)
    norms = np.linalg.norm(array, axis=1)
    bad = np.abs(norms - 1.0) > QUATERNION_NORM_TOLERANCE
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        raise DemonstrationError(
            f"{field}[{k}] has norm {norms[k]:.6g}; a unit quaternion "
            f"(w, x, y, z) needs norm 1 (within {QUATERNION_NORM_TOLERANCE})"
        )
    return unit_quaternions(array)


def _read_only(array):
    array.flags.writeable = False
    return array


class Demonstration:
    """A demonstration: sampled end-effector, object, joint, gripper and
    (optionally) orientation trajectories.

    All arrays are validated on construction, copied, and exposed read-only.

    Args:
        time: Sample times, shape (T,), seconds, strictly increasing, T >= 2.
        end_effector: End-effector positions, shape (T, 3), metres.
        objects: Mapping object name (non-empty string) -> object positions,
            shape (T, 3), metres. Copied; may be empty.
        joints: Demonstrator joint angles, shape (T, m), radians, or None.
        gripper: Gripper command, shape (T,), in [0, 1] (1 = closed), or
            None.
        orientation: The end effector's rotation in the world, unit
            quaternions (w, x, y, z), shape (T, 4), or None. Each norm must
            be within `QUATERNION_NORM_TOLERANCE` of 1 (it is normalised).
        object_orientations: Mapping object name -> that object's rotation
            in the world, quaternions (w, x, y, z), shape (T, 4), for the
            objects whose frames are known (each name one of `objects`, not
            "world"); None or empty for none.

    Raises:
        DemonstrationError: A field has the wrong type or shape, a NaN or
            infinite entry, time is not strictly increasing, fewer than 2
            samples, the gripper command leaves [0, 1], a quaternion is not
            of unit norm, or an orientation names an unknown object. The
            message names the field and the first bad index.
    """

    def __init__(
        self,
        time: ArrayLike,
        end_effector: ArrayLike,
        objects: Mapping[str, ArrayLike],
        joints: ArrayLike | None = None,
        gripper: ArrayLike | None = None,
        orientation: ArrayLike | None = None,
        object_orientations: Mapping[str, ArrayLike] | None = None,
    ) -> None:
        time = _check_time(time)
        num_samples = time.shape[0]
        end_effector = _check_samples(
            end_effector, "end_effector", num_samples, 3
        )
        if not isinstance(objects, Mapping):
            raise DemonstrationError(
                "objects must be a mapping name -> (T, 3) array, got "
                f"{type(objects).__name__}"
            )
        checked = {}
        for name, positions in objects.items():
            if not isinstance(name, str) or not name:
                raise DemonstrationError(
                    f"objects has an invalid name {name!r} (names must be "
                    "non-empty strings)"
                )
            checked[name] = _read_only(
                _check_samples(positions, f"objects[{name!r}]", num_samples, 3)
            )
        if joints is not None:
            joints = _read_only(
                _check_samples(joints, "joints", num_samples, None)
            )
        if gripper is not None:
            gripper = as_float_array(gripper, "gripper")
            if gripper.ndim != 1:
                raise DemonstrationError(
                    f"gripper must have shape (T,), got {gripper.shape}"
                )
            if gripper.shape[0] != num_samples:
                raise DemonstrationError(
                    f"gripper has {gripper.shape[0]} samples but time has "
                    f"{num_samples}"
                )
            _check_finite(gripper, "gripper")
            outside = (gripper < 0.0) | (gripper > 1.0)
            if outside.any():
                k = int(np.flatnonzero(outside)[0])
                raise DemonstrationError(
                    f"gripper[{k}] = {gripper[k]} is outside [0, 1]"
                )
            gripper = _read_only(gripper)
        if orientation is not None:
            orientation = _read_only(
                _check_quaternions(orientation, "orientation", num_samples)
            )
        self._object_orientations = self._check_object_orientations(
            object_orientations, checked, num_samples
        )
        self._orientation = orientation
        self._time = _read_only(time)
        self._end_effector = _read_only(end_effector)
        self._objects = checked
        self._joints = joints
        self._gripper = gripper

    @staticmethod
    def _check_object_orientations(value, objects, num_samples):
        if value is None:
            return {}
        if not isinstance(value, Mapping):
            raise DemonstrationError(
                "object_orientations must be a mapping name -> (T, 4) array,"
                f" got {type(value).__name__}"
            )
        checked = {}
        for name, quaternions in value.items():
            if name not in objects:
                raise DemonstrationError(
                    f"object_orientations[{name!r}]: no such object (the "
                    f"objects are {sorted(objects)})"
                )
            if name == WORLD:
                raise DemonstrationError(
                    f"object_orientations[{name!r}]: {WORLD!r} names the "
                    "end effector's orientation track; rename the object"
                )
            checked[name] = _read_only(
                _check_quaternions(
                    quaternions, f"object_orientations[{name!r}]", num_samples
                )
            )
        return checked

    @property
    def time(self):
        """Sample times, shape (T,), seconds (read-only)."""
        return self._time

    @property
    def end_effector(self):
        """End-effector positions, shape (T, 3), metres (read-only)."""
        return self._end_effector

    @property
    def objects(self):
        """Read-only mapping name -> positions, shape (T, 3), metres."""
        return types.MappingProxyType(self._objects)

    @property
    def joints(self):
        """Joint angles, shape (T, m), radians (read-only), or None."""
        return self._joints

    @property
    def gripper(self):
        """Gripper command, shape (T,), in [0, 1] (read-only), or None."""
        return self._gripper

    @property
    def orientation(self):
        """End-effector rotation in the world, unit quaternions (w, x, y, z),
        shape (T, 4) (read-only), or None."""
        return self._orientation

    @property
    def object_orientations(self):
        """Read-only mapping object name -> that object's rotation in the
        world, unit quaternions (w, x, y, z), shape (T, 4); empty for none."""
        return types.MappingProxyType(self._object_orientations)

    @property
    def num_samples(self):
        """The number of samples T."""
        return self._time.shape[0]

    @property
    def duration(self):
        """Time from the first to the last sample, seconds."""
        return float(self._time[-1] - self._time[0])

    @property
    def object_names(self):
        """The object names, in the order given on construction."""
        return tuple(self._objects)

    @property
    def num_joints(self):
        """The number of joints m, or 0 without joints."""
        return 0 if self._joints is None else self._joints.shape[1]

    def __repr__(self):
        return (
            f"Demonstration(num_samples={self.num_samples}, "
            f"duration={self.duration:.3f} s, "
            f"objects={list(self.object_names)}, "
            f"num_joints={self.num_joints}, "
            f"gripper={self._gripper is not None}, "
            f"orientation={self._orientation is not None}, "
            f"object_orientations={list(self._object_orientations)})"
        )

    def resampled(self, time):
        """Returns this demonstration linearly interpolated at `time`.

        Args:
            time: New sample times, shape (N,), seconds, strictly increasing,
                N >= 2, within [self.time[0], self.time[-1]] (up to 1e-9
                relative rounding, which is clamped).

        Returns:
            A new `Demonstration` with `time` as its time axis; every field
            (end effector, objects, joints, gripper) is interpolated
            linearly, the orientations by slerp (the geodesic between
            neighbouring samples).

        Raises:
            DemonstrationError: `time` is invalid or leaves the range.
        """
        time = _check_time(time, "resampled time")
        t0, t1 = float(self._time[0]), float(self._time[-1])
        tolerance = 1e-9 * max(1.0, abs(t0), abs(t1))
        outside = (time < t0 - tolerance) | (time > t1 + tolerance)
        if outside.any():
            k = int(np.flatnonzero(outside)[0])
            raise DemonstrationError(
                f"resampled time[{k}] = {time[k]} s is outside the "
                f"demonstration's range [{t0}, {t1}] s"
            )
        time = np.clip(time, t0, t1)
        k = np.searchsorted(self._time, time, side="right") - 1
        k = np.clip(k, 0, self.num_samples - 2)
        weight = (time - self._time[k]) / (self._time[k + 1] - self._time[k])

        def lerp(values):
            w = weight.reshape((-1,) + (1,) * (values.ndim - 1))
            return values[k] + w * (values[k + 1] - values[k])

        def slerp(quaternions):
            return matrix_to_quaternion(
                interpolate_rotations(
                    self._time, quaternion_to_matrix(quaternions), time
                )
            )

        return Demonstration(
            time,
            lerp(self._end_effector),
            {name: lerp(x) for name, x in self._objects.items()},
            joints=None if self._joints is None else lerp(self._joints),
            gripper=(
                None
                if self._gripper is None
                else np.clip(lerp(self._gripper), 0.0, 1.0)
            ),
            orientation=(
                None if self._orientation is None else slerp(self._orientation)
            ),
            object_orientations={
                name: slerp(q) for name, q in self._object_orientations.items()
            },
        )

    def retimed(self, time: ArrayLike) -> "Demonstration":
        """Returns the same samples at other times.

        Args:
            time: The new sample times, shape (T,), seconds, strictly
                increasing (T is this demonstration's `num_samples`).

        Returns:
            A new `Demonstration` with every field of this one and `time`.

        Raises:
            DemonstrationError: `time` is invalid or of another length.
        """
        return Demonstration(
            time,
            self._end_effector,
            self._objects,
            joints=self._joints,
            gripper=self._gripper,
            orientation=self._orientation,
            object_orientations=self._object_orientations,
        )

    def save(self, path: str | os.PathLike) -> None:
        """Writes this demonstration to a `.npz` file, atomically.

        The archive holds `kind` ("drake_imitation.Demonstration"),
        `format_version` (2), `time`, `end_effector`, `object/<name>` per
        object, `joints`, `gripper` and `orientation` when present, and
        `object_orientation/<name>` per object with an orientation.

        Args:
            path: The file to write (conventionally ending in `.npz`).
        """
        arrays = {"time": self._time, "end_effector": self._end_effector}
        for name, positions in self._objects.items():
            arrays[_OBJECT_PREFIX + name] = positions
        if self._joints is not None:
            arrays["joints"] = self._joints
        if self._gripper is not None:
            arrays["gripper"] = self._gripper
        if self._orientation is not None:
            arrays["orientation"] = self._orientation
        for name, quaternions in self._object_orientations.items():
            arrays[_OBJECT_ORIENTATION_PREFIX + name] = quaternions
        write_npz(path, KIND, FORMAT_VERSION, arrays)

    @classmethod
    def load(cls, path: str | os.PathLike) -> "Demonstration":
        """Reads and validates a demonstration written by `save`.

        Reads format versions 1 (no orientations) and 2.

        Args:
            path: The `.npz` file.

        Returns:
            The `Demonstration`.

        Raises:
            ModelFileError: The file is missing, not an `.npz` archive,
                corrupt, of another kind or format version, lacks a key or
                has an unexpected one.
            DemonstrationError: The arrays are read but invalid (NaN, shape,
                order); the message starts with the file name.
        """
        version, arrays = read_versioned_npz(path, KIND, READABLE_VERSIONS)
        for key in ("time", "end_effector"):
            if key not in arrays:
                raise ModelFileError(f"{path}: missing key {key!r}")
        objects = {}
        object_orientations = {}
        for key in list(arrays):
            if key.startswith(_OBJECT_PREFIX):
                objects[key[len(_OBJECT_PREFIX) :]] = arrays.pop(key)
            elif version >= 2 and key.startswith(_OBJECT_ORIENTATION_PREFIX):
                name = key[len(_OBJECT_ORIENTATION_PREFIX) :]
                object_orientations[name] = arrays.pop(key)
        known = {"time", "end_effector", "joints", "gripper"}
        if version >= 2:
            known.add("orientation")
        unexpected = sorted(set(arrays) - known)
        if unexpected:
            raise ModelFileError(f"{path}: unexpected keys {unexpected}")
        try:
            return cls(
                arrays["time"],
                arrays["end_effector"],
                objects,
                joints=arrays.get("joints"),
                gripper=arrays.get("gripper"),
                orientation=arrays.get("orientation"),
                object_orientations=object_orientations,
            )
        except DemonstrationError as e:
            raise DemonstrationError(f"{path}: {e}") from None

    @classmethod
    def from_csv(cls, path: str | os.PathLike) -> "Demonstration":
        """Reads a demonstration recorded elsewhere from a CSV file.

        The columns are `time`, `hand_x/y/z`, optionally `hand_qw/qx/qy/qz`,
        per object `<object>_x/y/z` and optionally `<object>_qw/qx/qy/qz`,
        optionally `joint_0 ...` and `gripper` (s, m, rad; see
        `io.csv_recordings`).

        Args:
            path: The `.csv` file.

        Returns:
            The `Demonstration`.

        Raises:
            DemonstrationError: A column is unknown or missing, a cell is
                not a finite number, time does not increase, or a value is
                invalid; the message names the file, line, row and column.
            OSError: The file cannot be read.
        """
        from drake_imitation.core.io.csv_recordings import (
            read_csv_demonstration,
        )

        return read_csv_demonstration(path)

    def to_csv(self, path: str | os.PathLike) -> None:
        """Writes this demonstration as a CSV file that `from_csv` reads
        back exactly, atomically.

        Args:
            path: The `.csv` file to write.

        Raises:
            DemonstrationError: An object's name cannot be a CSV column
                prefix that reads back as itself (it is "hand").
        """
        from drake_imitation.core.io.csv_recordings import (
            write_csv_demonstration,
        )

        write_csv_demonstration(self, path)


def _count(n, noun):
    return f"no {noun}s" if n == 0 else f"{n} {noun}" + ("s" if n > 1 else "")


def _has_gripper(demo):
    return "has a" if demo.gripper is not None else "has no"


def check_compatible(demos):
    """Checks that demonstrations can be aligned and learned together.

    All must be `Demonstration`s with the same object names (in any order),
    all or none with joints (then the same number m), all or none with a
    gripper command, all or none with an end-effector orientation, and
    orientations for the same objects.

    Args:
        demos: A non-empty sequence of `Demonstration`.

    Returns:
        The demonstrations as a list.

    Raises:
        DemonstrationError: Naming the first offending demonstration index
            and what differs from demonstration 0.
    """
    if isinstance(demos, (Demonstration, str, bytes)) or not isinstance(
        demos, Sequence
    ):
        raise DemonstrationError(
            "demonstrations must be a sequence of Demonstration, got "
            f"{type(demos).__name__}"
        )
    demos = list(demos)
    if not demos:
        raise DemonstrationError("no demonstrations given (need at least 1)")
    for k, demo in enumerate(demos):
        if not isinstance(demo, Demonstration):
            raise DemonstrationError(
                f"demonstration {k} is a {type(demo).__name__}, not a "
                "Demonstration"
            )
    first = demos[0]
    names = set(first.object_names)
    for k, demo in enumerate(demos[1:], start=1):
        other = set(demo.object_names)
        if other != names:
            details = []
            if names - other:
                details.append(f"missing {sorted(names - other)}")
            if other - names:
                details.append(f"extra {sorted(other - names)}")
            raise DemonstrationError(
                f"demonstration {k} has objects {sorted(other)} but "
                f"demonstration 0 has {sorted(names)} "
                f"({', '.join(details)})"
            )
        if demo.num_joints != first.num_joints:
            raise DemonstrationError(
                f"demonstration {k} has {_count(demo.num_joints, 'joint')} "
                "but demonstration 0 has "
                f"{_count(first.num_joints, 'joint')}"
            )
        if (demo.gripper is None) != (first.gripper is None):
            raise DemonstrationError(
                f"demonstration {k} {_has_gripper(demo)} gripper command "
                f"but demonstration 0 {_has_gripper(first)} gripper command"
            )
        if (demo.orientation is None) != (first.orientation is None):
            raise DemonstrationError(
                f"demonstration {k} {_has_orientation(demo)} end-effector "
                f"orientation but demonstration 0 {_has_orientation(first)}"
            )
        other = set(demo.object_orientations)
        if other != set(first.object_orientations):
            raise DemonstrationError(
                f"demonstration {k} has orientations of objects "
                f"{sorted(other)} but demonstration 0 of "
                f"{sorted(first.object_orientations)}"
            )
    return demos


def _has_orientation(demo):
    return "has an" if demo.orientation is not None else "has no"
