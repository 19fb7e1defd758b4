"""Pick-and-place learned from marker capture only, end to end.

scenarios/pick_and_place_markers.yaml: the 4 demonstrations are filmed
(640x480, 30 Hz, about 1.5 m), the tracker's estimates are what is learned
from, and the reproduction must place the cup within 2 cm of the target,
as the ground-truth scenario does. Then the same with 30 % of the frames
dropped and pixel noise of sigma 2. The capture must meet the issue's
accuracy targets (marker positions under 1 cm, joint angles under
0.05 rad) in both.

Measured (4 demonstrations): clean markers 1.8 mm, joints 0.0052 rad, cup
4.4 mm from the target; imperfect camera 1.8 mm, 0.0056 rad, cup 4.2 mm.
Demonstration seeds 2, 4, 5 (clean) and 3 (imperfect, camera seed 7)
succeed as well (1.9-5.7 mm; not run here, each costs a minute or two).

Cost: rendering and tracking, about 11-25 s per demonstration on one
core (measured, the machine shared), so 1-2 min per run.
"""

import copy
import json
import math
from pathlib import Path

import numpy as np
import pytest

from drake_imitation.core.demonstration import Demonstration
from drake_imitation.experiments.experiment import simulate
from drake_imitation.station.loading import load_scenario

pytestmark = [
    pytest.mark.drake,  # needs pydrake (see conftest.py)
    pytest.mark.slow,  # minutes of simulation: the slow tier
]

SCENARIO = (
    Path(__file__).resolve().parent.parent
    / "scenarios"
    / "pick_and_place_markers.yaml"
)
NUM_DEMOS = 4


def _run(scenario, out):
    returned = simulate(scenario, out)
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics == returned
    return metrics


@pytest.fixture(scope="module")
def clean(tmp_path_factory):
    scenario = load_scenario(SCENARIO)
    assert scenario.demonstration.capture == "markers"
    assert scenario.demonstration.num_demonstrations == NUM_DEMOS
    out = tmp_path_factory.mktemp("markers") / "out"
    return _run(scenario, out), out


@pytest.fixture(scope="module")
def imperfect(tmp_path_factory):
    scenario = copy.deepcopy(load_scenario(SCENARIO))
    scenario.capture.camera.drop_probability = 0.3
    scenario.capture.camera.noise_sigma = 2.0
    out = tmp_path_factory.mktemp("markers_noisy") / "out"
    return _run(scenario, out), out


def _check_capture_metrics(m):
    for key in ("marker_position_rmse_m", "joint_angle_rmse_rad"):
        assert math.isfinite(m[key]), (key, m[key])
    assert m["marker_position_rmse_m"] < 0.01, m
    assert m["joint_angle_rmse_rad"] < 0.05, m
    assert m["end_effector_rmse_m"] < 0.01, m
    assert m["object_position_rmse_m"] < 0.01, m
    lost = m["compound_lost_fraction"]
    assert set(lost) == {"upper_arm", "forearm", "hand", "cup", "target"}
    assert all(0.0 <= v <= 1.0 for v in lost.values())


def test_capture_is_measured_and_written(clean):
    m, out = clean
    _check_capture_metrics(m)
    assert m["capture_frames_dropped_fraction"] == 0.0
    assert m["capture_over_duration"] > 0
    assert (out / "capture.png").stat().st_size > 0
    demos = sorted((out / "demos").glob("*.npz"))
    truth = sorted((out / "demos_truth").glob("*.npz"))
    assert len(demos) == len(truth) == NUM_DEMOS
    # What was learned from is the estimate, not the truth.
    d, t = Demonstration.load(demos[0]), Demonstration.load(truth[0])
    n = min(len(d.time), len(t.time))
    assert (abs(d.end_effector[:n] - t.end_effector[:n]) > 0).any()


def test_pick_and_place_from_markers_succeeds(clean):
    m, _ = clean
    assert m["success"] is True, m
    assert m["grasps"] == 1 and m["drops"] == 0, m
    assert m["placement_error_m"] < 0.02, m


def test_imperfect_camera_capture_is_measured(imperfect):
    m, _ = imperfect
    _check_capture_metrics(m)
    assert 0.2 < m["capture_frames_dropped_fraction"] < 0.4, m


def test_imperfect_camera_pick_and_place_still_succeeds(imperfect):
    m, _ = imperfect
    assert m["success"] is True, m
    assert m["placement_error_m"] < 0.02, m


def test_replay_shows_captured_beside_true_hand_paths():
    from pydrake.geometry import Meshcat

    from drake_imitation.experiments.experiment import draw_capture

    t = np.linspace(0.0, 1.0, 6)
    path = np.column_stack([t, 0 * t, 1 + 0 * t])
    seen = Demonstration(t, path + 0.01, {"cup": path})
    truth = Demonstration(t, path, {"cup": path})
    meshcat = Meshcat()
    draw_capture(meshcat, [seen, seen], [truth, truth])
    for i in range(2):
        for name in ("estimated", "true"):
            assert meshcat.HasPath(f"capture/demo_{i}/{name}_hand")
