"""Tests of the local polynomial estimators (core.local_polynomial)
against known truth, beside the paper's Parzen estimator, and of `learn_task`'s
`estimator` switch on demonstrations that still move at their ends."""

import numpy as np
import pytest

from drake_imitation.core.demonstration import Demonstration
from drake_imitation.core.kinematics import PointKinematics
from drake_imitation.core.learning import (
    DEFAULT_ESTIMATOR,
    ESTIMATORS,
    learn_task,
)
from drake_imitation.core.local_polynomial import (
    local_polynomial_mean_variance,
    local_polynomial_rotation_mean_variance,
)
from drake_imitation.core.parzen import (
    parzen_mean_variance,
    parzen_rotation_mean_variance,
)
from drake_imitation.core.relations import TaskModel
from drake_imitation.core.reproduction import reproduce
from drake_imitation.core.rotations import exp_map, geodesic_angle
from drake_imitation.errors import ImitationError

TIMES = np.linspace(0.0, 3.0, 61)
H = 0.2
# How far a one-sided Parzen window at the end of TIMES reaches back on
# average, seconds: a trend of slope v lags by v times this there.
END_LAG = np.average(3.0 - TIMES, weights=np.exp(-0.5 * ((TIMES - 3) / H) ** 2))


def _trend(values, num_demos=4):
    """(D, T, 3) samples, every demonstration the same trend in x."""
    x = np.column_stack([values, -0.5 * values, np.zeros_like(values)])
    return np.stack([x] * num_demos)


def naive_local_polynomial(times, samples, queries, h, degree):
    """The weighted polynomial fits, one `np.linalg.lstsq` per query and
    dimension (reference implementation): the intercept for the samples,
    then a line's for their squared residuals about the mean at their own
    time."""
    num_demos = samples.shape[0]

    def intercepts(values, at, degree=degree):  # values (D, T, c)
        out = []
        for tq in at:
            w = np.tile(np.exp(-0.5 * ((times - tq) / h) ** 2), num_demos)
            x = np.tile(times - tq, num_demos)[:, None] ** np.arange(degree + 1)
            root = np.sqrt(w)[:, None]
            out.append(
                [
                    np.linalg.lstsq(
                        root * x,
                        root[:, 0] * values[:, :, c].reshape(-1),
                        rcond=None,
                    )[0][0]
                    for c in range(values.shape[2])
                ]
            )
        return np.array(out)

    residuals = samples - intercepts(samples, times)[None]
    variances = np.maximum(intercepts(residuals**2, queries, 1), 0.0)
    return intercepts(samples, queries), variances


@pytest.mark.parametrize("degree", [1, 2])
def test_local_polynomial_matches_the_weighted_least_squares_definition(
    degree,
):
    rng = np.random.default_rng(3)
    times = np.sort(rng.uniform(0.0, 3.0, 50))
    samples = rng.normal(size=(3, 50, 2)) + np.sin(times)[None, :, None]
    queries = np.array([0.0, 0.03, 1.2, 2.9, 3.0])
    for h in (0.1, 0.3, 1.0):
        mean, var = local_polynomial_mean_variance(
            times, samples, queries, h, degree
        )
        expected_mean, expected_var = naive_local_polynomial(
            times, samples, queries, h, degree
        )
        np.testing.assert_allclose(mean, expected_mean, rtol=0, atol=1e-10)
        np.testing.assert_allclose(var, expected_var, rtol=0, atol=1e-10)


def test_linear_trend_is_exact_at_both_ends_with_no_spread():
    samples = _trend(0.3 + 0.12 * TIMES)
    mean, var = local_polynomial_mean_variance(TIMES, samples, TIMES, H)
    np.testing.assert_allclose(mean, samples[0], rtol=0, atol=1e-12)
    assert np.max(var) < 1e-14
    # Parzen lags by velocity x END_LAG at the ends.
    parzen, parzen_var = parzen_mean_variance(TIMES, samples, TIMES, H)
    lag = 0.12 * END_LAG
    assert samples[0, -1, 0] - parzen[-1, 0] == pytest.approx(lag, 1e-9)
    assert parzen[0, 0] - samples[0, 0, 0] == pytest.approx(lag, 1e-9)
    assert parzen_var[-1, 0] > 1e-5


def test_quadratic_boundary_bias_is_under_a_tenth_of_parzens():
    values = 0.05 * TIMES**2 - 0.2 * TIMES
    samples = _trend(values)
    mean, _ = local_polynomial_mean_variance(TIMES, samples, TIMES, H)
    parzen, _ = parzen_mean_variance(TIMES, samples, TIMES, H)
    for end in (0, -1):
        ours = abs(mean[end, 0] - values[end])
        theirs = abs(parzen[end, 0] - values[end])
        assert ours <= theirs / 10, (end, ours, theirs)
    # In the interior both carry the same curvature bias, h^2 f'' / 2.
    middle = len(TIMES) // 2
    curvature = 0.5 * H**2 * 0.1
    assert mean[middle, 0] - values[middle] == pytest.approx(curvature, 1e-3)
    assert parzen[middle, 0] - values[middle] == pytest.approx(curvature, 1e-3)


def test_local_quadratic_is_exact_for_a_quadratic_trend():
    values = 0.05 * TIMES**2 - 0.2 * TIMES
    samples = _trend(values)
    mean, var = local_polynomial_mean_variance(TIMES, samples, TIMES, H, 2)
    np.testing.assert_allclose(mean, samples[0], rtol=0, atol=1e-12)
    assert np.max(var) < 1e-14


def test_too_few_sample_times_fall_back_to_a_lower_degree():
    # Two sample times: a line through them, no parabola.
    times = np.array([0.0, 1.0])
    samples = np.array([[[0.0], [1.0]], [[0.2], [1.2]]])
    mean, _ = local_polynomial_mean_variance(times, samples, [0.0, 0.5], 0.4, 2)
    np.testing.assert_allclose(mean[:, 0], [0.1, 0.6], atol=1e-12)
    # One: the constant.
    mean, var = local_polynomial_mean_variance(
        times[:1], samples[:, :1], [0.0, 0.3], 0.4, 2
    )
    np.testing.assert_allclose(mean[:, 0], [0.1, 0.1], atol=1e-12)
    np.testing.assert_allclose(var[:, 0], [0.01, 0.01], atol=1e-12)


def test_demonstrations_agreeing_at_their_end_have_no_spread_there():
    # Four demonstrations fan out from one end point, still moving there.
    slopes = np.array([0.05, 0.08, 0.11, 0.15])
    left = 3.0 - TIMES
    samples = np.stack(
        [
            np.column_stack([1.0 - s * left, 0.3 - 0.4 * s * left, 0 * left])
            for s in slopes
        ]
    )
    _, var = local_polynomial_mean_variance(TIMES, samples, TIMES, H)
    _, parzen_var = parzen_mean_variance(TIMES, samples, TIMES, H)
    assert np.max(var[-1]) < 1e-12
    assert np.max(parzen_var[-1]) > 1e-5
    # and the spread grows away from the end, as the demonstrations do.
    assert var[0, 0] == pytest.approx(np.var(slopes * 3.0), rel=0.02)


def test_constant_angular_velocity_is_exact_at_both_ends():
    offsets = np.array([0.0, 0.01, 0.02, 0.03])
    axis = np.array([1.0, 2.0, 2.0]) / 3.0
    rotations = np.stack(
        [exp_map(np.outer(0.6 * TIMES + o, axis)) for o in offsets]
    )
    truth = exp_map(np.outer(0.6 * TIMES + offsets.mean(), axis))
    means, variances = local_polynomial_rotation_mean_variance(
        TIMES, rotations, TIMES, H
    )
    assert np.max(geodesic_angle(means, truth)) < 1e-9
    # The spread is the offsets' spread, along the axis only.
    spread = np.var(offsets) * axis**2
    np.testing.assert_allclose(variances, np.tile(spread, (61, 1)), atol=1e-9)
    parzen, _ = parzen_rotation_mean_variance(TIMES, rotations, TIMES, H)
    lag = geodesic_angle(parzen[-1], truth[-1])
    assert lag == pytest.approx(0.6 * END_LAG, 1e-6)


def _moving_end_demos(num_demos=5, seed=0, lengthen=0.3):
    """Reaches of about 0.4 m from varied starts to one goal, still moving
    at 10 cm/s when they end there (a point imitator's demonstrations)."""
    rng = np.random.default_rng(seed)
    goal = np.array([0.5, 0.1, 0.8])
    demos = []
    for k in range(num_demos):
        duration = 3.0 + lengthen * k
        time = np.arange(0.0, duration + 1e-9, 0.05)
        start = goal + np.array([-0.35, 0.15, 0.1]) + rng.normal(0, 0.03, 3)
        s = time / duration
        # Eases in, ends at a speed of 0.1 m/s along the last direction.
        shape = s**2 * (3 - 2 * s)
        end_speed = 0.1 * duration / np.linalg.norm(goal - start)
        shape = shape + end_speed * (s**3 - s**2)
        hand = start + np.outer(shape, goal - start)
        demos.append(
            Demonstration(time, hand, {"goal": np.tile(goal, (len(time), 1))})
        )
    return demos, goal


def test_reproduction_ends_where_demonstrations_end_while_moving():
    demos, goal = _moving_end_demos()
    speeds = [
        np.linalg.norm(d.end_effector[-1] - d.end_effector[-5]) / 0.2
        for d in demos
    ]
    assert min(speeds) > 0.05  # still moving at 5-15 cm/s
    new_start = goal + np.array([-0.3, 0.25, 0.05])  # no demonstration's
    errors = {}
    for estimator in ESTIMATORS:
        model = learn_task(demos, estimator=estimator)
        end_mean = model.relations["goal"].mean(model.duration)
        run = reproduce(
            model,
            PointKinematics(),
            new_start,
            {"goal": goal},
            joint_constraints=False,
        )
        errors[estimator] = (
            np.linalg.norm(end_mean),
            np.linalg.norm(run.end_effector[-1] - goal),
        )
    # Both end within 2 mm; what the line leaves is its curvature bias at
    # the end (about 0.4 f'' h^2 one-sided), the hand decelerating into the
    # goal, which the parabola does not have.
    for estimator in ("local_linear", "local_quadratic"):
        relation_end, reached = errors[estimator]
        assert relation_end < 2e-3 and reached < 2e-3, estimator
    assert errors["local_quadratic"][0] < 0.5 * errors["local_linear"][0]
    assert learn_task(demos).relations["goal"].mean(0.0) == pytest.approx(
        learn_task(demos, estimator="local_quadratic")
        .relations["goal"]
        .mean(0.0)
    )
    # The paper's estimator stops short by about velocity x h.
    assert errors["parzen"][0] > 5e-3


def test_learn_task_rejects_an_unknown_estimator():
    demos, _ = _moving_end_demos(2)
    with pytest.raises(ImitationError, match="estimator must be one of"):
        learn_task(demos, estimator="gaussian_process")


def test_parzen_estimator_is_the_papers_equations():
    demos, _ = _moving_end_demos(3, lengthen=0.0)
    model = learn_task(demos, estimator="parzen", align=False)
    times = demos[0].time
    samples = np.stack([d.objects["goal"] - d.end_effector for d in demos])
    mean, var = parzen_mean_variance(
        times, samples, model.relations["goal"].times, 0.2
    )
    np.testing.assert_allclose(model.relations["goal"].means, mean)
    np.testing.assert_allclose(
        model.relations["goal"].variances, np.maximum(var, 1e-5)
    )


def test_the_model_records_its_estimator(tmp_path):
    demos, _ = _moving_end_demos(2)
    for estimator in ESTIMATORS:
        model = learn_task(demos, estimator=estimator)
        assert model.estimator == estimator
        model.save(tmp_path / "model.npz")
        assert TaskModel.load(tmp_path / "model.npz").estimator == estimator
    assert learn_task(demos).estimator == DEFAULT_ESTIMATOR
    # A model built by hand (or saved before) records none.
    bare = TaskModel(duration=1.0, relations=model.relations)
    bare.save(tmp_path / "bare.npz")
    assert TaskModel.load(tmp_path / "bare.npz").estimator is None
    with pytest.raises(ImitationError, match="estimator must be"):
        TaskModel(duration=1.0, relations=model.relations, estimator=3)
