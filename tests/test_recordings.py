"""Recordings in: CSV files and ROS 1 / ROS 2 bags become demonstrations,
and `drake-imitation learn` learns from them.

Pure core (no pydrake). The bags are written here with rosbags' own
writers; the motion in them is known in closed form, so what is read back
is compared with it.
"""

import math
import sys

import numpy as np
import pytest
from synthetic_demos import synthetic_demo

from drake_imitation.cli import main
from drake_imitation.core.alignment import normalize_time
from drake_imitation.core.demonstration import Demonstration
from drake_imitation.core.io.bags import demonstrations_from_bag
from drake_imitation.core.learning import learn_task
from drake_imitation.core.relations import TaskModel
from drake_imitation.core.rotations import (
    matrix_to_quaternion,
    quaternion_to_matrix,
)
from drake_imitation.errors import DemonstrationError, ImitationError

# --- the motion in the bags, in closed form --------------------------------

BAG_START_NS = 1_700_000_000 * 10**9  # a wall-clock epoch, as recorded
DURATION = 6.0
BASE_IN_WORLD = np.array([0.1, 0.0, 0.7])  # /tf_static world -> base


def rotation_z(angle):
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def quaternion_z(angle):
    return np.array([np.cos(angle / 2), 0.0, 0.0, np.sin(angle / 2)])


BASE_ROTATION = rotation_z(np.pi / 2)


def hand_in_base(t):
    """Position and rotation angle (about z) of the hand in the base."""
    return np.array([0.3 + 0.05 * t, 0.1 * np.sin(t), 0.02 * t]), 0.2 * t


def hand_in_world(t):
    """Position (3,) and rotation (3, 3) of the hand in the world."""
    p, angle = hand_in_base(t)
    return BASE_IN_WORLD + BASE_ROTATION @ p, BASE_ROTATION @ rotation_z(angle)


CUP = np.array([0.4, -0.1, 0.75])
TARGET = np.array([0.4, 0.2, 0.72])


def gripper(t):
    return 1.0 if 2.0 <= t < 4.0 else 0.0


def samples(rate, start=0.0, end=DURATION):
    return np.arange(round((end - start) * rate) + 1) / rate + start


# --- writing bags -----------------------------------------------------------


def record(*, drop=(), gap=None, hand_topic=False, target_frame="world"):
    """The messages of one recording: (topic, msgtype, seconds, payload).

    Args:
        drop: Streams to leave out ("cup", "target", "gripper", "static").
        gap: (start, end) seconds with no hand transform.
        hand_topic: The hand as a PoseStamped topic instead of TF.
        target_frame: The frame_id of the target's poses.
    """
    messages = []
    if "static" not in drop:
        messages.append(
            (
                "/tf_static",
                "tf",
                0.0,
                [
                    (
                        "world",
                        "base",
                        BASE_IN_WORLD,
                        matrix_to_quaternion(BASE_ROTATION),
                    )
                ],
            )
        )
    for t in samples(50.0):
        if gap is not None and gap[0] < t < gap[1]:
            continue
        p, angle = hand_in_base(t)
        if hand_topic:
            pw, rw = hand_in_world(t)
            messages.append(
                (
                    "/hand_pose",
                    "pose",
                    t,
                    ("world", pw, matrix_to_quaternion(rw)),
                )
            )
        else:
            messages.append(
                ("/tf", "tf", t, [("base", "hand", p, quaternion_z(angle))])
            )
    if "cup" not in drop:
        for t in samples(10.0):
            messages.append(
                (
                    "/tf",
                    "tf",
                    t,
                    [("world", "cup", CUP, quaternion_z(0.05 * t))],
                )
            )
    if "target" not in drop:
        for t in samples(10.0):
            messages.append(
                (
                    "/target_pose",
                    "pose",
                    t,
                    (target_frame, TARGET, quaternion_z(0.3)),
                )
            )
    if "gripper" not in drop:
        for t in samples(30.0):
            messages.append(("/gripper", "float", t, gripper(t)))
    return messages


TF_MSG_ROS1 = "geometry_msgs/TransformStamped[] transforms"


def typestore(ros1):
    typesys = pytest.importorskip("rosbags.typesys")
    Stores, get_typestore = typesys.Stores, typesys.get_typestore
    if not ros1:
        return get_typestore(Stores.ROS2_HUMBLE)
    store = get_typestore(Stores.ROS1_NOETIC)  # it has no tf2_msgs
    store.register(
        typesys.get_types_from_msg(TF_MSG_ROS1, "tf2_msgs/msg/TFMessage")
    )
    return store


def build(store, ros1, kind, t, payload):
    """(msgtype, message) of one recorded sample."""
    types = store.types
    ns = BAG_START_NS + round(t * 1e9)

    def header(frame):
        stamp = types["builtin_interfaces/msg/Time"](
            sec=ns // 10**9, nanosec=ns % 10**9
        )
        extra = {"seq": 0} if ros1 else {}
        return types["std_msgs/msg/Header"](
            stamp=stamp, frame_id=frame, **extra
        )

    def pose_parts(position, q):
        return (
            types["geometry_msgs/msg/Vector3"](*position),
            types["geometry_msgs/msg/Point"](*position),
            types["geometry_msgs/msg/Quaternion"](
                x=q[1], y=q[2], z=q[3], w=q[0]
            ),
        )

    if kind == "tf":
        transforms = []
        for parent, child, position, q in payload:
            vector, _, rotation = pose_parts(position, q)
            transforms.append(
                types["geometry_msgs/msg/TransformStamped"](
                    header(parent),
                    child,
                    types["geometry_msgs/msg/Transform"](vector, rotation),
                )
            )
        msgtype = "tf2_msgs/msg/TFMessage"
        return msgtype, types[msgtype](transforms)
    if kind == "pose":
        frame, position, q = payload
        _, point, rotation = pose_parts(position, q)
        msgtype = "geometry_msgs/msg/PoseStamped"
        pose = types["geometry_msgs/msg/Pose"](point, rotation)
        return msgtype, types[msgtype](header(frame), pose)
    msgtype = "std_msgs/msg/Float64"
    return msgtype, types[msgtype](payload)


def write_bag(path, messages, *, ros1=False, mcap=False, delays=None):
    """Writes `messages` (see `record`) as a ROS 1 or ROS 2 bag; returns the
    path to give the reader.

    Args:
        delays: Topic -> seconds from a message's header stamp to the time
            it is recorded (0 for the others).
    """
    store = typestore(ros1)
    if ros1:
        from rosbags.rosbag1 import Writer

        writer = Writer(path)
    else:
        from rosbags.rosbag2 import StoragePlugin, Writer

        plugin = StoragePlugin.MCAP if mcap else StoragePlugin.SQLITE3
        writer = Writer(path, version=9, storage_plugin=plugin)
    delays = delays or {}
    connections = {}
    with writer:
        for topic, kind, t, payload in sorted(messages, key=lambda m: m[2]):
            msgtype, message = build(store, ros1, kind, t, payload)
            if topic not in connections:
                connections[topic] = writer.add_connection(
                    topic, msgtype, typestore=store
                )
            data = (
                store.serialize_ros1(message, msgtype)
                if ros1
                else store.serialize_cdr(message, msgtype)
            )
            ns = BAG_START_NS + round((t + delays.get(topic, 0.0)) * 1e9)
            writer.write(connections[topic], ns, data)
    return path


MAPPING = {
    "world_frame": "world",
    "hand": {"frame": "hand"},
    "objects": {"cup": {"frame": "cup"}, "target": {"topic": "/target_pose"}},
    "gripper": {"topic": "/gripper", "field": "data"},
    "rate": 20.0,
}


def check_motion(demo):
    """`demo` is the closed-form motion at its times."""
    for k, t in enumerate(demo.time):
        p, r = hand_in_world(t)
        np.testing.assert_allclose(demo.end_effector[k], p, atol=2e-4)
        np.testing.assert_allclose(
            quaternion_to_matrix(demo.orientation[k]), r, atol=1e-9
        )
        np.testing.assert_allclose(
            quaternion_to_matrix(demo.object_orientations["cup"][k]),
            rotation_z(0.05 * t),
            atol=1e-9,
        )
    np.testing.assert_allclose(
        demo.objects["cup"], np.tile(CUP, (len(demo.time), 1))
    )
    np.testing.assert_allclose(
        demo.objects["target"], np.tile(TARGET, (len(demo.time), 1))
    )
    np.testing.assert_allclose(
        quaternion_to_matrix(demo.object_orientations["target"]),
        np.broadcast_to(rotation_z(0.3), (len(demo.time), 3, 3)),
        atol=1e-12,
    )


@pytest.fixture(scope="module")
def ros2_bag(tmp_path_factory):
    return write_bag(tmp_path_factory.mktemp("bags") / "ros2", record())


# --- bags -------------------------------------------------------------------


def test_ros2_bag_frames_topics_and_gripper(ros2_bag):
    (demo,) = demonstrations_from_bag(ros2_bag, MAPPING)
    np.testing.assert_allclose(demo.time, samples(20.0), atol=1e-9)
    assert demo.object_names == ("cup", "target")
    check_motion(demo)
    expected = [gripper(t) for t in demo.time]
    # The gripper steps between two 30 Hz samples: at most one 20 Hz
    # sample on each step is interpolated.
    assert np.sum(np.abs(demo.gripper - expected) > 1e-9) <= 2


@pytest.mark.parametrize("ros1", [True, False], ids=["ros1", "ros2-mcap"])
def test_ros1_and_mcap_bags_read_the_same(ros1, ros2_bag, tmp_path):
    path = tmp_path / ("demo.bag" if ros1 else "mcap")
    write_bag(path, record(), ros1=ros1, mcap=not ros1)
    if not ros1:
        (path,) = path.glob("*.mcap")  # the storage file stands for the bag
    (demo,) = demonstrations_from_bag(path, MAPPING)
    (expected,) = demonstrations_from_bag(ros2_bag, MAPPING)
    np.testing.assert_allclose(demo.time, expected.time)
    np.testing.assert_allclose(demo.end_effector, expected.end_effector)
    np.testing.assert_allclose(demo.gripper, expected.gripper)


def test_segments_of_a_bag_are_demonstrations_and_learnable(ros2_bag, tmp_path):
    mapping_file = tmp_path / "map.yaml"
    mapping_file.write_text(
        "world_frame: world\n"
        "hand: {frame: hand}\n"
        "objects:\n"
        "  cup: {frame: cup}\n"
        "  target: {topic: /target_pose}\n"
        "gripper: {topic: /gripper}\n"
        "rate: 25\n"
        "segments: [[0.0, 2.5], [3.0, 5.5]]\n"
    )
    demos = demonstrations_from_bag(ros2_bag, mapping_file)
    assert len(demos) == 2
    np.testing.assert_allclose(
        demos[0].time, samples(25.0, 0.0, 2.5), atol=1e-9
    )
    np.testing.assert_allclose(
        demos[1].time, samples(25.0, 3.0, 5.5), atol=1e-9
    )
    for demo in demos:
        check_motion(demo)
    model = learn_task(demos, bandwidth=0.2)
    assert model.relation_names == ("cup", "target")
    assert model.gripper is not None and "world" in model.orientations


def test_header_stamps_or_record_times(tmp_path):
    """A pose topic recorded 50 ms after its header stamps (a relay)."""
    path = write_bag(
        tmp_path / "late", record(hand_topic=True), delays={"/hand_pose": 0.05}
    )
    mapping = {**MAPPING, "hand": {"topic": "/hand_pose"}}
    (demo,) = demonstrations_from_bag(path, mapping)
    check_motion(demo)
    (recorded,) = demonstrations_from_bag(path, {**mapping, "stamps": "record"})
    # Placed at the record times, the hand lags by 50 ms: 2.5 to 5 mm.
    shift = np.linalg.norm(
        recorded.resampled(demo.time[1:-1]).end_effector
        - demo.resampled(demo.time[1:-1] - 0.05).end_effector,
        axis=1,
    )
    assert shift.max() < 1e-3


def test_import_without_rosbags_names_the_extra(ros2_bag, monkeypatch):
    for name in list(sys.modules):
        if name == "rosbags" or name.startswith("rosbags."):
            monkeypatch.setitem(sys.modules, name, None)
    with pytest.raises(ImitationError, match=r"drake-imitation\[recordings\]"):
        demonstrations_from_bag(ros2_bag, MAPPING)


@pytest.mark.parametrize(
    "change, match",
    [
        (
            {"hand": {"frame": "wrist"}},
            r"TF frame 'wrist' \(hand\) never appears",
        ),
        (
            {"world_frame": "map", "objects": {"cup": {"frame": "cup"}}},
            r"TF frame 'map' \(world_frame\) never",
        ),
        (
            {"objects": {"cup": {"topic": "/cup_pose"}}},
            r"no topic /cup_pose \(objects.cup; the bag has",
        ),
        (
            {"gripper": {"topic": "/gripper", "field": "value"}},
            r"no field 'value'",
        ),
        ({"segments": [[7.0, 9.0]]}, r"segment 0 \[7, 9\] s: all streams have"),
        (
            {"gripper": {"topic": "/target_pose"}},
            r"topic /target_pose \(gripper\)",
        ),
    ],
)
def test_bad_bag_content_is_named(ros2_bag, change, match):
    with pytest.raises(DemonstrationError, match=match):
        demonstrations_from_bag(ros2_bag, {**MAPPING, **change})


def test_a_gap_in_a_stream_is_named_with_its_time(tmp_path):
    path = write_bag(tmp_path / "gap", record(gap=(2.0, 3.0)))
    with pytest.raises(
        DemonstrationError,
        match=r"TF base -> hand \(hand\) has no sample from 2 s to 3 s "
        r"\(a gap of 1 s",
    ):
        demonstrations_from_bag(path, MAPPING)
    # Outside the segment the gap does not matter; a larger max_gap
    # interpolates across it.
    demonstrations_from_bag(path, {**MAPPING, "segments": [[3.5, 6.0]]})
    demonstrations_from_bag(path, {**MAPPING, "max_gap": 1.5})


def test_unconnected_frames_and_poses_in_another_frame(tmp_path):
    path = write_bag(tmp_path / "nostatic", record(drop=("static",)))
    with pytest.raises(
        DemonstrationError, match=r"no TF chain connects 'world' .* 'hand'"
    ):
        demonstrations_from_bag(path, MAPPING)
    path = write_bag(tmp_path / "camera", record(target_frame="camera"))
    with pytest.raises(
        DemonstrationError,
        match=r"/target_pose \(objects.target\) has poses "
        r"in frame 'camera'",
    ):
        demonstrations_from_bag(path, MAPPING)


@pytest.mark.parametrize(
    "mapping, match",
    [
        ({**MAPPING, "rates": 20}, r"unknown key 'rates'"),
        (
            {**MAPPING, "hand": {"frame": "hand", "colour": 1}},
            r"hand: unknown key 'colour'",
        ),
        (
            {**MAPPING, "hand": {"frame": "a", "topic": "/b"}},
            r"exactly one of frame",
        ),
        (
            {k: v for k, v in MAPPING.items() if k != "hand"},
            r"missing key 'hand'",
        ),
        ({**MAPPING, "rate": 0}, r"rate must be a number > 0"),
        ({**MAPPING, "segments": [[2.0, 1.0]]}, r"segments\[0\]: end 1.0 s"),
        ({**MAPPING, "stamps": "wall"}, r"stamps must be one of"),
    ],
)
def test_bad_mappings_are_named(ros2_bag, mapping, match):
    with pytest.raises(ImitationError, match=match):
        demonstrations_from_bag(ros2_bag, mapping)


def test_bad_mapping_file_names_the_file(ros2_bag, tmp_path):
    path = tmp_path / "map.yaml"
    path.write_text("hand: {frame: hand}\nobject: {}\n")
    with pytest.raises(ImitationError, match=rf"{path}: unknown key 'object'"):
        demonstrations_from_bag(ros2_bag, path)


# --- CSV --------------------------------------------------------------------


def oriented_demo(seed=0, num_samples=30):
    """`synthetic_demo` with hand and cup orientations."""
    demo = synthetic_demo(seed, num_samples)
    angles = np.linspace(0.0, 1.0, num_samples)
    return Demonstration(
        demo.time,
        demo.end_effector,
        demo.objects,
        joints=demo.joints,
        gripper=demo.gripper,
        orientation=np.array([quaternion_z(a) for a in angles]),
        object_orientations={
            "cup": np.array([quaternion_z(-a) for a in angles])
        },
    )


def test_csv_round_trip_is_exact(tmp_path):
    demo = oriented_demo()
    path = tmp_path / "demo.csv"
    demo.to_csv(path)
    header = path.read_text().splitlines()[0].split(",")
    assert header[:8] == [
        "time",
        "hand_x",
        "hand_y",
        "hand_z",
        "hand_qw",
        "hand_qx",
        "hand_qy",
        "hand_qz",
    ]
    assert header[-2:] == ["joint_6", "gripper"]
    back = Demonstration.from_csv(path)
    for field in ("time", "end_effector", "joints", "gripper", "orientation"):
        np.testing.assert_array_equal(
            getattr(back, field), getattr(demo, field)
        )
    assert back.object_names == demo.object_names
    for name in demo.object_names:
        np.testing.assert_array_equal(back.objects[name], demo.objects[name])
    assert set(back.object_orientations) == {"cup"}
    np.testing.assert_array_equal(
        back.object_orientations["cup"], demo.object_orientations["cup"]
    )


def test_minimal_csv_in_any_column_order(tmp_path):
    path = tmp_path / "min.csv"
    path.write_text(
        "cup_z,time,hand_x,hand_y,hand_z,cup_x,cup_y\n"
        "0.7,0.0,0,0,0,0.4,0.1\n"
        "0.7,0.5,0.1,0,0,0.4,0.1\n"
        "\n"
    )
    demo = Demonstration.from_csv(path)
    np.testing.assert_array_equal(demo.time, [0.0, 0.5])
    np.testing.assert_array_equal(demo.objects["cup"][0], [0.4, 0.1, 0.7])
    assert demo.joints is None and demo.gripper is None
    assert demo.orientation is None and not demo.object_orientations


def test_learn_from_csv_recordings(tmp_path):
    paths = []
    for seed in range(3):
        paths.append(tmp_path / f"demo_{seed}.csv")
        oriented_demo(seed, 30 + 4 * seed).to_csv(paths[-1])
    model = learn_task([Demonstration.from_csv(p) for p in paths])
    assert model.relation_names == ("cup", "target")
    assert model.joints is not None and set(model.orientations) == {
        "world",
        "cup",
    }


GOOD = "time,hand_x,hand_y,hand_z,cup_x,cup_y,cup_z\n"


@pytest.mark.parametrize(
    "text, match",
    [
        (
            "time,hand_x,hand_z,cup_x,cup_y,cup_z\n0,0,0,0,0,0\n",
            r"missing column hand_y$",
        ),
        (
            "time,hand_x,hand_y,hand_z,cup_x,cup_z\n0,0,0,0,0,0\n",
            r"missing column cup_y \(object 'cup'\)",
        ),
        (
            GOOD.replace("cup_z", "cup_z,colour") + "0,0,0,0,0,0,0,1\n",
            r"column 8 'colour' is unknown",
        ),
        (
            GOOD.replace("cup_z", "cup_z,time"),
            r"column 8 'time' repeats column 1",
        ),
        (
            GOOD + "0,0,0,0,0,0,0\n0.1,0,0,0,0,0,0\n0.1,0,0,0,0,0,0\n",
            r"line 4 \(row 2\), column time: 0.1 s is not greater",
        ),
        (
            GOOD + "0,0,0,0,0,0,0\n0.1,0,abc,0,0,0,0\n",
            r"line 3 \(row 1\), column hand_y: 'abc' is not a number",
        ),
        (
            GOOD + "0,0,0,0,0,0,0\n0.1,0,0,0,nan,0,0\n",
            r"line 3 \(row 1\), column cup_x: nan",
        ),
        (
            GOOD + "0,0,0,0,0,0,0\n0.1,0,0,0,0,0\n",
            r"line 3 \(row 1\): 6 cells but the header has 7",
        ),
        (
            GOOD.replace("cup_z", "cup_z,hand_qw,hand_qx")
            + "0,0,0,0,0,0,0,1,0\n",
            r"hand's rotation has columns \['hand_qw', 'hand_qx'\] but not "
            r"\['hand_qy', 'hand_qz'\]",
        ),
        (
            GOOD.replace("cup_z", "cup_z,joint_0,joint_2")
            + "0,0,0,0,0,0,0,1,1\n",
            r"joint_1 is missing",
        ),
        (GOOD + "0,0,0,0,0,0,0\n\n0.1,0,0,0,0,0,0\n", r"line 3: a blank line"),
        (GOOD + "0,0,0,0,0,0,0\n", r"time needs at least 2 samples"),
        (
            GOOD.replace("cup_z", "cup_z,gripper")
            + "0,0,0,0,0,0,0,0\n0.1,0,0,0,0,0,0,2\n",
            r"gripper\[1\] = 2.0 is outside \[0, 1\]",
        ),
        ("", r"empty file"),
    ],
)
def test_bad_csv_is_named(tmp_path, text, match):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(DemonstrationError, match=match) as error:
        Demonstration.from_csv(path)
    assert str(error.value).startswith(str(path))


# --- time normalisation -----------------------------------------------------


def test_normalize_time_gives_one_axis_over_the_mean_duration():
    demos = [synthetic_demo(0, 30), synthetic_demo(1, 40)]  # 5.8 s and 7.8 s
    normalized = normalize_time(demos, rate=10.0)
    for demo in normalized:
        np.testing.assert_allclose(demo.time, np.linspace(0.0, 6.8, 69))
    # Each keeps its own start and end.
    for before, after in zip(demos, normalized, strict=True):
        np.testing.assert_allclose(
            after.end_effector[[0, -1]], before.end_effector[[0, -1]]
        )
    learn_task(normalized, align=False)
    with pytest.raises(DemonstrationError, match="rate must be > 0"):
        normalize_time(demos, rate=-1.0)
    with pytest.raises(DemonstrationError, match="lower the rate"):
        normalize_time(demos, rate=1e6)


# --- the command line -------------------------------------------------------


def run(capsys, *args):
    rc = main([str(a) for a in args])
    captured = capsys.readouterr()
    return rc, captured.out, captured.err


def test_cli_learns_from_csv_and_a_bag(capsys, tmp_path, ros2_bag):
    csvs = []
    for seed in range(2):
        csvs.append(tmp_path / f"d{seed}.csv")
        demo = demonstrations_from_bag(
            ros2_bag, {**MAPPING, "segments": [[0.0 + seed, 5.0 + seed / 2]]}
        )[0]
        demo.to_csv(csvs[-1])
    mapping = tmp_path / "map.yaml"
    mapping.write_text(
        "hand: {frame: hand}\n"
        "objects: {cup: {frame: cup}, target: {topic: /target_pose}}\n"
        "gripper: {topic: /gripper}\n"
        "segments: [[0.0, 5.0], [1.0, 6.0]]\n"
    )
    model = tmp_path / "model.npz"
    rc, out, err = run(
        capsys, "learn", *csvs, ros2_bag, "--bag-mapping", mapping, "-o", model
    )
    assert rc == 0, err
    assert out.startswith(f"learned from 4 demonstrations -> {model}\n")
    assert TaskModel.load(model).num_demonstrations == 4


def error_line(rc, err):
    assert rc == 2, err
    assert "Traceback" not in err
    (line,) = err.strip().splitlines()
    assert line.startswith("drake-imitation learn: error: ")
    return line


def test_cli_refuses_bad_recordings_in_one_line(capsys, tmp_path, ros2_bag):
    model = tmp_path / "model.npz"
    bad = tmp_path / "bad.csv"
    bad.write_text(GOOD + "0,0,0,0,0,0,0\n0.1,0,x,0,0,0,0\n")
    line = error_line(*run(capsys, "learn", bad, "-o", model)[::2])
    assert f"{bad}, line 3 (row 1), column hand_y: 'x'" in line
    line = error_line(*run(capsys, "learn", ros2_bag, "-o", model)[::2])
    assert "--bag-mapping" in line
    other = tmp_path / "demo.txt"
    other.write_text("")
    line = error_line(*run(capsys, "learn", other, "-o", model)[::2])
    assert "not a demonstration; expected .npz, .csv" in line
    assert not model.exists()


def test_cli_resample_makes_no_align_work_on_different_lengths(
    capsys, tmp_path
):
    demos = []
    for seed, n in enumerate((30, 36, 44)):
        demos.append(tmp_path / f"demo_{seed}.npz")
        synthetic_demo(seed, n).save(demos[-1])
    model = tmp_path / "model.npz"
    line = error_line(
        *run(capsys, "learn", *demos, "--no-align", "-o", model)[::2]
    )
    assert "with --no-align, pass --resample RATE_HZ" in line
    rc, out, err = run(
        capsys, "learn", *demos, "--no-align", "--resample", 10, "-o", model
    )
    assert rc == 0, err
    learned = TaskModel.load(model)
    mean = np.mean([(n - 1) * 0.2 for n in (30, 36, 44)])
    assert learned.duration == pytest.approx(mean)
    assert math.isfinite(learned.relations["cup"].variance(1.0).max())
