"""Demonstrations recorded elsewhere, as CSV files: one file, one
demonstration.

The first row names the columns (in any order); every other row is one
sample. Units are seconds, metres and radians.

    time                      sample time, s, strictly increasing
    hand_x, hand_y, hand_z    the end effector's position in the world
    hand_qw ... hand_qz       optional: its rotation, a unit quaternion
    <object>_x, _y, _z        one object's position (a triple per object)
    <object>_qw ... _qz       optional: that object's rotation
    joint_0 ... joint_<m-1>   optional: joint angles, rad (0-based, contiguous)
    gripper                   optional: the gripper command in [0, 1]

A quaternion is all four columns or none. Any other column is refused by
name, so a misspelt column is never silently dropped. Every error names
the file, and the line (counted from 1, the header is line 1), the row
(counted from 0, the index into `Demonstration.time`) and the column.
"""

import csv
import io
import math
import re

import numpy as np

from drake_imitation.core.demonstration import (
    Demonstration,
    first_non_increasing,
)
from drake_imitation.core.io.atomic_files import write_text_atomic
from drake_imitation.errors import DemonstrationError

#: The end effector's column prefix.
HAND = "hand"
_POSITION_AXES = ("x", "y", "z")
_QUATERNION_AXES = ("qw", "qx", "qy", "qz")
_JOINT = re.compile(r"joint_(0|[1-9][0-9]*)")
_FRAME_COLUMN = re.compile(r"(.+)_(x|y|z|qw|qx|qy|qz)")


def _columns(path, header):
    """The column layout of a header row.

    Returns:
        A dict: "time" is the time column's index; "frames" maps frame
        name (HAND first, then the objects in the order of their first
        column) -> {axis: column index}; "joints"
        is the list of joint column indices by joint number; "gripper" the
        gripper's column index or None.

    Raises:
        DemonstrationError: A column is unknown, duplicated or incomplete.
    """
    seen = {}
    frames = {HAND: {}}
    joints = {}
    gripper = None
    for index, name in enumerate(header):
        where = f"{path}: column {index + 1} {name!r}"
        if name in seen:
            raise DemonstrationError(f"{where} repeats column {seen[name] + 1}")
        seen[name] = index
        if name == "time":
            pass
        elif name == "gripper":
            gripper = index
        elif match := _JOINT.fullmatch(name):
            joints[int(match.group(1))] = index
        elif match := _FRAME_COLUMN.fullmatch(name):
            frame, axis = match.groups()
            frames.setdefault(frame, {})[axis] = index
        else:
            raise DemonstrationError(
                f"{where} is unknown (expected time, hand_x/y/z, "
                "hand_qw/qx/qy/qz, <object>_x/y/z, <object>_qw/qx/qy/qz, "
                "joint_<i>, gripper)"
            )
    if "time" not in seen:
        raise DemonstrationError(f"{path}: missing column 'time'")
    for frame, axes in frames.items():
        for axis in _POSITION_AXES:
            if axis not in axes:
                raise DemonstrationError(
                    f"{path}: missing column {frame}_{axis!s}"
                    + ("" if frame == HAND else f" (object {frame!r})")
                )
        present = [a for a in _QUATERNION_AXES if a in axes]
        if present and len(present) != len(_QUATERNION_AXES):
            missing = [
                f"{frame}_{a}" for a in _QUATERNION_AXES if a not in axes
            ]
            raise DemonstrationError(
                f"{path}: {frame}'s rotation has columns "
                f"{[f'{frame}_{a}' for a in present]} but not {missing} (a "
                "quaternion is all four columns qw, qx, qy, qz or none)"
            )
    missing = sorted(set(range(len(joints))) ^ set(joints))
    if missing:
        raise DemonstrationError(
            f"{path}: joint columns must be joint_0 ... joint_{len(joints) - 1}"
            f" (0-based, contiguous); joint_{missing[0]} is missing"
        )
    return {
        "time": seen["time"],
        "frames": frames,
        "joints": [joints[i] for i in range(len(joints))],
        "gripper": gripper,
    }


def _parse_rows(path, header, reader):
    """The cells of every data row as floats, shape (T, len(header))."""
    rows = []
    blank = None
    for row in reader:
        line = reader.line_num
        k = len(rows)
        if not row or all(not cell.strip() for cell in row):
            blank = line if blank is None else blank
            continue  # blank lines may end the file
        if blank is not None:
            raise DemonstrationError(
                f"{path}, line {blank}: a blank line before the data ends"
            )
        if len(row) != len(header):
            raise DemonstrationError(
                f"{path}, line {line} (row {k}): {len(row)} cells but the "
                f"header has {len(header)} columns"
            )
        values = []
        for name, cell in zip(header, row, strict=True):
            try:
                value = float(cell)
            except ValueError:
                raise DemonstrationError(
                    f"{path}, line {line} (row {k}), column {name}: "
                    f"{cell!r} is not a number"
                ) from None
            if not math.isfinite(value):
                raise DemonstrationError(
                    f"{path}, line {line} (row {k}), column {name}: "
                    f"{cell.strip()} (every cell must be a finite number)"
                )
            values.append(value)
        rows.append(values)
    return np.array(rows, dtype=np.float64).reshape(-1, len(header))


def read_csv_demonstration(path):
    """Reads one demonstration from a CSV file (see the module docstring).

    Args:
        path: The `.csv` file.

    Returns:
        The `Demonstration`; its objects in the order of their first
        column, with the orientations the file has.

    Raises:
        DemonstrationError: A column is unknown, missing, repeated or an
            incomplete quaternion; a cell is not a finite number; a row has
            another number of cells; time does not increase; fewer than 2
            rows; or the values are otherwise invalid (a gripper command
            outside [0, 1], a quaternion not of unit norm). The message
            names the file, and the line, row and column where it applies.
        OSError: The file cannot be read.
    """
    with open(path, newline="") as f:
        reader = csv.reader(f)
        header = [name.strip() for name in next(reader, [])]
        if not header:
            raise DemonstrationError(f"{path}: empty file (no header row)")
        layout = _columns(path, header)
        cells = _parse_rows(path, header, reader)
    time = cells[:, layout["time"]]
    k = first_non_increasing(time)
    if k is not None:
        raise DemonstrationError(
            f"{path}, line {k + 2} (row {k}), column time: {time[k]} s is "
            f"not greater than {time[k - 1]} s on the row before (time must "
            "be strictly increasing)"
        )

    def frame(name):
        axes = layout["frames"][name]
        position = cells[:, [axes[a] for a in _POSITION_AXES]]
        if "qw" not in axes:
            return position, None
        return position, cells[:, [axes[a] for a in _QUATERNION_AXES]]

    hand, orientation = frame(HAND)
    objects, object_orientations = {}, {}
    for name in layout["frames"]:
        if name != HAND:
            objects[name], quaternions = frame(name)
            if quaternions is not None:
                object_orientations[name] = quaternions
    try:
        return Demonstration(
            time,
            hand,
            objects,
            joints=cells[:, layout["joints"]] if layout["joints"] else None,
            gripper=(
                None
                if layout["gripper"] is None
                else cells[:, layout["gripper"]]
            ),
            orientation=orientation,
            object_orientations=object_orientations,
        )
    except DemonstrationError as e:
        raise DemonstrationError(f"{path}: {e} (row k is line k + 2)") from None


def csv_header(demo):
    """The column names `write_csv_demonstration` writes for `demo`."""
    columns = ["time"]

    def frame(name, has_rotation):
        columns.extend(f"{name}_{a}" for a in _POSITION_AXES)
        if has_rotation:
            columns.extend(f"{name}_{a}" for a in _QUATERNION_AXES)

    frame(HAND, demo.orientation is not None)
    for name in demo.object_names:
        frame(name, name in demo.object_orientations)
    columns.extend(f"joint_{i}" for i in range(demo.num_joints))
    if demo.gripper is not None:
        columns.append("gripper")
    return columns


def write_csv_demonstration(demo, path):
    """Writes `demo` to a CSV file that `read_csv_demonstration` reads back
    exactly (every value in its shortest round-trip form), atomically.

    Args:
        demo: The `Demonstration`.
        path: The `.csv` file to write.

    Raises:
        DemonstrationError: An object's name would not read back as itself
            (it is "hand", or begins or ends with a space).
    """
    header = csv_header(demo)
    try:
        names = [n for n in _columns(path, header)["frames"] if n != HAND]
    except DemonstrationError:
        names = None
    if names != list(demo.object_names):
        raise DemonstrationError(
            f"{path}: objects {list(demo.object_names)} cannot be written as "
            "CSV columns that read back as the same objects (an object may "
            "not be named 'hand' nor have spaces at its ends)"
        )
    parts = [demo.time[:, None], demo.end_effector]
    if demo.orientation is not None:
        parts.append(demo.orientation)
    for name in demo.object_names:
        parts.append(demo.objects[name])
        if name in demo.object_orientations:
            parts.append(demo.object_orientations[name])
    if demo.joints is not None:
        parts.append(demo.joints)
    if demo.gripper is not None:
        parts.append(demo.gripper[:, None])
    text = io.StringIO()
    writer = csv.writer(text, lineterminator="\n")
    writer.writerow(header)
    writer.writerows(
        [repr(float(v)) for v in row] for row in np.concatenate(parts, axis=1)
    )
    write_text_atomic(path, text.getvalue())
