"""Tests of drake_imitation.core.demonstration."""

import zipfile

import numpy as np
import pytest

from drake_imitation.core.demonstration import Demonstration, check_compatible
from drake_imitation.errors import DemonstrationError, ModelFileError


def make_demo(num_samples=20, joints=True, gripper=True, seed=0):
    rng = np.random.default_rng(seed)
    time = 1.5 + np.linspace(0.0, 2.0, num_samples)
    return Demonstration(
        time,
        rng.normal(size=(num_samples, 3)),
        {
            "cup": rng.normal(size=(num_samples, 3)),
            "target": rng.normal(size=(num_samples, 3)),
        },
        joints=rng.normal(size=(num_samples, 7)) if joints else None,
        gripper=rng.uniform(size=num_samples) if gripper else None,
    )


def assert_same(a, b):
    np.testing.assert_array_equal(a.time, b.time)
    np.testing.assert_array_equal(a.end_effector, b.end_effector)
    assert a.object_names == b.object_names
    for name in a.object_names:
        np.testing.assert_array_equal(a.objects[name], b.objects[name])
    for field in ("joints", "gripper"):
        x, y = getattr(a, field), getattr(b, field)
        assert (x is None) == (y is None)
        if x is not None:
            np.testing.assert_array_equal(x, y)


def test_properties():
    demo = make_demo()
    assert demo.num_samples == 20
    assert demo.duration == pytest.approx(2.0)
    assert demo.object_names == ("cup", "target")
    assert demo.num_joints == 7
    assert "Demonstration(" in repr(demo)


def test_arrays_are_read_only_copies():
    positions = np.zeros((3, 3))
    objects = {"cup": positions}
    demo = Demonstration([0.0, 1.0, 2.0], np.zeros((3, 3)), objects)
    positions[0, 0] = 5.0
    objects["other"] = positions
    assert demo.objects["cup"][0, 0] == 0.0
    assert demo.object_names == ("cup",)
    with pytest.raises(ValueError):
        demo.end_effector[0, 0] = 1.0
    with pytest.raises(TypeError):
        demo.objects["x"] = positions


@pytest.mark.parametrize("joints", [True, False])
@pytest.mark.parametrize("gripper", [True, False])
def test_save_load_round_trip(tmp_path, joints, gripper):
    demo = make_demo(joints=joints, gripper=gripper)
    path = tmp_path / "demo.npz"
    demo.save(path)
    assert_same(demo, Demonstration.load(path))
    # Only the final file is left behind (no temporary files).
    assert [p.name for p in tmp_path.iterdir()] == ["demo.npz"]


def test_save_without_npz_suffix_writes_that_name(tmp_path):
    demo = make_demo()
    path = tmp_path / "demo"
    demo.save(path)
    assert [p.name for p in tmp_path.iterdir()] == ["demo"]
    assert_same(demo, Demonstration.load(path))


def test_nan_in_object_names_object_and_index():
    demo = make_demo()
    cup = np.array(demo.objects["cup"])
    cup[13, 1] = np.nan
    with pytest.raises(DemonstrationError, match=r"objects\['cup'\]\[13, 1\]"):
        Demonstration(demo.time, demo.end_effector, {"cup": cup})


def test_inf_in_end_effector():
    ee = np.zeros((4, 3))
    ee[2, 0] = np.inf
    with pytest.raises(
        DemonstrationError, match=r"end_effector\[2, 0\] is inf"
    ):
        Demonstration(np.arange(4.0), ee, {})


def test_mismatched_lengths():
    with pytest.raises(DemonstrationError, match="end_effector has 9 samples"):
        Demonstration(np.arange(10.0), np.zeros((9, 3)), {})
    with pytest.raises(DemonstrationError, match=r"objects\['cup'\] has 8"):
        Demonstration(
            np.arange(10.0), np.zeros((10, 3)), {"cup": np.ones((8, 3))}
        )
    with pytest.raises(DemonstrationError, match="joints has 11"):
        Demonstration(
            np.arange(10.0), np.zeros((10, 3)), {}, joints=np.zeros((11, 2))
        )
    with pytest.raises(DemonstrationError, match="gripper has 3"):
        Demonstration(
            np.arange(10.0), np.zeros((10, 3)), {}, gripper=np.zeros(3)
        )


def test_wrong_shapes():
    with pytest.raises(DemonstrationError, match=r"shape \(T, 3\)"):
        Demonstration(np.arange(5.0), np.zeros((5, 2)), {})
    with pytest.raises(DemonstrationError, match=r"objects\['cup'\] must"):
        Demonstration(np.arange(5.0), np.zeros((5, 3)), {"cup": np.zeros(5)})
    with pytest.raises(DemonstrationError, match=r"time must have shape"):
        Demonstration(np.zeros((5, 1)), np.zeros((5, 3)), {})


def test_one_sample():
    with pytest.raises(
        DemonstrationError, match="needs at least 2 samples, got 1"
    ):
        Demonstration([0.0], np.zeros((1, 3)), {})


def test_time_must_increase():
    with pytest.raises(DemonstrationError, match=r"time\[2\] = 1.0 s"):
        Demonstration([0.0, 1.0, 1.0], np.zeros((3, 3)), {})


def test_gripper_out_of_range():
    with pytest.raises(DemonstrationError, match=r"gripper\[1\] = 1.5"):
        Demonstration(
            [0.0, 1.0, 2.0], np.zeros((3, 3)), {}, gripper=[0.0, 1.5, 1.0]
        )


def test_bad_names_and_types():
    with pytest.raises(DemonstrationError, match="invalid name ''"):
        Demonstration([0.0, 1.0], np.zeros((2, 3)), {"": np.zeros((2, 3))})
    with pytest.raises(DemonstrationError, match="invalid name 3"):
        Demonstration([0.0, 1.0], np.zeros((2, 3)), {3: np.zeros((2, 3))})
    with pytest.raises(DemonstrationError, match="objects must be a mapping"):
        Demonstration([0.0, 1.0], np.zeros((2, 3)), [np.zeros((2, 3))])
    with pytest.raises(DemonstrationError, match="time must hold real"):
        Demonstration(["a", "b"], np.zeros((2, 3)), {})


def test_resampled_interpolates_linearly():
    time = np.array([0.0, 1.0, 3.0])
    ee = np.array([[0.0, 0.0, 0.0], [1.0, 2.0, 3.0], [3.0, 2.0, 1.0]])
    demo = Demonstration(
        time, ee, {"cup": ee + 1.0}, joints=ee[:, :2], gripper=[0.0, 1.0, 1.0]
    )
    new = demo.resampled([0.0, 0.5, 2.0, 3.0])
    np.testing.assert_allclose(
        new.end_effector,
        [[0, 0, 0], [0.5, 1, 1.5], [2, 2, 2], [3, 2, 1]],
    )
    np.testing.assert_allclose(new.objects["cup"], new.end_effector + 1.0)
    np.testing.assert_allclose(new.joints, new.end_effector[:, :2])
    np.testing.assert_allclose(new.gripper, [0.0, 0.5, 1.0, 1.0])
    with pytest.raises(DemonstrationError, match="outside"):
        demo.resampled([0.0, 3.5])


def test_corrupt_file(tmp_path):
    path = tmp_path / "demo.npz"
    path.write_bytes(b"this is not a zip archive at all")
    with pytest.raises(ModelFileError, match="demo.npz"):
        Demonstration.load(path)


def test_truncated_file(tmp_path):
    path = tmp_path / "demo.npz"
    make_demo().save(path)
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    with pytest.raises(ModelFileError, match="demo.npz"):
        Demonstration.load(path)


def test_missing_file(tmp_path):
    with pytest.raises(ModelFileError, match="no such file"):
        Demonstration.load(tmp_path / "absent.npz")


def _rewrite(path, drop=(), **replace):
    with np.load(path) as data:
        arrays = {k: data[k] for k in data.files if k not in drop}
    arrays.update(replace)
    np.savez(path, **arrays)


def test_wrong_version(tmp_path):
    path = tmp_path / "demo.npz"
    make_demo().save(path)
    _rewrite(path, format_version=np.array(3))
    with pytest.raises(ModelFileError, match="demo.npz: format_version 3"):
        Demonstration.load(path)


def test_wrong_kind(tmp_path):
    path = tmp_path / "demo.npz"
    make_demo().save(path)
    _rewrite(path, kind=np.array("drake_imitation.TaskModel"))
    with pytest.raises(ModelFileError, match="TaskModel"):
        Demonstration.load(path)


def test_missing_key(tmp_path):
    path = tmp_path / "demo.npz"
    make_demo().save(path)
    _rewrite(path, drop=("end_effector",))
    with pytest.raises(ModelFileError, match="missing key 'end_effector'"):
        Demonstration.load(path)


def test_unexpected_key(tmp_path):
    path = tmp_path / "demo.npz"
    make_demo().save(path)
    _rewrite(path, objects_cup=np.zeros((20, 3)))
    with pytest.raises(ModelFileError, match="unexpected keys"):
        Demonstration.load(path)


def test_npy_file(tmp_path):
    path = tmp_path / "demo.npy"
    np.save(path, np.zeros(3))
    with pytest.raises(ModelFileError, match="not an .npz"):
        Demonstration.load(path)


@pytest.mark.parametrize(
    "content", [b"cup, target\n0.1, 0.2\n", b"\x80\x04K\x01."]
)
def test_text_or_pickle_is_not_an_npz(tmp_path, content):
    # Not "contains pickled data ... load it unsafely": a plain refusal.
    path = tmp_path / "demo.npz"
    path.write_bytes(content)
    with pytest.raises(ModelFileError) as info:
        Demonstration.load(path)
    message = str(info.value)
    assert "demo.npz: not an .npz archive" in message
    assert "unsafely" not in message and "allow_pickle" not in message


def test_invalid_content_names_file(tmp_path):
    path = tmp_path / "demo.npz"
    make_demo().save(path)
    with np.load(path) as data:
        ee = np.array(data["end_effector"])
    ee[4, 2] = np.nan
    _rewrite(path, end_effector=ee)
    with pytest.raises(
        DemonstrationError, match=r"demo.npz: end_effector\[4, 2\]"
    ):
        Demonstration.load(path)


def test_zip_without_arrays(tmp_path):
    path = tmp_path / "demo.npz"
    with zipfile.ZipFile(path, "w") as archive:
        archive.writestr("readme.txt", "hello")
    with pytest.raises(ModelFileError, match="demo.npz"):
        Demonstration.load(path)


def test_check_compatible():
    a = make_demo()
    b = Demonstration(
        a.time,
        a.end_effector,
        {"cup": a.objects["cup"]},
        joints=a.joints,
        gripper=a.gripper,
    )
    with pytest.raises(
        DemonstrationError,
        match=r"demonstration 1 has objects \['cup'\] but demonstration 0 "
        r"has \['cup', 'target'\] \(missing \['target'\]\)",
    ):
        check_compatible([a, b])
    c = make_demo(joints=False)
    with pytest.raises(
        DemonstrationError, match="demonstration 2 has no joints"
    ):
        check_compatible([a, a, c])
    d = make_demo(gripper=False)
    with pytest.raises(
        DemonstrationError, match="demonstration 1 has no gripper command"
    ):
        check_compatible([a, d])
    with pytest.raises(DemonstrationError, match="demonstration 1 is a str"):
        check_compatible([a, "demo"])
    with pytest.raises(DemonstrationError, match="no demonstrations"):
        check_compatible([])
    assert check_compatible((a, a)) == [a, a]
