"""Tests of drake_imitation.core.alignment (DDTW, Sec. IV-B)."""

import numpy as np
import pytest
from dtaidistance import dtw

from drake_imitation.core.alignment import (
    align,
    alignment_features,
    ddtw,
    derivative_estimate,
    progress,
    reference_index,
    shape_features,
    speed_normalized,
)
from drake_imitation.core.demonstration import Demonstration
from drake_imitation.errors import DemonstrationError, ImitationError


def signal(t):
    """A smooth 3-D curve without straight stretches, t in [0, 1]."""
    return np.stack(
        [
            np.sin(2 * np.pi * t),
            0.5 * np.cos(3 * np.pi * t),
            t**2 + 0.3 * np.sin(5 * np.pi * t),
        ],
        axis=-1,
    )


def warp(u, amplitude):
    """A monotone nonlinear warp of [0, 1] onto itself."""
    return u + amplitude * np.sin(np.pi * u) * (1 + 0.5 * np.cos(np.pi * u))


def warp_index_error(path, num_a, num_b, amplitude):
    """Largest distance (in samples) of a path pair from the true warp.

    b[j] = signal(warp(u_j)), so b's sample j is a's (fractional) sample
    f(j) = (Ta - 1) warp(u_j). A pair (i, j) is off by |i - f(j)| along a's
    axis or |j - f^-1(i)| along b's; the smaller is its distance from the
    true warp curve.
    """
    pairs = np.asarray(path)
    ub = np.linspace(0.0, 1.0, num_b)
    true_i = (num_a - 1) * warp(ub, amplitude)
    true_j = np.interp(np.arange(num_a), true_i, np.arange(num_b))
    error_i = np.abs(pairs[:, 0] - true_i[pairs[:, 1]])
    error_j = np.abs(pairs[:, 1] - true_j[pairs[:, 0]])
    return np.minimum(error_i, error_j).max()


def test_derivative_estimate_of_ramp_is_slope():
    x = np.column_stack([3.0 * np.arange(10), -0.5 * np.arange(10) + 2.0])
    np.testing.assert_allclose(
        derivative_estimate(x), np.tile([3.0, -0.5], (10, 1))
    )
    np.testing.assert_allclose(derivative_estimate(np.arange(5.0)), 1.0)


def test_derivative_estimate_formula_and_ends():
    x = np.array([0.0, 1.0, 4.0, 9.0, 16.0])
    d = derivative_estimate(x)
    # ((x[i] - x[i-1]) + (x[i+1] - x[i-1]) / 2) / 2
    np.testing.assert_allclose(d[1:-1], [1.5, 3.5, 5.5])
    assert d[0] == d[1] and d[-1] == d[-2]
    np.testing.assert_allclose(derivative_estimate([2.0, 5.0]), [3.0, 3.0])


def test_ddtw_of_itself_is_zero_and_diagonal():
    a = signal(np.linspace(0, 1, 50))
    for normalize in (False, True):
        cost, path = ddtw(a, a, normalize=normalize)
        assert cost == 0.0
        assert path == [(i, i) for i in range(50)]


def test_ddtw_ignores_a_constant_offset():
    a = signal(np.linspace(0, 1, 60))
    cost, path = ddtw(a, a + [0.3, -1.0, 2.0])
    assert cost == pytest.approx(0.0, abs=1e-12)
    assert path == [(i, i) for i in range(60)]


def test_ddtw_path_is_monotone_from_start_to_end():
    rng = np.random.default_rng(3)
    a, b = rng.normal(size=(40, 2)), rng.normal(size=(55, 2))
    for normalize in (False, True):
        cost, path = ddtw(a, b, normalize=normalize)
        assert path[0] == (0, 0) and path[-1] == (39, 54)
        steps = np.diff(np.asarray(path), axis=0)
        assert (
            ((steps == [1, 0]) | (steps == [0, 1]) | (steps == [1, 1]))
            .all(axis=1)
            .all()
        )
        assert all(type(i) is int and type(j) is int for i, j in path)
        assert cost > 0.0


def test_ddtw_cost_is_dtaidistance_distance_of_derivatives():
    rng = np.random.default_rng(4)
    a, b = rng.normal(size=(30, 3)), rng.normal(size=(25, 3))
    cost, path = ddtw(a, b)
    da, db = derivative_estimate(a), derivative_estimate(b)
    expected_path, expected = dtw.warping_path_fast(
        da, db, include_distance=True
    )
    assert cost == pytest.approx(expected)
    assert path == expected_path
    # sqrt of the summed squared distances along the path.
    pairs = np.asarray(path)
    along = np.sum((da[pairs[:, 0]] - db[pairs[:, 1]]) ** 2)
    assert cost == pytest.approx(np.sqrt(along))


def test_ddtw_one_dimensional_input():
    a = np.sin(np.linspace(0, 3, 40))
    cost, path = ddtw(a, a[:, None] * 2.0)
    assert path[0] == (0, 0) and path[-1] == (39, 39)
    assert cost > 0


@pytest.mark.parametrize(
    "num_a, num_b, amplitude",
    [(300, 240, 0.12), (200, 350, 0.15), (400, 400, 0.1)],
)
def test_ddtw_recovers_known_warp(num_a, num_b, amplitude):
    a = signal(np.linspace(0.0, 1.0, num_a))
    b = signal(warp(np.linspace(0.0, 1.0, num_b), amplitude))
    _, path = ddtw(a, b, normalize=True)
    # Measured: 0.57-0.66 samples (speed ratios 0.65-1.7).
    assert warp_index_error(path, num_a, num_b, amplitude) < 1.0
    # Plain per-sample-derivative DDTW is biased by the speed ratio
    # (measured 9-20 samples here): the reason `align` normalises.
    _, plain = ddtw(a, b)
    assert warp_index_error(plain, num_a, num_b, amplitude) > 3.0


def test_ddtw_plain_recovers_uniformly_resampled_warp():
    # Same length, warp only shifts samples slightly: per-sample speeds
    # then match and plain DDTW is accurate too.
    a = signal(np.linspace(0.0, 1.0, 300))
    b = signal(warp(np.linspace(0.0, 1.0, 300), 0.01))
    _, path = ddtw(a, b)
    assert warp_index_error(path, 300, 300, 0.01) < 2.0


def test_shape_features():
    x = np.column_stack([np.linspace(0, 2, 11), np.zeros(11)])
    features = shape_features(x)
    assert features.shape == (11, 3)
    np.testing.assert_allclose(features[:, 0], 1 / np.sqrt(1.01))
    np.testing.assert_allclose(features[:, 1], 0.0)
    np.testing.assert_allclose(progress(x), np.linspace(0, 1, 11))
    np.testing.assert_array_equal(progress(np.ones((4, 2))), 0.0)
    np.testing.assert_array_equal(speed_normalized(np.zeros((3, 2))), 0.0)


@pytest.mark.parametrize(
    "a, b, match",
    [
        (np.zeros((1, 3)), np.zeros((5, 3)), "a needs at least 2 samples"),
        (np.zeros((5, 3)), np.zeros((5, 2)), "a has 3 columns"),
        (np.zeros((5, 3, 1)), np.zeros((5, 3)), "shape"),
        (np.array([[0.0], [np.nan]]), np.zeros((5, 1)), r"a\[1, 0\] is nan"),
        (np.zeros((5, 1)), np.array([[0.0], [np.inf]]), r"b\[1, 0\] is inf"),
        (np.array(["x", "y"]), np.zeros(2), "real numbers"),
    ],
)
def test_ddtw_bad_inputs(a, b, match):
    with pytest.raises(ImitationError, match=match):
        ddtw(a, b)


def test_derivative_estimate_bad_input():
    with pytest.raises(ImitationError, match="at least 2"):
        derivative_estimate(np.zeros((1, 2)))


# A pick-and-place-like task: approach the cup, pause and grasp, carry it
# over an arc to the target, pause and release, retreat upwards.
START = np.array([0.4, -0.3, 0.3])
CUP = np.array([0.5, 0.0, 0.05])
TARGET = np.array([0.3, 0.3, 0.05])
END = np.array([0.3, 0.3, 0.3])


def min_jerk(x):
    x = np.clip(x, 0.0, 1.0)
    return x**3 * (10 - 15 * x + 6 * x**2)


def task_path(phase):
    """End-effector position (N, 3) m at task phases in [0, 1]."""
    phase = np.asarray(phase)[:, None]
    approach = START + min_jerk(phase / 0.3) * (CUP - START)
    a = min_jerk((phase - 0.4) / 0.4)
    carry = CUP + a * (TARGET - CUP) + [0, 0, 0.15] * np.sin(np.pi * a)
    retreat = TARGET + min_jerk((phase - 0.85) / 0.15) * (END - TARGET)
    return np.where(
        phase < 0.3,
        approach,
        np.where(
            phase < 0.4,
            CUP,
            np.where(
                phase < 0.8, carry, np.where(phase < 0.85, TARGET, retreat)
            ),
        ),
    )


JOINT_MAP = np.array(
    [[1.0, 0.5, 0.0, 0.1], [0.0, 1.0, 0.2, 0.1], [0.3, 0, 1, 0]]
)


def warped_demo(num_samples, amplitude, shift, noise=0.0, seed=0):
    """A demonstration at 100 Hz whose phase runs at non-uniform speed."""
    u = np.linspace(0.0, 1.0, num_samples)
    phase = u + amplitude * np.sin(2 * np.pi * u + shift) * np.sin(np.pi * u)
    ee = task_path(phase)
    ee = ee + noise * np.random.default_rng(seed).normal(size=ee.shape)
    gripper = ((phase > 0.35) & (phase < 0.825)).astype(float)
    demo = Demonstration(
        5.0 + np.arange(num_samples) / 100.0,
        ee,
        {
            "cup": np.tile(CUP, (num_samples, 1)) + 0.01 * seed,
            "target": np.tile(TARGET, (num_samples, 1)),
        },
        joints=ee @ JOINT_MAP,
        gripper=gripper,
    )
    return demo, phase


def rms(x, y):
    return float(np.sqrt(np.mean(np.sum((x - y) ** 2, axis=1))))


@pytest.mark.parametrize("noise", [0.0, 0.001])
def test_align_time_warped_copies(noise):
    specs = [(400, 0.06, 0.3), (330, 0.1, 1.5), (520, 0.08, -1.0)]
    demos = [
        warped_demo(n, a, s, noise=noise, seed=k)[0]
        for k, (n, a, s) in enumerate(specs)
    ]
    ref = demos[0]
    aligned = align(demos, reference=0)
    assert aligned[0] is ref
    for k in (1, 2):
        demo, out = demos[k], aligned[k]
        np.testing.assert_array_equal(out.time, ref.time)
        # Before: each demonstration uniformly rescaled to the reference's
        # duration. Measured 34 and 68 mm before; 2-5 mm after, with or
        # without 1 mm noise.
        uniform = demo.resampled(
            demo.time[0] + np.linspace(0, demo.duration, ref.num_samples)
        )
        before = rms(uniform.end_effector, ref.end_effector)
        after = rms(out.end_effector, ref.end_effector)
        assert before > 0.03
        assert after < 0.2 * before
        assert after < 0.008
        # Objects, joints and gripper are carried along.
        assert out.object_names == demo.object_names
        cup = demo.objects["cup"][0]
        np.testing.assert_allclose(out.objects["cup"], np.tile(cup, (400, 1)))
        np.testing.assert_allclose(out.joints, out.end_effector @ JOINT_MAP)
        assert out.gripper is not None
        assert np.all((out.gripper >= 0) & (out.gripper <= 1))
        # The grasp instant lines up within 2 reference samples.
        grasp_ref = np.argmax(ref.gripper > 0.5)
        grasp_out = np.argmax(out.gripper > 0.5)
        assert abs(grasp_ref - grasp_out) <= 2


def test_align_plain_ddtw_is_available_and_weaker():
    specs = [(400, 0.06, 0.3), (330, 0.1, 1.5)]
    demos = [warped_demo(n, a, s)[0] for n, a, s in specs]
    plain = align(demos, reference=0, normalize=False)
    shaped = align(demos, reference=0)
    ref = demos[0].end_effector
    assert rms(shaped[1].end_effector, ref) < rms(plain[1].end_effector, ref)


def test_align_means_of_matched_samples():
    # Reference twice as long: the path matches each demo sample to two
    # reference samples or vice versa; every field is the mean.
    ref, _ = warped_demo(200, 0.0, 0.0)
    other, _ = warped_demo(100, 0.0, 0.0)
    aligned = align([ref, other], reference=0)[1]
    _, path = ddtw(
        alignment_features(ref), alignment_features(other), normalize=True
    )
    pairs = np.asarray(path)
    for i in (0, 57, 199):
        js = pairs[pairs[:, 0] == i, 1]
        np.testing.assert_allclose(
            aligned.end_effector[i], other.end_effector[js].mean(axis=0)
        )
        np.testing.assert_allclose(
            aligned.joints[i], other.joints[js].mean(axis=0)
        )


def test_reference_policy():
    demos = [
        warped_demo(n, a, s)[0]
        for n, a, s in [(300, 0.1, 0.0), (320, 0.0, 0.0), (310, 0.1, 3.0)]
    ]
    # The unwarped one lies between the two oppositely warped ones.
    assert reference_index(demos) == 1
    aligned = align(demos)
    assert aligned[1] is demos[1]
    assert all(len(d.time) == 320 for d in aligned)
    assert reference_index(demos[:2]) == 0
    assert reference_index(demos[:1]) == 0
    assert align(demos[:1])[0] is demos[0]


def test_align_errors():
    demo, _ = warped_demo(100, 0.0, 0.0)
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
        align([demo, demo, missing])
    with pytest.raises(DemonstrationError, match="out of range"):
        align([demo, demo], reference=2)
    with pytest.raises(DemonstrationError, match="int index"):
        align([demo, demo], reference="0")
    with pytest.raises(DemonstrationError, match="no demonstrations"):
        align([])
