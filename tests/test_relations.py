"""Tests of drake_imitation.core.relations (Sec. IV-C, Eq. 7-9)."""

import numpy as np
import pytest

from drake_imitation.core.demonstration import Demonstration
from drake_imitation.core.learning import learn_task
from drake_imitation.core.parzen import parzen_mean_variance
from drake_imitation.core.relations import GaussianTrack, TaskModel
from drake_imitation.errors import (
    DemonstrationError,
    ImitationError,
    ModelFileError,
)


def naive_parzen(sample_times, samples, query_times, h):
    """Eq. 7-9 literally, with loops (reference implementation)."""

    def kernel(x):
        return np.exp(-0.5 * x**2)  # Eq. 8

    def mu(t_query):
        num = np.zeros(samples.shape[2])
        den = 0.0
        for d in range(samples.shape[0]):
            for i, t in enumerate(sample_times):
                w = kernel((t_query - t) / h)
                num += w * samples[d, i]
                den += w
        return num / den

    mean_at_samples = [mu(t) for t in sample_times]
    means, variances = [], []
    for tq in query_times:
        num = np.zeros(samples.shape[2])
        den = 0.0
        for d in range(samples.shape[0]):
            for i, t in enumerate(sample_times):
                w = kernel((tq - t) / h)
                num += w * (samples[d, i] - mean_at_samples[i]) ** 2
                den += w
        means.append(mu(tq))
        variances.append(num / den)
    return np.array(means), np.array(variances)


def test_parzen_matches_literal_equations():
    rng = np.random.default_rng(0)
    times = np.sort(rng.uniform(0.0, 3.0, 40))
    samples = rng.normal(size=(3, 40, 2))
    queries = np.array([-1.0, 0.0, 0.7, 1.51, 3.0, 4.2])
    for h in (0.05, 0.2, 1.0):
        mean, var = parzen_mean_variance(times, samples, queries, h)
        expected_mean, expected_var = naive_parzen(times, samples, queries, h)
        np.testing.assert_allclose(mean, expected_mean, rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(var, expected_var, rtol=1e-12, atol=1e-14)


def test_parzen_constant_samples():
    times = np.linspace(0.0, 2.0, 50)
    samples = np.broadcast_to([0.3, -1.2, 5.0], (4, 50, 3))
    mean, var = parzen_mean_variance(times, samples, times, 0.2)
    np.testing.assert_allclose(mean, np.broadcast_to([0.3, -1.2, 5.0], (50, 3)))
    np.testing.assert_allclose(var, 0.0, atol=1e-24)


def test_parzen_weights_normalise_even_far_from_samples():
    # Irregular times, queries many bandwidths away: exp(-u^2/2) underflows
    # there, yet the normalised weights still give the constant exactly.
    times = np.array([0.0, 0.01, 0.5, 0.51, 2.0])
    samples = np.full((2, 5, 1), 7.25)
    queries = np.array([-100.0, 1.25, 1000.0])
    mean, var = parzen_mean_variance(times, samples, queries, 0.05)
    np.testing.assert_allclose(mean, 7.25, rtol=1e-15)
    np.testing.assert_allclose(var, 0.0, atol=1e-28)
    # Far outside, only the nearest sample counts.
    samples = np.arange(5.0)[None, :, None]
    mean, _ = parzen_mean_variance(times, samples, queries, 0.05)
    np.testing.assert_allclose(mean[[0, 2], 0], [0.0, 4.0], atol=1e-100)


def test_parzen_two_demos_symmetric_around_constant():
    c = 0.04
    times = np.linspace(0.0, 1.0, 30)
    samples = np.stack([np.full((30, 3), 2.0 + c), np.full((30, 3), 2.0 - c)])
    mean, var = parzen_mean_variance(times, samples, times, 0.2)
    np.testing.assert_allclose(mean, 2.0, rtol=1e-14)
    np.testing.assert_allclose(var, c**2, rtol=1e-10)


def test_parzen_recovers_mean_and_variance_of_gaussian_samples():
    rng = np.random.default_rng(42)
    times = np.linspace(0.0, 4.0, 200)
    sigma = np.array([0.1, 0.02])
    true_mean = np.column_stack([np.sin(0.5 * times), 0.3 * times])
    samples = true_mean + sigma * rng.normal(size=(400, 200, 2))
    queries = np.linspace(0.8, 3.2, 25)
    mean, var = parzen_mean_variance(times, samples, queries, 0.2)
    # Away from the ends, a Gaussian kernel of width h scales a sinusoid of
    # frequency w by exp(-(w h)^2 / 2) and leaves a linear function intact.
    expected = np.column_stack(
        [np.exp(-((0.5 * 0.2) ** 2) / 2) * np.sin(0.5 * queries), 0.3 * queries]
    )
    np.testing.assert_allclose(mean, expected, atol=3e-3)
    np.testing.assert_allclose(
        var, np.broadcast_to(sigma**2, var.shape), rtol=0.1
    )


def test_parzen_shapes_and_speed_for_8_demos_1000_samples():
    rng = np.random.default_rng(1)
    times = np.linspace(0.0, 10.0, 1000)
    samples = rng.normal(size=(8, 1000, 23))
    mean, var = parzen_mean_variance(
        times, samples, np.linspace(0, 10, 1001), 0.2
    )
    assert mean.shape == var.shape == (1001, 23)
    assert np.all(var > 0)


@pytest.mark.parametrize(
    "args, match",
    [
        (
            ([0.0, 1.0], np.zeros((1, 2, 1)), [0.5], 0.0),
            "bandwidth must be > 0",
        ),
        (([0.0, 1.0], np.zeros((1, 3, 1)), [0.5], 0.2), "samples has 3"),
        (([0.0, 1.0], np.zeros((2, 1)), [0.5], 0.2), r"shape \(D, T, d\)"),
        (([1.0, 0.0], np.zeros((1, 2, 1)), [0.5], 0.2), "not greater"),
        (([0.0, 1.0], np.full((1, 2, 1), np.nan), [0.5], 0.2), "is nan"),
        (([0.0, 1.0], np.zeros((1, 2, 1)), [[0.5]], 0.2), "query_times"),
    ],
)
def test_parzen_bad_inputs(args, match):
    with pytest.raises(ImitationError, match=match):
        parzen_mean_variance(*args)


def make_track():
    times = np.array([0.0, 1.0, 3.0])
    means = np.array([[0.0, 1.0], [2.0, 1.0], [4.0, -1.0]])
    variances = np.array([[1.0, 0.5], [3.0, 0.5], [1.0, 0.1]])
    return GaussianTrack(times, means, variances)


def test_gaussian_track_interpolates_and_clamps():
    track = make_track()
    assert track.dim == 2
    np.testing.assert_allclose(track.mean(0.5), [1.0, 1.0])
    np.testing.assert_allclose(track.mean(2.0), [3.0, 0.0])
    np.testing.assert_allclose(track.variance(2.0), [2.0, 0.3])
    np.testing.assert_array_equal(track.mean(-5.0), [0.0, 1.0])
    np.testing.assert_array_equal(track.mean(3.0), [4.0, -1.0])
    np.testing.assert_array_equal(track.variance(10.0), [1.0, 0.1])
    assert track.mean(1.0).shape == (2,)


def test_gaussian_track_scalar_and_array_agree():
    track = make_track()
    t = np.array([-1.0, 0.0, 0.25, 1.0, 1.7, 2.999, 3.0, 7.0])
    means, variances = track.mean(t), track.variance(t)
    assert means.shape == variances.shape == (8, 2)
    for k, tk in enumerate(t):
        np.testing.assert_array_equal(track.mean(tk), means[k])
        np.testing.assert_array_equal(track.mean(float(tk)), means[k])
        np.testing.assert_array_equal(track.variance(tk), variances[k])
    assert track.mean(np.array([])).shape == (0, 2)
    assert track.mean(np.float32(0.5)).shape == (2,)
    assert track.mean(np.array(0.5)).shape == (2,)
    assert track.mean(1).shape == (2,)


def test_gaussian_track_results_do_not_alias_storage():
    track = make_track()
    value = track.mean(-1.0)
    value[0] = 99.0
    assert track.mean(-1.0)[0] == 0.0
    with pytest.raises(ValueError):
        track.means[0, 0] = 1.0


def test_gaussian_track_single_time():
    track = GaussianTrack([2.0], [[1.0, 2.0, 3.0]], [[0.1, 0.2, 0.3]])
    np.testing.assert_array_equal(track.mean(0.0), [1.0, 2.0, 3.0])
    np.testing.assert_array_equal(track.variance(5.0), [0.1, 0.2, 0.3])
    assert track.mean(np.array([0.0, 2.0, 9.0])).shape == (3, 3)


@pytest.mark.parametrize(
    "args, match",
    [
        (([0.0, 1.0], [[0.0], [1.0]], [[1.0], [-1.0]]), "negative"),
        (([0.0, 0.0], [[0.0], [1.0]], [[1.0], [1.0]]), "not greater"),
        (([0.0, 1.0], [[0.0], [1.0]], [[1.0]]), "shape of means"),
        (([0.0, 1.0], [[0.0], [np.inf]], [[1.0], [1.0]]), r"means\[1, 0\]"),
        (([], np.zeros((0, 1)), np.zeros((0, 1))), "K >= 1"),
    ],
)
def test_gaussian_track_bad_inputs(args, match):
    with pytest.raises(ImitationError, match=match):
        GaussianTrack(*args)


def test_gaussian_track_nan_time():
    with pytest.raises(ImitationError, match="NaN"):
        make_track().mean(float("nan"))
    with pytest.raises(ImitationError, match=r"t\[1\] is NaN"):
        make_track().mean(np.array([0.0, np.nan]))


def moving_demo(num_samples=301, offset=0.0, seed=None, gripper=True):
    """A slow smooth motion past two fixed objects, 3 s at 100 Hz."""
    time = 10.0 + np.linspace(0.0, 3.0, num_samples)
    phase = time - time[0]
    ee = np.column_stack(
        [0.1 * phase, 0.05 * np.sin(phase), 0.2 + 0.02 * phase**2]
    )
    if seed is not None:
        ee = ee + 0.002 * np.random.default_rng(seed).normal(size=ee.shape)
    objects = {
        "cup": np.tile([0.5 + offset, 0.0, 0.05], (num_samples, 1)),
        "target": np.tile([0.2, 0.3 - offset, 0.05], (num_samples, 1)),
    }
    joints = np.column_stack([ee[:, 0], ee[:, 1] - ee[:, 2]])
    grip = (phase > 1.5).astype(float) if gripper else None
    return Demonstration(time, ee, objects, joints=joints, gripper=grip)


def test_learn_single_demo_relations_are_object_minus_end_effector():
    demo = moving_demo()
    model = learn_task([demo])
    assert model.relation_names == ("cup", "target")
    assert model.num_demonstrations == 1
    assert model.duration == pytest.approx(3.0)
    assert model.bandwidth == 0.2
    t = demo.time - demo.time[0]
    inner = (t > 0.6) & (t < 2.4)  # away from the boundary bias
    # Up to the smoothing bias of the kernel, about h^2 |x''| / 2 < 2 mm.
    for name in model.relation_names:
        expected = demo.objects[name] - demo.end_effector
        np.testing.assert_allclose(
            model.relations[name].mean(t[inner]), expected[inner], atol=2e-3
        )
    np.testing.assert_allclose(
        model.joints.mean(t[inner]), demo.joints[inner], atol=2e-3
    )
    assert model.joints.dim == 2
    assert model.gripper.dim == 1
    # The grid: from 0 to the duration in steps of min(h / 4, 0.01 s).
    grid = model.relations["cup"].times
    assert grid[0] == 0.0 and grid[-1] == pytest.approx(3.0)
    np.testing.assert_allclose(np.diff(grid), 0.01)


def test_learn_variance_floors():
    model = learn_task(
        [moving_demo()],
        relation_variance_floor=2e-5,
        joint_variance_floor=3e-4,
        gripper_variance_floor=4e-4,
    )
    # One smooth demo: Eq. 9 gives ~0 variance away from the grasp.
    for track, floor in [
        (model.relations["cup"], 2e-5),
        (model.joints, 3e-4),
        (model.gripper, 4e-4),
    ]:
        assert np.all(track.variances >= floor)
        assert np.mean(track.variances == floor) > 0.5
    # The gripper step is uncertain around the grasp (t = 1.5 s).
    assert model.gripper.variance(1.5)[0] > 0.05


def test_learn_several_demos_variance_reflects_spread():
    demos = [
        moving_demo(offset=c, seed=k) for k, c in enumerate([-0.02, 0.0, 0.02])
    ]
    model = learn_task(demos, relation_variance_floor=0.0)
    cup = model.relations["cup"]
    # x offsets -0.02, 0, 0.02: population variance 2.67e-4 m^2 plus the
    # 2 mm noise of the end effector (4e-6 m^2).
    np.testing.assert_allclose(cup.variance(1.0)[0], 2.0 / 3.0 * 4e-4, rtol=0.1)
    assert cup.variance(1.0)[2] < 2e-5
    expected = [0.35, -0.05 * np.sin(1.5), 0.05 - 0.2 - 0.02 * 1.5**2]
    np.testing.assert_allclose(cup.mean(1.5), expected, atol=3e-3)


def test_learn_without_alignment():
    demos = [moving_demo(offset=c) for c in (-0.01, 0.01)]
    model = learn_task(demos, align=False)
    np.testing.assert_allclose(
        model.relations["cup"].mean(1.0)[0], 0.4, atol=1e-3
    )
    short = moving_demo(num_samples=200)
    with pytest.raises(DemonstrationError, match="demonstration 1 has 200"):
        learn_task([demos[0], short], align=False)
    shifted = Demonstration(
        demos[1].time * 1.01,
        demos[1].end_effector,
        dict(demos[1].objects),
        joints=demos[1].joints,
        gripper=demos[1].gripper,
    )
    with pytest.raises(DemonstrationError, match="demonstration 1: time"):
        learn_task([demos[0], shifted], align=False)


def test_learn_8_demos_1000_samples_5_objects():
    rng = np.random.default_rng(5)
    demos = []
    for k in range(8):
        n = 1000 + 20 * k
        u = np.linspace(0.0, 1.0, n)
        phase = u + 0.05 * np.sin(np.pi * u) * np.sin(k + 2 * np.pi * u)
        ee = np.column_stack(
            [np.sin(3 * phase), np.cos(2 * phase), phase**2]
        ) + 0.001 * rng.normal(size=(n, 3))
        objects = {
            f"object{i}": np.tile(rng.normal(size=3), (n, 1)) for i in range(5)
        }
        demos.append(
            Demonstration(
                np.linspace(0.0, 10.0, n),
                ee,
                objects,
                joints=rng.normal(size=(n, 7)),
                gripper=(phase > 0.5).astype(float),
            )
        )
    model = learn_task(demos)
    assert len(model.relations) == 5
    assert model.joints.dim == 7
    assert model.num_demonstrations == 8


def test_learn_errors():
    demo = moving_demo()
    missing = Demonstration(
        demo.time,
        demo.end_effector,
        {"cup": demo.objects["cup"]},
        joints=demo.joints,
        gripper=demo.gripper,
    )
    with pytest.raises(
        DemonstrationError, match=r"demonstration 2 .*missing \['target'\]"
    ):
        learn_task([demo, demo, missing])
    no_gripper = moving_demo(gripper=False)
    with pytest.raises(
        DemonstrationError, match="demonstration 1 has no gripper"
    ):
        learn_task([demo, no_gripper])
    with pytest.raises(ImitationError, match="bandwidth must be > 0"):
        learn_task([demo], bandwidth=0.0)
    with pytest.raises(ImitationError, match="bandwidth must be > 0"):
        learn_task([demo], bandwidth=-1.0)
    with pytest.raises(ImitationError, match="grid_step"):
        learn_task([demo], grid_step=0.0)
    with pytest.raises(ImitationError, match="relation_variance_floor"):
        learn_task([demo], relation_variance_floor=-1.0)
    with pytest.raises(DemonstrationError, match="no demonstrations"):
        learn_task([])


def test_task_model_round_trip(tmp_path):
    model = learn_task(
        [moving_demo(offset=c) for c in (-0.01, 0.01)], grid_step=0.05
    )
    path = tmp_path / "model.npz"
    model.save(path)
    assert [p.name for p in tmp_path.iterdir()] == ["model.npz"]
    loaded = TaskModel.load(path)
    assert loaded.relation_names == model.relation_names
    assert loaded.duration == model.duration
    assert loaded.bandwidth == model.bandwidth
    assert loaded.num_demonstrations == 2
    pairs = [
        (loaded.relations[n], model.relations[n]) for n in model.relation_names
    ]
    pairs += [(loaded.joints, model.joints), (loaded.gripper, model.gripper)]
    for a, b in pairs:
        np.testing.assert_array_equal(a.times, b.times)
        np.testing.assert_array_equal(a.means, b.means)
        np.testing.assert_array_equal(a.variances, b.variances)


def test_task_model_without_joints_or_gripper(tmp_path):
    track = GaussianTrack([0.0, 1.0], np.zeros((2, 3)), np.ones((2, 3)))
    model = TaskModel(duration=1.0, relations={"cup": track})
    path = tmp_path / "m.npz"
    model.save(path)
    loaded = TaskModel.load(path)
    assert loaded.joints is None and loaded.gripper is None
    assert loaded.relation_names == ("cup",)
    with pytest.raises(TypeError):
        loaded.relations["x"] = track


def test_task_model_validation():
    track = GaussianTrack([0.0, 1.0], np.zeros((2, 3)), np.ones((2, 3)))
    with pytest.raises(ImitationError, match="dim 3"):
        TaskModel(duration=1.0, relations={"cup": make_track()})
    with pytest.raises(ImitationError, match="duration must be > 0"):
        TaskModel(duration=0.0, relations={"cup": track})
    with pytest.raises(ImitationError, match="gripper must be"):
        TaskModel(duration=1.0, relations={}, gripper=track)
    with pytest.raises(ImitationError, match="num_demonstrations"):
        TaskModel(duration=1.0, relations={}, num_demonstrations=0)


def _rewrite(path, drop=(), **replace):
    with np.load(path) as data:
        arrays = {k: data[k] for k in data.files if k not in drop}
    arrays.update(replace)
    np.savez(path, **arrays)


@pytest.fixture
def model_file(tmp_path):
    path = tmp_path / "model.npz"
    learn_task([moving_demo()], grid_step=0.1).save(path)
    return path


def test_task_model_wrong_version(model_file):
    _rewrite(model_file, format_version=np.array(7))
    with pytest.raises(ModelFileError, match="model.npz: format_version 7"):
        TaskModel.load(model_file)


def test_task_model_wrong_kind(model_file, tmp_path):
    path = tmp_path / "demo.npz"
    moving_demo().save(path)
    with pytest.raises(
        ModelFileError,
        match="demo.npz: holds a 'drake_imitation.Demonstration'",
    ):
        TaskModel.load(path)


def test_task_model_corrupt_and_truncated(model_file):
    data = model_file.read_bytes()
    model_file.write_bytes(data[: len(data) - 100])
    with pytest.raises(ModelFileError, match="model.npz"):
        TaskModel.load(model_file)
    model_file.write_bytes(b"garbage" * 50)
    with pytest.raises(ModelFileError, match="model.npz"):
        TaskModel.load(model_file)


def test_task_model_missing_or_bad_keys(model_file):
    _rewrite(model_file, drop=("relation/cup/variances",))
    with pytest.raises(
        ModelFileError, match="missing key 'relation/cup/variances'"
    ):
        TaskModel.load(model_file)
    _rewrite(model_file, drop=("duration",))
    with pytest.raises(ModelFileError, match="missing key 'duration'"):
        TaskModel.load(model_file)


def test_task_model_invalid_values(model_file):
    with np.load(model_file) as data:
        variances = np.array(data["joints/variances"])
    variances[3, 1] = -1.0
    _rewrite(model_file, **{"joints/variances": variances})
    with pytest.raises(
        ModelFileError, match=r"model.npz: joints: variances\[3, 1\]"
    ):
        TaskModel.load(model_file)
