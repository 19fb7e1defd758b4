"""Orientation in demonstrations, rotation tracks in the task model, and
their learning (core, no pydrake)."""

import numpy as np
import pytest

from drake_imitation.core import rotations
from drake_imitation.core.alignment import align
from drake_imitation.core.demonstration import (
    Demonstration,
    check_compatible,
)
from drake_imitation.core.learning import learn_task
from drake_imitation.core.relations import (
    GaussianTrack,
    RotationTrack,
    TaskModel,
)
from drake_imitation.errors import (
    DemonstrationError,
    ImitationError,
    ModelFileError,
)

Z = np.array([0.0, 0.0, 1.0])


def about_z(angles):
    return rotations.exp_map(np.outer(angles, Z))


def quaternions_about_z(angles):
    return rotations.matrix_to_quaternion(about_z(angles))


def oriented_demo(seed=0, num_samples=35, orientation=True):
    """A 7 s demonstration: the tool stays upright (tilt ~0.5 degree) and
    turns freely about the vertical (yaw differs between demonstrations);
    the cup's frame is known, the target's is not."""
    rng = np.random.default_rng(seed)
    time = np.linspace(0.0, 7.0, num_samples) * (1.0 + 0.05 * seed)
    phase = time / time[-1]
    cup = np.array([0.4, -0.1, 0.0]) + rng.normal(0, 0.01, 3)
    target = np.array([0.4, 0.2, 0.0]) + rng.normal(0, 0.01, 3)
    ee = np.outer(1 - phase, cup) + np.outer(phase, target)
    ee[:, 2] += 0.1 * np.sin(np.pi * phase)
    extra = {}
    if orientation:
        yaw = rng.uniform(-0.8, 0.8) + 0.3 * phase
        tilt = rng.normal(0, 0.01, (num_samples, 2))
        world = rotations.exp_map(np.column_stack([tilt, yaw]))
        cup_yaw = rng.uniform(-0.5, 0.5)
        extra = dict(
            orientation=rotations.matrix_to_quaternion(world),
            object_orientations={
                "cup": quaternions_about_z(np.full(num_samples, cup_yaw))
            },
        )
    return Demonstration(
        time,
        ee,
        {
            "cup": np.tile(cup, (num_samples, 1)),
            "target": np.tile(target, (num_samples, 1)),
        },
        gripper=((phase > 0.3) & (phase < 0.7)).astype(float),
        **extra,
    )


def plain(demo):
    """The same demonstration without orientations."""
    return Demonstration(
        demo.time, demo.end_effector, demo.objects, gripper=demo.gripper
    )


# --- Demonstration ----------------------------------------------------------


def test_orientation_is_normalised_and_read_only():
    demo = oriented_demo()
    q = np.array(demo.orientation) * 1.0005
    scaled = Demonstration(
        demo.time, demo.end_effector, demo.objects, orientation=q
    )
    np.testing.assert_allclose(np.linalg.norm(scaled.orientation, axis=1), 1)
    assert not scaled.orientation.flags.writeable
    assert not demo.object_orientations["cup"].flags.writeable
    with pytest.raises(TypeError):
        demo.object_orientations["target"] = demo.orientation
    assert plain(demo).orientation is None
    assert dict(plain(demo).object_orientations) == {}


@pytest.mark.parametrize(
    "change, match",
    [
        (lambda q: q[:, :3], r"orientation must have shape \(T, 4\)"),
        (lambda q: q[:-1], "orientation has 34 samples but time has 35"),
        (lambda q: _set(q, (7, 2), np.nan), r"orientation\[7, 2\] is NaN"),
        (lambda q: _set(q, (4,), 2 * q[4]), r"orientation\[4\] has norm 2"),
        (lambda q: _set(q, (9,), 0.0), r"orientation\[9\] has norm 0"),
    ],
)
def test_bad_orientation_names_field_and_index(change, match):
    demo = oriented_demo()
    with pytest.raises(DemonstrationError, match=match):
        Demonstration(
            demo.time,
            demo.end_effector,
            demo.objects,
            orientation=change(np.array(demo.orientation)),
        )


def _set(array, index, value):
    array[index] = value
    return array


def test_bad_object_orientations_name_the_object():
    demo = oriented_demo()
    q = np.array(demo.orientation)
    args = (demo.time, demo.end_effector, demo.objects)
    with pytest.raises(DemonstrationError, match="'bowl'.*no such object"):
        Demonstration(*args, object_orientations={"bowl": q})
    q[3] *= 1.1
    with pytest.raises(
        DemonstrationError, match=r"object_orientations\['cup'\]\[3\] has norm"
    ):
        Demonstration(*args, object_orientations={"cup": q})
    with pytest.raises(DemonstrationError, match="object_orientations must"):
        Demonstration(*args, object_orientations=[q])
    world = {"world": np.zeros((35, 3))}
    with pytest.raises(DemonstrationError, match="'world'"):
        Demonstration(
            demo.time,
            demo.end_effector,
            world,
            object_orientations={"world": demo.orientation},
        )


def test_save_load_round_trip_with_orientation(tmp_path):
    demo = oriented_demo()
    demo.save(tmp_path / "demo.npz")
    with np.load(tmp_path / "demo.npz") as data:
        assert int(data["format_version"]) == 2
        assert "object_orientation/cup" in data.files
    back = Demonstration.load(tmp_path / "demo.npz")
    np.testing.assert_array_equal(back.orientation, demo.orientation)
    assert list(back.object_orientations) == ["cup"]
    np.testing.assert_array_equal(
        back.object_orientations["cup"], demo.object_orientations["cup"]
    )


def test_a_version_1_demonstration_file_still_loads(tmp_path):
    path = tmp_path / "old.npz"
    with open(path, "wb") as f:
        np.savez(
            f,
            kind=np.array("drake_imitation.Demonstration"),
            format_version=np.array(1),
            time=np.arange(3.0),
            end_effector=np.zeros((3, 3)),
            **{"object/cup": np.ones((3, 3))},
        )
    demo = Demonstration.load(path)
    assert demo.orientation is None and demo.object_names == ("cup",)
    # Orientation keys did not exist in version 1.
    with open(path, "wb") as f:
        np.savez(
            f,
            kind=np.array("drake_imitation.Demonstration"),
            format_version=np.array(1),
            time=np.arange(3.0),
            end_effector=np.zeros((3, 3)),
            orientation=np.tile([1.0, 0, 0, 0], (3, 1)),
        )
    with pytest.raises(ModelFileError, match="unexpected keys"):
        Demonstration.load(path)


def test_a_bad_orientation_in_a_file_names_file_field_and_index(tmp_path):
    oriented_demo().save(tmp_path / "demo.npz")
    with np.load(tmp_path / "demo.npz") as data:
        arrays = {k: data[k] for k in data.files}
    arrays["orientation"][5] = [0.0, 0.0, 0.0, 3.0]
    np.savez(tmp_path / "demo.npz", **arrays)
    with pytest.raises(
        DemonstrationError, match=r"demo.npz: orientation\[5\] has norm 3"
    ):
        Demonstration.load(tmp_path / "demo.npz")


def test_resampled_slerps_orientations():
    time = np.array([0.0, 1.0, 2.0])
    demo = Demonstration(
        time,
        np.zeros((3, 3)),
        {"cup": np.zeros((3, 3))},
        orientation=quaternions_about_z([0.0, 1.0, -1.0]),
        object_orientations={"cup": quaternions_about_z([0.0, 2.0, 2.0])},
    )
    half = demo.resampled(np.array([0.0, 0.5, 1.25, 2.0]))
    np.testing.assert_allclose(
        half.orientation, quaternions_about_z([0.0, 0.5, 0.5, -1.0]), atol=1e-14
    )
    np.testing.assert_allclose(
        half.object_orientations["cup"],
        quaternions_about_z([0.0, 1.0, 2.0, 2.0]),
        atol=1e-14,
    )


def test_check_compatible_requires_the_same_orientations():
    demos = [oriented_demo(0), oriented_demo(1)]
    check_compatible(demos)
    with pytest.raises(DemonstrationError, match="demonstration 1 has no end"):
        check_compatible([demos[0], plain(demos[1])])
    other = Demonstration(
        demos[1].time,
        demos[1].end_effector,
        demos[1].objects,
        gripper=demos[1].gripper,
        orientation=demos[1].orientation,
    )
    with pytest.raises(
        DemonstrationError, match=r"demonstration 1 has orientations of"
    ):
        check_compatible([demos[0], other])


def test_align_carries_orientations_onto_the_reference_time():
    demos = [oriented_demo(k) for k in range(3)]
    aligned = align(demos, reference=0)
    for demo, original in zip(aligned[1:], demos[1:], strict=True):
        assert demo.orientation.shape == (demos[0].num_samples, 4)
        # Each aligned rotation is a mean of the original's samples: its
        # yaw lies within the original's range.
        yaw = rotations.log_map(
            rotations.quaternion_to_matrix(demo.orientation)
        )
        yaw0 = rotations.log_map(
            rotations.quaternion_to_matrix(original.orientation)
        )
        assert yaw[:, 2].min() >= yaw0[:, 2].min() - 1e-9
        assert yaw[:, 2].max() <= yaw0[:, 2].max() + 1e-9
        np.testing.assert_allclose(
            demo.object_orientations["cup"],
            original.object_orientations["cup"][: demo.num_samples],
            atol=1e-12,
        )


# --- RotationTrack ------------------------------------------------------------


def test_rotation_track_interpolates_by_slerp_and_clamps():
    times = np.array([0.0, 1.0, 3.0])
    q = np.array([[1.0, 0, 0, 0], [0.0, 1, 0, 0], [0.0, 0, 1, 0]])
    track = RotationTrack(times, q, np.zeros((3, 3)))
    for t, (a, b, s) in {0.5: (0, 1, 0.5), 2.0: (1, 2, 0.5)}.items():
        expected = rotations.interpolate_rotations(
            [0.0, 1.0], track.means[[a, b]], [s]
        )[0]
        np.testing.assert_allclose(track.mean(t), expected, atol=1e-15)
        # Slerp of the quaternions, independently.
        q0, q1 = q[a], q[b]
        angle = np.arccos(np.clip(q0 @ q1, -1, 1))
        slerp = (np.sin(0.5 * angle) * (q0 + q1)) / np.sin(angle)
        np.testing.assert_allclose(
            track.mean(t), rotations.quaternion_to_matrix(slerp), atol=1e-15
        )
    np.testing.assert_allclose(track.mean(-5.0), np.eye(3))
    np.testing.assert_allclose(track.mean(9.0), track.means[2])
    assert track.mean(0.5).shape == (3, 3)


def test_rotation_track_arrays_match_scalars():
    rng = np.random.default_rng(0)
    times = np.cumsum(rng.uniform(0.1, 0.3, 20))
    R = rotations.quaternion_to_matrix(rng.normal(size=(20, 4)))
    track = RotationTrack(times, R, rng.uniform(0, 0.1, (20, 3)))
    t = np.linspace(times[0] - 1, times[-1] + 1, 101)
    many = track.mean(t)
    assert many.shape == (101, 3, 3)
    np.testing.assert_allclose(
        many, np.stack([track.mean(x) for x in t]), atol=1e-14
    )
    np.testing.assert_allclose(
        np.swapaxes(many, 1, 2) @ many,
        np.broadcast_to(np.eye(3), many.shape),
        atol=1e-13,
    )
    np.testing.assert_allclose(track.means, R, atol=1e-14)
    variance = track.variance(t)
    assert variance.shape == (101, 3) and track.variance(1.0).shape == (3,)
    linear = GaussianTrack(times, np.zeros((20, 3)), track.variances)
    np.testing.assert_array_equal(variance, linear.variance(t))
    assert track.quaternions.shape == (20, 4)
    assert (track.quaternions[:, 0] >= 0).all()
    for array in (track.times, track.quaternions, track.variances):
        assert not array.flags.writeable


def test_a_single_time_rotation_track():
    track = RotationTrack([0.0], [[1.0, 0, 0, 0]], [[0.1, 0.2, 0.3]])
    np.testing.assert_array_equal(track.mean(4.0), np.eye(3))
    assert track.mean(np.array([0.0, 1.0])).shape == (2, 3, 3)
    np.testing.assert_array_equal(track.variance(2.0), [0.1, 0.2, 0.3])


@pytest.mark.parametrize(
    "times, means, variances, match",
    [
        ([0, 1], np.eye(3)[None].repeat(3, 0), np.zeros((2, 3)), "means must"),
        ([0, 1], [[2.0, 0, 0, 0]] * 2, np.zeros((2, 3)), r"quaternions\[0\]"),
        ([0, 1], [np.eye(3), 2 * np.eye(3)], np.zeros((2, 3)), r"means\[1\]"),
        ([0, 1], [np.eye(3), -np.eye(3)], np.zeros((2, 3)), r"means\[1\]"),
        ([0, 1], [[1.0, 0, 0, 0]] * 2, [[0, 0, 0], [0, -1, 0]], r"\[1, 1\]"),
        ([0, 1], [[1.0, 0, 0, 0]] * 2, np.zeros((2, 1)), "variances must"),
        ([1, 0], [[1.0, 0, 0, 0]] * 2, np.zeros((2, 3)), r"times\[1\]"),
        ([0, 1], [[1.0, np.nan, 0, 0]] * 2, np.zeros((2, 3)), "quaternions"),
    ],
)
def test_rotation_track_validation(times, means, variances, match):
    with pytest.raises(ImitationError, match=match):
        RotationTrack(times, means, variances)


# --- TaskModel --------------------------------------------------------------


def test_task_model_orientations_default_and_names():
    relation = GaussianTrack([0.0, 1.0], np.zeros((2, 3)), np.ones((2, 3)))
    model = TaskModel(1.0, {"cup": relation})
    assert dict(model.orientations) == {}
    track = RotationTrack([0.0, 1.0], [[1.0, 0, 0, 0]] * 2, np.ones((2, 3)))
    model = TaskModel(
        1.0, {"cup": relation}, orientations={"world": track, "cup": track}
    )
    assert list(model.orientations) == ["world", "cup"]
    with pytest.raises(ImitationError, match="'bowl'"):
        TaskModel(1.0, {"cup": relation}, orientations={"bowl": track})
    with pytest.raises(ImitationError, match=r"orientations\['world'\]"):
        TaskModel(1.0, {"cup": relation}, orientations={"world": relation})


def test_task_model_save_load_round_trip_with_orientations(tmp_path):
    model = learn_task([oriented_demo(k) for k in range(3)])
    assert set(model.orientations) == {"world", "cup"}
    model.save(tmp_path / "model.npz")
    with np.load(tmp_path / "model.npz") as data:
        assert int(data["format_version"]) == 2
        assert data["orientation/world/quaternions"].shape[1] == 4
    back = TaskModel.load(tmp_path / "model.npz")
    assert list(back.orientations) == list(model.orientations)
    for name, track in model.orientations.items():
        loaded = back.orientations[name]
        np.testing.assert_array_equal(loaded.times, track.times)
        np.testing.assert_array_equal(loaded.quaternions, track.quaternions)
        np.testing.assert_array_equal(loaded.variances, track.variances)
        np.testing.assert_array_equal(loaded.mean(1.234), track.mean(1.234))


def _old_model_arrays():
    t = np.array([0.0, 1.0])
    return {
        "kind": np.array("drake_imitation.TaskModel"),
        "format_version": np.array(1),
        "duration": np.array(1.0),
        "bandwidth": np.array(0.2),
        "num_demonstrations": np.array(2),
        "relation/cup/times": t,
        "relation/cup/means": np.zeros((2, 3)),
        "relation/cup/variances": np.ones((2, 3)),
    }


def test_a_version_1_task_model_file_still_loads(tmp_path):
    path = tmp_path / "old.npz"
    with open(path, "wb") as f:
        np.savez(f, **_old_model_arrays())
    model = TaskModel.load(path)
    assert model.relation_names == ("cup",)
    assert dict(model.orientations) == {}
    arrays = _old_model_arrays()
    arrays["orientation/world/times"] = np.array([0.0, 1.0])
    with open(path, "wb") as f:
        np.savez(f, **arrays)
    with pytest.raises(ModelFileError, match="unexpected key"):
        TaskModel.load(path)


@pytest.mark.parametrize(
    "key, value, match",
    [
        ("orientation/world/quaternions", None, "missing key"),
        ("orientation/world/means", np.zeros((2, 4)), "unexpected key"),
        (
            "orientation/world/quaternions",
            np.array([[1.0, 0, 0, 0], [0.5, 0, 0, 0]]),
            r"orientation/world: quaternions\[1\] has norm 0.5",
        ),
        (
            "orientation/world/variances",
            np.array([[0.0, 0, 0], [0, 0, -1]]),
            r"orientation/world: variances\[1, 2\]",
        ),
        ("orientation/bowl/times", np.array([0.0, 1.0]), "missing key"),
    ],
)
def test_bad_orientation_keys_name_file_and_key(tmp_path, key, value, match):
    arrays = _old_model_arrays()
    arrays["format_version"] = np.array(2)
    arrays["orientation/world/times"] = np.array([0.0, 1.0])
    arrays["orientation/world/quaternions"] = np.tile([1.0, 0, 0, 0], (2, 1))
    arrays["orientation/world/variances"] = np.zeros((2, 3))
    if value is None:
        del arrays[key]
    else:
        arrays[key] = value
    path = tmp_path / "model.npz"
    with open(path, "wb") as f:
        np.savez(f, **arrays)
    with pytest.raises(ModelFileError, match=f"model.npz: .*{match}"):
        TaskModel.load(path)


# --- learn_task -------------------------------------------------------------


def test_learn_task_orientation_false_learns_none_and_positions_unchanged():
    demos = [oriented_demo(k) for k in range(4)]
    without = learn_task(demos, orientation=False)
    reference = learn_task([plain(d) for d in demos])
    with_orientation = learn_task(demos)
    assert dict(without.orientations) == {}
    assert dict(reference.orientations) == {}
    for model in (without, with_orientation):
        for name, track in reference.relations.items():
            np.testing.assert_array_equal(
                model.relations[name].means, track.means
            )
            np.testing.assert_array_equal(
                model.relations[name].variances, track.variances
            )
        np.testing.assert_array_equal(
            model.gripper.means, reference.gripper.means
        )


def test_learned_world_track_is_loose_about_z_only():
    demos = [oriented_demo(k) for k in range(4)]
    model = learn_task(demos, orientation_variance_floor=1e-3)
    world = model.orientations["world"]
    positional = model.relations["cup"]
    np.testing.assert_array_equal(world.times, positional.times)
    sigma_deg = np.degrees(np.sqrt(world.variances))
    assert (sigma_deg[:, 2] > 15).all()
    # Tilt noise of 0.6 degree is below the floor of 1.8 degrees.
    np.testing.assert_allclose(world.variances[:, :2], 1e-3)
    # The mean keeps the tool's z axis vertical.
    up = world.mean(world.times)[:, :, 2]
    assert np.degrees(np.arccos(up[:, 2])).max() < 1.0


def test_learned_object_track_is_the_rotation_relative_to_the_object():
    # Demonstrations on one time axis, so the learned means are checkable:
    # R_OE = Rz(yaw_E - yaw_O) with a common relative yaw.
    time = np.linspace(0.0, 7.0, 36)
    demos = []
    for offset in [-0.6, 0.1, 0.5, 0.9]:
        yaw = offset + 0.2 * time
        demos.append(
            Demonstration(
                time,
                np.column_stack([time, np.sin(time), 0 * time]),
                {"cup": np.zeros((36, 3))},
                orientation=quaternions_about_z(yaw),
                object_orientations={"cup": quaternions_about_z(yaw - 0.3)},
            )
        )
    model = learn_task(demos, align=False)
    cup = model.orientations["cup"]
    np.testing.assert_allclose(
        cup.mean(cup.times),
        np.broadcast_to(about_z([0.3])[0], (len(cup.times), 3, 3)),
        atol=1e-12,
    )
    np.testing.assert_allclose(cup.variances, 1e-3)
    world_yaw = rotations.log_map(model.orientations["world"].means)[:, 2]
    # offset-mean + 0.2 t, except within ~5 bandwidths of the ends, where
    # the window is one sided.
    inner = (cup.times > 1.5) & (cup.times < 5.5)
    np.testing.assert_allclose(
        world_yaw[inner], 0.225 + 0.2 * cup.times[inner], atol=1e-9
    )


def test_learn_task_rejects_a_bad_orientation_floor():
    with pytest.raises(ImitationError, match="orientation_variance_floor"):
        learn_task([oriented_demo(0)], orientation_variance_floor=-1.0)


def test_inspect_shows_where_each_orientation_axis_is_tight():
    from drake_imitation.cli import describe

    text = describe(learn_task([oriented_demo(k) for k in range(4)]))
    lines = text.splitlines()
    start = lines.index("orientation in world (sigma per axis of that frame):")
    x, y, z = lines[start + 1 : start + 4]
    assert x.startswith("  x: sigma 1.8 .. 1.8 deg; tight (< 10 deg): 0.00-")
    assert y.startswith("  y: sigma 1.8")
    assert z.endswith("tight (< 10 deg): never")
    assert "orientation in object cup" in text
