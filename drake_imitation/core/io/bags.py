"""Demonstrations recorded as ROS bags (ROS 1 `.bag` files and ROS 2 bag
folders), read with the pure-Python `rosbags` library (the `recordings`
extra: no ROS install needed).

A small mapping, a YAML file or a dict, says where each part of the
demonstration is in the bag:

    world_frame: world          # the TF frame that is the world (z up)
    hand: {frame: hand}         # a TF frame, or {topic: /hand_pose}
    objects:
      cup: {frame: cup}
      target: {topic: /target_pose}
    gripper: {topic: /gripper, field: data}   # optional, in [0, 1]
    rate: 20.0                  # Hz of the demonstrations (default 20)
    segments: [[0.0, 6.5], [8.0, 14.0]]      # optional, s from the bag start
    stamps: header              # or record (default header)
    max_gap: 0.5                # s (default 0.5)

A `frame` is looked up in `/tf` and `/tf_static` (tf2_msgs/TFMessage):
the chain of transforms from `world_frame` to it is composed, edges
walked backwards where the tree says so. A `topic` is a
geometry_msgs/PoseStamped in `world_frame` (an empty frame_id is taken as
it). The gripper is one number of any message, `field` a dotted path
(`data`, `position.0`; default `data`).

Each message is placed at its header stamp (`stamps: header`; messages
without a header, and stamps of 0, at the bag's record time) or at the
time it was recorded (`stamps: record`), in seconds from the bag's first
message. Each stream is sorted by time (of equal stamps the last is kept)
and interpolated (positions linearly, rotations by slerp) onto one time
axis, `rate` samples per second, over the span where every stream used
has data: one demonstration per segment (clipped to that span), or one
for the whole bag. A stream that has no sample for longer than `max_gap`
inside the span is refused, naming it and where.
"""

import dataclasses
import math
import os
from collections import deque
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from drake_imitation.core.demonstration import (
    MAX_RESAMPLED_SAMPLES,
    Demonstration,
)
from drake_imitation.core.rotations import (
    interpolate_rotations,
    matrix_to_quaternion,
    quaternion_to_matrix,
)
from drake_imitation.errors import DemonstrationError, ImitationError

#: The default sample rate of the demonstrations read from a bag, Hz.
DEFAULT_RATE = 20.0
#: The default longest interval without a sample inside a span, seconds.
DEFAULT_MAX_GAP = 0.5
#: Header stamps further than this outside the bag's recording time are
#: taken to be of another clock, seconds.
CLOCK_TOLERANCE = 10.0
#: The TF topics.
TF_TOPICS = ("/tf", "/tf_static")
#: The files a ROS 2 bag folder holds its messages in.
ROS2_STORAGE_SUFFIXES = (".db3", ".mcap")

_POSE_TYPES = ("geometry_msgs/msg/PoseStamped",)
_TF_TYPE = "tf2_msgs/msg/TFMessage"
_STAMPS = ("header", "record")
_TOP_KEYS = {
    "world_frame",
    "hand",
    "objects",
    "gripper",
    "rate",
    "segments",
    "stamps",
    "max_gap",
}


@dataclasses.dataclass(frozen=True)
class PoseSource:
    """Where a frame's pose is in a bag: a TF `frame` or a pose `topic`.

    Attributes:
        name: What it is, for messages ("hand", "objects.cup").
        frame: The TF frame name, or None.
        topic: The geometry_msgs/PoseStamped topic, or None.
    """

    name: str
    frame: str | None = None
    topic: str | None = None


@dataclasses.dataclass(frozen=True)
class ScalarSource:
    """Where the gripper command is in a bag.

    Attributes:
        topic: The topic.
        field: The dotted path to the number in its messages ("data").
    """

    topic: str
    field: str = "data"


@dataclasses.dataclass(frozen=True)
class BagMapping:
    """Which streams of a bag make up a demonstration (see the module
    docstring); `read_bag_mapping` makes one from YAML.

    Attributes:
        hand: The end effector's pose.
        objects: Object name -> its pose, in order.
        gripper: The gripper command, or None.
        world_frame: The TF frame of the world.
        rate: Samples per second of the demonstrations, Hz.
        segments: (start, end) spans, seconds from the bag's first message,
            one demonstration each; None for the whole bag.
        stamps: "header" or "record": which time a message is placed at.
        max_gap: The longest interval a stream may have no sample inside a
            span, seconds.
    """

    hand: PoseSource
    objects: Mapping[str, PoseSource] = dataclasses.field(default_factory=dict)
    gripper: ScalarSource | None = None
    world_frame: str = "world"
    rate: float = DEFAULT_RATE
    segments: tuple[tuple[float, float], ...] | None = None
    stamps: str = "header"
    max_gap: float = DEFAULT_MAX_GAP


def _check_keys(where, value, allowed, required=()):
    if not isinstance(value, Mapping):
        raise ImitationError(
            f"{where} must be a mapping, got {type(value).__name__}"
        )
    unknown = sorted(set(map(str, value)) - set(allowed))
    if unknown:
        raise ImitationError(
            f"{where}: unknown key {unknown[0]!r} (expected "
            f"{', '.join(sorted(allowed))})"
        )
    for key in required:
        if key not in value:
            raise ImitationError(f"{where}: missing key {key!r}")


def _name(where, value):
    if not isinstance(value, str) or not value.strip():
        raise ImitationError(f"{where} must be a non-empty string")
    return value.strip()


def _positive(where, value):
    if (
        isinstance(value, bool)
        or not isinstance(value, (int, float))
        or not math.isfinite(value)
        or value <= 0
    ):
        raise ImitationError(f"{where} must be a number > 0, got {value!r}")
    return float(value)


def _pose_source(where, name, value):
    _check_keys(where, value, ("frame", "topic"))
    if len(value) != 1:
        raise ImitationError(
            f"{where} must have exactly one of frame or topic, got "
            f"{sorted(value) or 'neither'}"
        )
    ((key, text),) = value.items()
    text = _name(f"{where}.{key}", text)
    return PoseSource(
        name, **{key: _frame_id(text) if key == "frame" else text}
    )


def _segments(where, value):
    if value is None:
        return None
    if not isinstance(value, list) or not value:
        raise ImitationError(
            f"{where} must be a non-empty list of [start, end]"
        )
    spans = []
    for k, span in enumerate(value):
        here = f"{where}[{k}]"
        if not isinstance(span, list) or len(span) != 2:
            raise ImitationError(f"{here} must be [start, end], got {span!r}")
        for bound in span:
            if (
                isinstance(bound, bool)
                or not isinstance(bound, (int, float))
                or not math.isfinite(bound)
            ):
                raise ImitationError(f"{here}: {bound!r} is not a number")
        start, end = map(float, span)
        if not end > start:
            raise ImitationError(f"{here}: end {end} s is not after {start} s")
        spans.append((start, end))
    return tuple(spans)


def read_bag_mapping(mapping):
    """Reads and checks a bag mapping (see the module docstring).

    Args:
        mapping: A YAML file's path, a dict of the same content, or a
            `BagMapping` (returned as is).

    Returns:
        The `BagMapping`.

    Raises:
        ImitationError: The file cannot be read or parsed, a key is unknown
            or missing, or a value is of the wrong type; the message names
            the file and the key.
    """
    if isinstance(mapping, BagMapping):
        return mapping
    where = "bag mapping"
    if isinstance(mapping, (str, os.PathLike)):
        import yaml

        where = str(mapping)
        try:
            with open(mapping) as f:
                mapping = yaml.safe_load(f)
        except OSError as e:
            raise ImitationError(f"{where}: {e.strerror}") from None
        except yaml.YAMLError as e:
            raise ImitationError(
                f"{where}: not YAML ({' '.join(str(e).split())})"
            ) from None
    _check_keys(where, mapping, _TOP_KEYS, required=("hand",))
    objects = mapping.get("objects") or {}
    if not isinstance(objects, Mapping):
        raise ImitationError(f"{where}: objects must be a mapping name -> pose")
    gripper = mapping.get("gripper")
    if gripper is not None:
        _check_keys(
            f"{where}: gripper", gripper, ("topic", "field"), ("topic",)
        )
        gripper = ScalarSource(
            _name(f"{where}: gripper.topic", gripper["topic"]),
            _name(f"{where}: gripper.field", gripper.get("field", "data")),
        )
    stamps = mapping.get("stamps", "header")
    if stamps not in _STAMPS:
        raise ImitationError(
            f"{where}: stamps must be one of {list(_STAMPS)}, got {stamps!r}"
        )
    return BagMapping(
        hand=_pose_source(f"{where}: hand", "hand", mapping["hand"]),
        objects={
            _name(f"{where}: objects", name): _pose_source(
                f"{where}: objects.{name}", f"objects.{name}", value
            )
            for name, value in objects.items()
        },
        gripper=gripper,
        world_frame=_frame_id(
            _name(f"{where}: world_frame", mapping.get("world_frame", "world"))
        ),
        rate=_positive(f"{where}: rate", mapping.get("rate", DEFAULT_RATE)),
        segments=_segments(f"{where}: segments", mapping.get("segments")),
        stamps=stamps,
        max_gap=_positive(
            f"{where}: max_gap", mapping.get("max_gap", DEFAULT_MAX_GAP)
        ),
    )


@dataclasses.dataclass
class _Stream:
    """One sampled signal of a bag: poses (positions and rotations) or
    numbers; a static transform has one sample and holds at all times."""

    label: str
    time: np.ndarray  # (n,) s from the bag's start
    position: np.ndarray | None = None  # (n, 3) m
    rotation: np.ndarray | None = None  # (n, 3, 3)
    value: np.ndarray | None = None  # (n,)
    static: bool = False

    def sorted(self):
        """This stream by time, of samples with equal times the last."""
        order = np.argsort(self.time, kind="stable")
        time = self.time[order]
        keep = order[np.append(np.diff(time) > 0, True)]
        return dataclasses.replace(
            self,
            time=self.time[keep],
            **{
                name: getattr(self, name)[keep]
                for name in ("position", "rotation", "value")
                if getattr(self, name) is not None
            },
        )

    def at(self, time):
        """(position, rotation) or value at `time` (held at the ends)."""
        if self.static:
            n = len(time)
            return np.repeat(self.position, n, 0), np.repeat(
                self.rotation, n, 0
            )
        if self.value is not None:
            return np.interp(time, self.time, self.value)
        position = np.stack(
            [np.interp(time, self.time, x) for x in self.position.T], axis=1
        )
        return position, interpolate_rotations(self.time, self.rotation, time)


def _ros_path(path):
    """The path rosbags opens: a `.bag` file, or a ROS 2 bag folder (a
    `.db3` or `.mcap` file stands for the folder that holds it)."""
    path = Path(path)
    if path.is_file() and path.suffix in ROS2_STORAGE_SUFFIXES:
        if not (path.parent / "metadata.yaml").exists():
            raise DemonstrationError(
                f"{path}: a ROS 2 bag is read from its folder, with its "
                f"metadata.yaml; {path.parent} has none"
            )
        return path.parent
    if path.is_file() and path.name == "metadata.yaml":
        return path.parent
    return path


def _plain_type(msgtype):
    """ "pkg/msg/Name" whatever the bag's spelling ("pkg/Name" in ROS 1)."""
    package, _, name = msgtype.rpartition("/")
    package = package.removesuffix("/msg")
    return f"{package}/msg/{name}"


def _frame_id(name):
    return name.strip().lstrip("/")


def _stamp_ns(message):
    header = getattr(message, "header", None)
    stamp = getattr(header, "stamp", None)
    if stamp is None:
        return None
    ns = int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)
    return ns or None


def _quaternion_wxyz(q):
    return np.array([q.w, q.x, q.y, q.z], dtype=np.float64)


def _field(message, path, label):
    value = message
    for part in path.split("."):
        try:
            value = value[int(part)] if part.isdigit() else getattr(value, part)
        except (AttributeError, IndexError, TypeError):
            raise DemonstrationError(
                f"{label}: the messages have no field {path!r} (at {part!r})"
            ) from None
    try:
        return float(value)
    except (TypeError, ValueError):
        raise DemonstrationError(
            f"{label}: field {path!r} is not a number ({value!r})"
        ) from None


class _BagContent:
    """The messages a mapping needs, read from one bag into streams."""

    def __init__(self, bag_path, mapping):
        try:
            from rosbags.highlevel import AnyReader, AnyReaderError
            from rosbags.typesys import Stores, get_typestore
        except ImportError:
            raise ImitationError(
                f"{bag_path}: reading ROS bags needs the rosbags library: "
                "pip install 'drake-imitation[recordings]'"
            ) from None
        self.path = bag_path
        self.mapping = mapping
        sources = [mapping.hand, *mapping.objects.values()]
        self.pose_topics = {s.topic: s for s in sources if s.topic}
        wanted = set(self.pose_topics)
        if any(s.frame for s in sources):
            wanted.update(TF_TOPICS)
        if mapping.gripper is not None:
            wanted.add(mapping.gripper.topic)
        self.edges = {}  # (parent, child) -> [(ns, position, quaternion)]
        self.static_edges = {}  # (parent, child) -> (position, quaternion)
        self.samples = {topic: [] for topic in self.pose_topics}
        self.gripper_samples = []
        try:
            with AnyReader(
                [_ros_path(bag_path)],
                default_typestore=get_typestore(Stores.ROS2_HUMBLE),
            ) as reader:
                self.start_ns = reader.start_time
                self.duration = reader.duration * 1e-9
                self.topics = {c.topic: c.msgtype for c in reader.connections}
                self._check_topics(sources)
                connections = [
                    c for c in reader.connections if c.topic in wanted
                ]
                for connection, ns, raw in reader.messages(connections):
                    message = reader.deserialize(raw, connection.msgtype)
                    self._add(connection, ns, message)
        except (AnyReaderError, FileNotFoundError) as e:
            raise DemonstrationError(
                f"{bag_path}: not a readable ROS bag "
                f"({' '.join(str(e).split())})"
            ) from None

    def _check_topics(self, sources):
        mapping = self.mapping
        needed = [(s.topic, s.name) for s in sources if s.topic]
        if mapping.gripper is not None:
            needed.append((mapping.gripper.topic, "gripper"))
        for topic, name in needed:
            if topic not in self.topics:
                raise DemonstrationError(
                    f"{self.path}: no topic {topic} ({name}; the bag has "
                    f"{sorted(self.topics)})"
                )
        for topic, source in self.pose_topics.items():
            msgtype = _plain_type(self.topics[topic])
            if msgtype not in _POSE_TYPES:
                raise DemonstrationError(
                    f"{self.path}: topic {topic} ({source.name}) is "
                    f"{msgtype}, not one of {list(_POSE_TYPES)}"
                )
        for topic in TF_TOPICS:
            if topic in self.topics and (
                _plain_type(self.topics[topic]) != _TF_TYPE
            ):
                raise DemonstrationError(
                    f"{self.path}: topic {topic} is {self.topics[topic]}, "
                    f"not {_TF_TYPE}"
                )

    def _time_ns(self, message, record_ns):
        if self.mapping.stamps == "record":
            return record_ns
        return _stamp_ns(message) or record_ns

    def _add(self, connection, record_ns, message):
        topic = connection.topic
        if topic in TF_TOPICS:
            for transform in message.transforms:
                key = (
                    _frame_id(transform.header.frame_id),
                    _frame_id(transform.child_frame_id),
                )
                t = transform.transform
                sample = (
                    np.array(
                        [t.translation.x, t.translation.y, t.translation.z]
                    ),
                    _quaternion_wxyz(t.rotation),
                )
                if topic == "/tf_static":
                    self.static_edges[key] = sample
                else:
                    ns = self._time_ns(transform, record_ns)
                    self.edges.setdefault(key, []).append((ns, *sample))
            return
        ns = self._time_ns(message, record_ns)
        if topic in self.pose_topics:
            frame = _frame_id(message.header.frame_id)
            if frame and frame != self.mapping.world_frame:
                raise DemonstrationError(
                    f"{self.path}: topic {topic} "
                    f"({self.pose_topics[topic].name}) has poses in frame "
                    f"{frame!r}, not in world_frame "
                    f"{self.mapping.world_frame!r} (set world_frame in the "
                    "mapping if that frame is the world)"
                )
            p = message.pose.position
            self.samples[topic].append(
                (
                    ns,
                    np.array([p.x, p.y, p.z]),
                    _quaternion_wxyz(message.pose.orientation),
                )
            )
        gripper = self.mapping.gripper
        if gripper is not None and topic == gripper.topic:
            label = f"{self.path}: topic {topic} (gripper)"
            value = _field(message, gripper.field, label)
            self.gripper_samples.append((ns, value))

    def _seconds(self, ns, label):
        time = (np.asarray(ns, dtype=np.int64) - self.start_ns) * 1e-9
        outside = (time < -CLOCK_TOLERANCE) | (
            time > self.duration + CLOCK_TOLERANCE
        )
        if outside.any():
            raise DemonstrationError(
                f"{self.path}: {label} is stamped {time[outside][0]:.6g} s "
                f"from the bag's first message, outside its recording (0 to "
                f"{self.duration:.6g} s): another clock? (set stamps: record "
                "in the mapping to use the recording times)"
            )
        return time

    def _pose_stream(self, label, samples):
        ns, positions, quaternions = zip(*samples, strict=True)
        return _Stream(
            label,
            self._seconds(ns, label),
            position=np.array(positions),
            rotation=quaternion_to_matrix(np.array(quaternions)),
        ).sorted()

    def topic_stream(self, source):
        """The stream of a pose topic."""
        label = f"topic {source.topic} ({source.name})"
        samples = self.samples[source.topic]
        if not samples:
            raise DemonstrationError(f"{self.path}: {label} has no messages")
        return self._pose_stream(label, samples)

    def gripper_stream(self):
        """The stream of the gripper command."""
        label = f"topic {self.mapping.gripper.topic} (gripper)"
        if not self.gripper_samples:
            raise DemonstrationError(f"{self.path}: {label} has no messages")
        ns, values = zip(*self.gripper_samples, strict=True)
        return _Stream(
            label, self._seconds(ns, label), value=np.array(values)
        ).sorted()

    def tf_chain(self, source):
        """[(edge stream, inverted)] from world_frame to `source.frame`."""
        world = self.mapping.world_frame
        keys = [*self.edges, *self.static_edges]
        neighbours = {}
        for parent, child in keys:
            neighbours.setdefault(parent, []).append(
                (child, (parent, child), False)
            )
            neighbours.setdefault(child, []).append(
                (parent, (parent, child), True)
            )
        for frame, name in (
            (world, "world_frame"),
            (source.frame, source.name),
        ):
            if frame not in neighbours:
                raise DemonstrationError(
                    f"{self.path}: TF frame {frame!r} ({name}) never appears "
                    f"in {' or '.join(TF_TOPICS)} (frames: "
                    f"{sorted(neighbours)})"
                )
        previous = {world: None}
        queue = deque([world])
        while queue and source.frame not in previous:
            frame = queue.popleft()
            for other, key, inverted in neighbours[frame]:
                if other not in previous:
                    previous[other] = (frame, key, inverted)
                    queue.append(other)
        if source.frame not in previous:
            raise DemonstrationError(
                f"{self.path}: no TF chain connects {world!r} (world_frame) "
                f"and {source.frame!r} ({source.name})"
            )
        chain = []
        frame = source.frame
        while previous[frame] is not None:
            frame, key, inverted = previous[frame]
            chain.append((self._edge_stream(key, source.name), inverted))
        return chain[::-1]

    def _edge_stream(self, key, name):
        label = f"TF {key[0]} -> {key[1]} ({name})"
        if key in self.edges:
            return self._pose_stream(label, self.edges[key])
        position, quaternion = self.static_edges[key]
        return _Stream(
            label,
            np.zeros(1),
            position=position[None],
            rotation=quaternion_to_matrix(quaternion[None]),
            static=True,
        )


def _compose(chain, time):
    """Positions (N, 3) and rotations (N, 3, 3) of the chain's end frame in
    its start frame: X_WF = X_WA X_AB ... (an inverted edge's inverse)."""
    position = np.zeros((len(time), 3))
    rotation = np.broadcast_to(np.eye(3), (len(time), 3, 3))
    for stream, inverted in chain:
        p, r = stream.at(time)
        if inverted:
            r = np.swapaxes(r, -1, -2)
            p = -np.einsum("nij,nj->ni", r, p)
        position = position + np.einsum("nij,nj->ni", rotation, p)
        rotation = rotation @ r
    return position, rotation


def _check_gaps(path, stream, start, end, max_gap):
    """Refuses a stream with no sample for longer than `max_gap` inside
    [start, end]."""
    t = stream.time
    inside = (t[1:] >= start) & (t[:-1] <= end)
    gaps = np.diff(t) > max_gap
    bad = np.flatnonzero(inside & gaps)
    if bad.size:
        k = int(bad[0])
        raise DemonstrationError(
            f"{path}: {stream.label} has no sample from {t[k]:.6g} s to "
            f"{t[k + 1]:.6g} s (a gap of {t[k + 1] - t[k]:.3g} s, more than "
            f"max_gap = {max_gap:g} s; raise max_gap in the mapping to "
            "interpolate across it)"
        )


def demonstrations_from_bag(
    bag_path: str | os.PathLike,
    mapping: str | os.PathLike | Mapping,
) -> list[Demonstration]:
    """Reads demonstrations from a ROS 1 or ROS 2 bag.

    Args:
        bag_path: A ROS 1 `.bag` file, or a ROS 2 bag folder (with its
            metadata.yaml; its `.db3` or `.mcap` file stands for it).
        mapping: Which streams are the hand, the objects and the gripper:
            a YAML file's path, a dict of its content, or a `BagMapping`
            (see the module docstring).

    Returns:
        One `Demonstration` per segment of the mapping (one for the whole
        bag without segments), with the hand's and the objects'
        orientations; times are seconds from the bag's first message.

    Raises:
        ImitationError: The mapping is invalid, or rosbags is not installed
            (the `recordings` extra).
        DemonstrationError: The bag cannot be read; a topic is missing or
            of another type; a TF frame never appears or is not connected
            to the world frame; a stream has a gap or no data in a segment;
            or the values are invalid. The message names the bag and the
            stream.
    """
    mapping = read_bag_mapping(mapping)
    if not os.path.exists(bag_path):
        raise DemonstrationError(f"{bag_path}: no such file or folder")
    content = _BagContent(bag_path, mapping)
    sources = {"hand": mapping.hand, **mapping.objects}
    chains = {}
    for name, source in sources.items():
        if source.frame is not None:
            chains[name] = content.tf_chain(source)
        else:
            chains[name] = [(content.topic_stream(source), False)]
    gripper = None
    if mapping.gripper is not None:
        gripper = content.gripper_stream()
    streams = {
        id(s): s for chain in chains.values() for s, _ in chain if not s.static
    }
    if gripper is not None:
        streams[id(gripper)] = gripper
    streams = list(streams.values())
    if not streams:
        raise DemonstrationError(
            f"{bag_path}: every frame of the mapping is static (/tf_static "
            "only); there is no motion to learn from"
        )
    data_start = max(s.time[0] for s in streams)
    data_end = min(s.time[-1] for s in streams)
    latest = max(streams, key=lambda s: s.time[0])
    if not data_end > data_start:
        raise DemonstrationError(
            f"{bag_path}: the streams have no common span ({latest.label} "
            f"begins at {data_start:.6g} s, after another ends at "
            f"{data_end:.6g} s)"
        )
    demos = []
    segments = mapping.segments or ((data_start, data_end),)
    for k, (first, last) in enumerate(segments):
        where = (
            f"{bag_path}, segment {k} [{first:g}, {last:g}] s"
            if mapping.segments
            else f"{bag_path}"
        )
        start, end = max(first, data_start), min(last, data_end)
        num_samples = math.floor((end - start) * mapping.rate + 1e-9) + 1
        if end <= start or num_samples < 2:
            raise DemonstrationError(
                f"{where}: all streams have data only from "
                f"{data_start:.6g} s to {data_end:.6g} s, which leaves "
                f"fewer than 2 samples at {mapping.rate:g} Hz"
            )
        if num_samples > MAX_RESAMPLED_SAMPLES:
            raise DemonstrationError(
                f"{where}: {mapping.rate:g} Hz over {end - start:.6g} s makes "
                f"{num_samples} samples; at most {MAX_RESAMPLED_SAMPLES}: "
                "lower the rate"
            )
        for stream in streams:
            _check_gaps(where, stream, start, end, mapping.max_gap)
        time = start + np.arange(num_samples) / mapping.rate
        poses = {name: _compose(chain, time) for name, chain in chains.items()}
        hand_position, hand_rotation = poses.pop("hand")
        try:
            demos.append(
                Demonstration(
                    time,
                    hand_position,
                    {name: p for name, (p, _) in poses.items()},
                    gripper=None if gripper is None else gripper.at(time),
                    orientation=matrix_to_quaternion(hand_rotation),
                    object_orientations={
                        name: matrix_to_quaternion(r)
                        for name, (_, r) in poses.items()
                    },
                )
            )
        except DemonstrationError as e:
            raise DemonstrationError(f"{where}: {e}") from None
    return demos
