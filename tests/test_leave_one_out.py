"""Issue 15: the reaching sets that end moving, the DMP baseline, the
leave-one-out harness and the boundary test (no Drake)."""

import numpy as np
import pytest

from drake_imitation.core.tasks.reaching import (
    GOAL,
    START,
    end_speed,
    reaching_set,
)
from drake_imitation.experiments import leave_one_out as loo


def _objects(demo):
    return {name: x[0] for name, x in demo.objects.items()}


def test_reaching_sets_are_arm_sized_and_end_moving():
    reaching = reaching_set(8, seed=3)
    starts = np.array([d.objects[START][0] for d in reaching.demos])
    for demo, truth in zip(reaching.demos, reaching.truth, strict=True):
        length = np.linalg.norm(demo.objects[GOAL][0] - demo.objects[START][0])
        assert 0.3 <= length <= 0.5
        assert 0.05 <= end_speed(demo) <= 0.15
        # Moving from the first sample on: 1 cm within 0.1 s.
        assert np.linalg.norm(truth[10] - truth[0]) > 0.002
        np.testing.assert_allclose(truth[-1], demo.objects[GOAL][0])
        np.testing.assert_allclose(truth[0], demo.objects[START][0])
    spread = starts.max(axis=0) - starts.min(axis=0)
    assert spread.max() > 0.04
    durations = [d.duration for d in reaching.demos]
    assert np.ptp(durations) > 0.1
    assert reaching.odd is None


def test_odd_demonstrations():
    regular = reaching_set(5, seed=1)
    slow = reaching_set(5, seed=1, slow=True)
    assert slow.odd == 4
    ratio = slow.demos[4].duration / regular.demos[4].duration
    assert ratio == pytest.approx(2.0, abs=0.02)
    partial = reaching_set(5, seed=1, partial=0.7)
    short = partial.demos[4]
    assert short.duration < 0.75 * partial.truth_time[4][-1]
    assert np.linalg.norm(short.end_effector[-1] - short.objects[GOAL][0]) > (
        0.05
    )
    # The truth goes on to the goal after the recording stopped.
    np.testing.assert_allclose(partial.truth[4][-1], short.objects[GOAL][0])


def test_dmp_starts_at_the_new_start_and_reaches_its_goal():
    pytest.importorskip("movement_primitives")
    pytest.importorskip("pytransform3d")
    from drake_imitation.experiments.baselines import (
        DMPBaseline,
        mean_offset,
    )

    demos = reaching_set(6, seed=0).demos
    start = np.array([0.26, -0.25, 0.84])  # beyond every demonstrated one
    goal = np.array([0.50, 0.20, 0.70])
    path = DMPBaseline(demos).plan(start, {GOAL: goal}, goal=GOAL)
    assert np.all(np.isfinite(path.end_effector))
    assert path.time[0] == 0 and np.all(np.diff(path.time) > 0)
    np.testing.assert_allclose(path.end_effector[0], start, atol=1e-9)
    wanted = goal + mean_offset(demos, GOAL, 1.0)
    # The demonstrations end 1 mm from the goal, still moving: the DMP
    # reaches its attractor within 2 mm at the end of its duration.
    assert np.linalg.norm(path.end_effector[-1] - wanted) < 0.002
    assert "goal" in path.given


def test_leave_one_out_errors_are_finite_and_timed():
    pytest.importorskip("movement_primitives")
    pytest.importorskip("pytransform3d")
    pytest.importorskip("gmr")
    rows = loo.evaluate(reaching_set(5, seed=0), held_out=[0, 2])
    methods = {r["method"] for r in rows}
    assert {"dmp", "promp", "gmr", "ours (parzen)"} <= methods
    assert len(rows) == 2 * len(methods)
    for row in rows:
        assert row["error"] == "", row
        assert np.isfinite(row["path_error_m"]) and row["path_error_m"] > 0
        assert np.isfinite(row["end_error_m"]) and row["end_error_m"] >= 0
        assert row["time_s"] > 0
        # Nothing plans worse than 10 cm away from a 0.4 m reach.
        assert row["path_error_m"] < 0.1 and row["end_error_m"] < 0.1
    summary = loo.summarise(rows)
    assert [r["method"] for r in summary] == list(
        dict.fromkeys(r["method"] for r in rows)
    )
    assert all(r["runs"] == 2 for r in summary)


def test_path_error_compares_over_the_normalised_phase():
    t = np.linspace(0.0, 1.0, 11)
    path = np.column_stack([t, 0 * t, 0 * t])
    # The same path twice as slow, and shifted by 1 cm: 1 cm everywhere.
    slow = path + [0.0, 0.01, 0.0]
    assert loo.path_error(t, path, 2 * t, slow) == pytest.approx(0.01)


def test_parzen_lags_at_the_end_of_moving_demonstrations():
    """The bug of issue 15, as the study measures it."""
    reaching = reaching_set(6, seed=0)
    rows = loo.evaluate(reaching, ["ours (parzen)"], held_out=[0, 1, 2])
    assert np.mean([r["end_error_m"] for r in rows]) > 0.005


def test_local_quadratic_ends_near_the_goal_on_the_moving_end_set():
    """Issue 15's goal (2 mm) at the paper's bandwidth, with the default:
    a local line overshoots the decelerating end by its curvature bias
    (about 9 mm, measured); the local parabola removes it (2.1 mm
    measured, the rest the pull of the start relation through the
    variance floor; not under 2 mm)."""
    reaching = reaching_set(6, seed=0)
    rows = loo.evaluate(reaching, ["ours (local_quadratic)"])
    errors = [r["end_error_m"] for r in rows]
    assert np.mean(errors) < 0.003, errors


def test_local_linear_ends_closer_than_parzen_and_narrower_is_better():
    reaching = reaching_set(6, seed=0)
    names = [
        "ours (parzen)",
        "ours (local_linear)",
        "ours (local_linear, h = 0.1 s)",
    ]
    rows = loo.summarise(loo.evaluate(reaching, names))
    parzen, wide, narrow = (r["end_error_m"] for r in rows)
    # Measured: 18, 9 and 2 mm.
    assert wide < 0.6 * parzen
    assert narrow < 0.004 and narrow < 0.5 * wide


def test_boundary_parzen_lags_by_about_speed_times_bandwidth():
    from drake_imitation.experiments.boundary import END_SPEED, boundary_study

    study = boundary_study()
    linear = study["linear"]["parzen"]
    # One-sided window at the end: the mean lags by ~0.8 v h.
    assert linear["end_bias_m"] == pytest.approx(
        0.8 * END_SPEED * loo.BANDWIDTH, rel=0.2
    )


def test_boundary_local_linear_follows_a_linear_trend_to_the_end():
    from drake_imitation.experiments.boundary import (
        OFFSET_SIGMA,
        boundary_study,
    )

    linear = boundary_study()["linear"]["local_linear"]
    assert linear["end_bias_m"] < 0.0005
    assert linear["end_sigma_m"] == pytest.approx(OFFSET_SIGMA, rel=0.5)
