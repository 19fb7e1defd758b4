"""The marker rig file: which printed markers a person wears and where the
objects and the table carry theirs (`capture`, `markers`).

A rig file is plain YAML (every length in metres, angles in degrees):

    dictionary: DICT_4X4_50      # OpenCV aruco dictionary of every marker
    marker_size: 0.06            # default side of a black square
    world:                       # markers lying on the table; their poses
      markers:                   # ARE the world frame (z up, against gravity)
      - {id: 18, size: 0.10, position: [0.45, -0.42, 0.72], rpy_deg: [0, 0, 0]}
    arm:
      hand_length: 0.08          # wrist centre to the point between the fingers
      calibration_frames: 10     # frames that calibrate the segment lengths
      shoulder: [0.0, 0.0, 1.12] # optional: else the upper-arm cuff's origin
      base_rpy_deg: [0, 0, 0]    # the torso: x forward, y to the left
      upper_arm: {cuff: {ids: [0, 1, 2, 3], half_width: 0.056,
                         offset: 0.20, size: 0.08}}
      forearm: {cuff: {...}}
      hand: {cuff: {...}}
    objects:
      cup:
        moves: true              # false: it stays put (a target pad)
        markers: [{id: 12, position: [0, 0, 0.051], size: 0.06}]
        cuff: {ids: [13, 14, 15, 16], half_width: 0.042, offset: 0.0,
               direction: up}

A compound (an arm segment or an object) lists single `markers` (pose in
the body frame: `position`, `rpy_deg`, optional `size`) and/or a `cuff`
(4 markers on the faces +x, +y, -x, -y of a square around the body's z
axis, `half_width` from it, `offset` along it: `direction: down`, the
default for the arm, or `up`). The arm's body frames are those of
`models/human_arm.sdf`: origins at the shoulder, elbow and wrist centres,
z along the segment pointing back to the joint above. An object's frame
origin is the point whose position is learned.

`load_rig` maps it onto the tracker's `MarkerSet` (compounds
`upper_arm`, `forearm`, `hand` and one per object) plus the world
compound. Every error names the file and the field.
"""

import dataclasses
from pathlib import Path

import numpy as np
import yaml

from drake_imitation.core.capture.arm_model import rot_x, rot_y, rot_z
from drake_imitation.core.capture.compounds import (
    MarkerCompound,
    cuff_compound,
    transform,
)
from drake_imitation.core.capture.dictionaries import get_dictionary
from drake_imitation.core.capture.rig import MarkerSet
from drake_imitation.errors import CaptureError, ImitationError

#: A rig file is missing, unreadable, or has a bad field.
RigError = CaptureError

#: The arm's compounds, shoulder to hand.
ARM_SEGMENTS = ("upper_arm", "forearm", "hand")
#: Name of the world compound (the table's markers).
WORLD = "world"


@dataclasses.dataclass
class Rig:
    """A marker rig read from a file.

    Attributes:
        marker_set: The tracker's `MarkerSet`: the arm's compounds and the
            objects' (the world markers are not in it).
        world: `MarkerCompound` of the world markers, their poses X_WM in
            the world frame.
        object_names: The objects, in the file's order.
        static_objects: Objects that do not move (`moves: false`).
        hand_length: Wrist centre to the end effector (m).
        calibration_frames: Frames calibrating the segment lengths.
        shoulder: (3,) shoulder centre in the world (m), or None (the
            upper-arm compound's tracked origin).
        R_WB: (3, 3) rotation of the arm's base frame (the torso).
        source: The file read.
    """

    marker_set: MarkerSet
    world: MarkerCompound
    object_names: list
    static_objects: list
    hand_length: float = 0.08
    calibration_frames: int = 10
    shoulder: np.ndarray = None
    R_WB: np.ndarray = dataclasses.field(default_factory=lambda: np.eye(3))
    source: str = ""

    @property
    def all_ids(self):
        """Every marker id of the rig (world markers included)."""
        return sorted(set(self.marker_set.lengths) | set(self.world.ids))


def load_rig(path):
    """Reads a rig file (module docstring).

    Raises:
        RigError: naming the file and the field: unreadable YAML, an
            unknown or missing field, a wrong type, an id used twice or
            outside the dictionary.
    """
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as e:
        raise RigError(
            f"{path}: cannot read the rig file ({e.strerror})"
        ) from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        where = f" (line {mark.line + 1})" if mark is not None else ""
        raise RigError(f"{path}: not YAML{where}") from None
    return rig_from_dict(data, str(path))


def rig_from_dict(data, source="rig"):
    """A `Rig` from the parsed YAML `data`; errors name `source`."""
    r = _Reader(source)
    r.mapping(
        data,
        "",
        {"dictionary", "marker_size", "world", "arm", "objects"},
        required={"dictionary", "world", "arm"},
    )
    dictionary = r.string(data["dictionary"], "dictionary")
    try:
        size = get_dictionary(dictionary).bytesList.shape[0]
    except ImitationError as e:
        raise RigError(f"{source}: dictionary: {e}") from None
    default = r.length(data.get("marker_size", 0.06), "marker_size")
    world = r.compound(WORLD, data["world"], "world", default)
    arm = data["arm"]
    r.mapping(
        arm,
        "arm",
        {
            "hand_length",
            "calibration_frames",
            "shoulder",
            "base_rpy_deg",
            *ARM_SEGMENTS,
        },
        required=set(ARM_SEGMENTS),
    )
    compounds, bodies = {}, {}
    for name in ARM_SEGMENTS:
        compounds[name] = r.compound(
            name, arm[name], f"arm.{name}", default, direction=-1.0
        )
        bodies[name] = (None, name)
    objects = data.get("objects") or {}
    if not isinstance(objects, dict):
        raise RigError(f"{source}: objects: must be a mapping name -> markers")
    static = []
    for name, spec in objects.items():
        field = f"objects.{name}"
        if not isinstance(name, str) or not name or name in compounds:
            raise RigError(
                f"{source}: {field}: an object needs a unique name other "
                f"than {list(ARM_SEGMENTS)}"
            )
        r.mapping(spec, field, {"moves", "markers", "cuff"})
        moves = spec.get("moves", True)
        if not isinstance(moves, bool):
            raise RigError(f"{source}: {field}.moves: must be true or false")
        if not moves:
            static.append(name)
        compounds[name] = r.compound(name, spec, field, default, up=True)
        bodies[name] = (None, name)
    seen = {}
    for name, c in [*compounds.items(), (WORLD, world)]:
        for i in c.ids:
            if not 0 <= i < size:
                raise RigError(
                    f"{source}: {_field_of(name)}: marker id {i} is not in "
                    f"{dictionary} (ids 0..{size - 1})"
                )
            if i in seen:
                raise RigError(
                    f"{source}: {_field_of(name)}: marker id {i} is also "
                    f"in {_field_of(seen[i])}; every marker needs its own id"
                )
            seen[i] = name
    shoulder = None
    if arm.get("shoulder") is not None:
        shoulder = r.vector(arm["shoulder"], "arm.shoulder")
    rpy = r.vector(arm.get("base_rpy_deg", [0.0, 0.0, 0.0]), "arm.base_rpy_deg")
    return Rig(
        marker_set=MarkerSet(dictionary, compounds, bodies),
        world=world,
        object_names=list(objects),
        static_objects=static,
        hand_length=r.length(arm.get("hand_length", 0.08), "arm.hand_length"),
        calibration_frames=r.count(
            arm.get("calibration_frames", 10), "arm.calibration_frames"
        ),
        shoulder=shoulder,
        R_WB=rpy_matrix(rpy),
        source=source,
    )


def rpy_matrix(rpy_deg):
    """(3, 3) R of roll-pitch-yaw in degrees (Drake's `RollPitchYaw`:
    R = Rz(yaw) Ry(pitch) Rx(roll))."""
    r, p, y = np.radians(np.asarray(rpy_deg, dtype=float))
    return rot_z(y) @ rot_y(p) @ rot_x(r)


def _field_of(name):
    if name == WORLD:
        return "world"
    return f"arm.{name}" if name in ARM_SEGMENTS else f"objects.{name}"


class _Reader:
    """Field checks that name the file and the field."""

    def __init__(self, source):
        self.source = source

    def fail(self, field, what):
        raise RigError(f"{self.source}: {field}: {what}")

    def mapping(self, value, field, allowed, required=()):
        where = field or "the file"
        if not isinstance(value, dict):
            self.fail(where, "must be a mapping")
        unknown = sorted(str(k) for k in set(value) - set(allowed))
        if unknown:
            self.fail(
                f"{field + '.' if field else ''}{unknown[0]}",
                f"unknown field (known: {', '.join(sorted(allowed))})",
            )
        missing = sorted(set(required) - set(value))
        if missing:
            self.fail(
                f"{field + '.' if field else ''}{missing[0]}", "is missing"
            )

    def string(self, value, field):
        if not isinstance(value, str) or not value:
            self.fail(field, "must be a non-empty string")
        return value

    def number(self, value, field):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            self.fail(field, f"must be a number, got {value!r}")
        if not np.isfinite(value):
            self.fail(field, f"must be finite, got {value!r}")
        return float(value)

    def length(self, value, field):
        v = self.number(value, field)
        if not v > 0:
            self.fail(field, f"must be positive (metres), got {value!r}")
        return v

    def count(self, value, field):
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            self.fail(field, f"must be a positive integer, got {value!r}")
        return int(value)

    def vector(self, value, field):
        if not isinstance(value, list) or len(value) != 3:
            self.fail(field, f"must be a list of 3 numbers, got {value!r}")
        return np.array(
            [self.number(v, f"{field}[{k}]") for k, v in enumerate(value)]
        )

    def marker_id(self, value, field):
        if isinstance(value, bool) or not isinstance(value, int) or value < 0:
            self.fail(
                field, f"must be a marker id (integer >= 0), got {value!r}"
            )
        return int(value)

    def compound(self, name, spec, field, default, direction=-1.0, up=False):
        """A `MarkerCompound` of `markers` and/or `cuff`."""
        allowed = {"markers", "cuff"} | ({"moves"} if up else set())
        self.mapping(spec, field, allowed)
        X_SM, lengths = {}, {}
        markers = spec.get("markers") or []
        if not isinstance(markers, list):
            self.fail(f"{field}.markers", "must be a list of markers")
        for k, m in enumerate(markers):
            f = f"{field}.markers[{k}]"
            self.mapping(m, f, {"id", "position", "rpy_deg", "size"}, {"id"})
            i = self.marker_id(m["id"], f"{f}.id")
            if i in X_SM:
                self.fail(f"{f}.id", f"marker id {i} appears twice")
            p = self.vector(m.get("position", [0.0, 0.0, 0.0]), f"{f}.position")
            rpy = self.vector(m.get("rpy_deg", [0.0, 0.0, 0.0]), f"{f}.rpy_deg")
            X_SM[i] = transform(rpy_matrix(rpy), p)
            lengths[i] = self.length(m.get("size", default), f"{f}.size")
        if spec.get("cuff") is not None:
            f = f"{field}.cuff"
            cuff = spec["cuff"]
            self.mapping(
                cuff,
                f,
                {"ids", "half_width", "offset", "size", "direction"},
                {"ids", "half_width"},
            )
            ids = cuff["ids"]
            if not isinstance(ids, list) or len(ids) != 4:
                self.fail(f"{f}.ids", f"must list 4 marker ids, got {ids!r}")
            ids = [
                self.marker_id(v, f"{f}.ids[{k}]") for k, v in enumerate(ids)
            ]
            if len(set(ids)) != 4:
                self.fail(f"{f}.ids", f"4 different ids needed, got {ids}")
            sense = cuff.get("direction", "up" if up else "down")
            if sense not in ("up", "down"):
                self.fail(
                    f"{f}.direction", f"must be up or down, got {sense!r}"
                )
            c = cuff_compound(
                name,
                ids,
                half_width=self.length(cuff["half_width"], f"{f}.half_width"),
                axial_offset=self.number(
                    cuff.get("offset", 0.0), f"{f}.offset"
                ),
                marker_length=self.length(
                    cuff.get("size", default), f"{f}.size"
                ),
                axis_direction=1.0 if sense == "up" else -1.0,
            )
            for i in c.ids:
                if i in X_SM:
                    self.fail(f"{f}.ids", f"marker id {i} appears twice")
            X_SM.update(c.X_SM)
            lengths.update(c.lengths)
        if not X_SM:
            self.fail(field, "has no marker (give markers or a cuff)")
        return MarkerCompound(name, X_SM, lengths)
