"""Every shipped scenario, run in full, against the committed baseline.

tests/data/scenario_metrics.json holds each scenario's success, placement
error, coverage and clearance (and a global run's incremental twins). A
change that moves them on purpose regenerates the file with
`python tools/scenario_metrics.py --write` in the same commit and says
which moved and why; any other move fails here. Marked slow: the nine
full runs take about 5 minutes.
"""

import json

import pytest
from scenario_baseline import (
    BASELINE_PATH,
    SCENARIO_FILES,
    compare,
    load_baseline,
    run_scenario,
)

pytestmark = pytest.mark.drake  # needs pydrake (see conftest.py)


def test_every_shipped_scenario_has_a_baseline():
    assert sorted(load_baseline()) == sorted(p.stem for p in SCENARIO_FILES)


def test_a_moved_metric_is_named():
    expected = {"success": True, "placement_error_m": 0.004, "coverage": 0.9}
    assert compare("s", dict(expected), expected) == []
    within = {"success": True, "placement_error_m": 0.0049, "coverage": 0.909}
    assert compare("s", within, expected) == []
    moved = {"success": False, "placement_error_m": 0.0051, "coverage": None}
    assert compare("s", moved, expected) == [
        "s.coverage: 0.9 in the baseline, now None",
        "s.placement_error_m: 0.004 in the baseline, now 0.0051",
        "s.success: True in the baseline, now False",
    ]
    assert compare("s", expected, None) == [f"s: not in {BASELINE_PATH.name}"]


# The most a carried cup may tilt (while held and after placement), and the
# sponge's angle to the board while in contact where the orientation is
# reproduced, degrees (issue 14).
UPRIGHT_DEG = 10.0
# Where that is not met yet, the tilt while held it is known to reach
# (degrees), so that it cannot grow unseen.
HELD_TILT_NOT_MET = {
    # The ball's constraints push the human arm's links while it carries,
    # against the wrist's orientation rows: 15.3-15.6 degrees measured.
    "pick_and_place_obstacle": 17.0,
}


@pytest.mark.slow
@pytest.mark.parametrize("path", SCENARIO_FILES, ids=lambda p: p.stem)
def test_scenario_matches_the_baseline(path, tmp_path):
    from drake_imitation.station.loading import load_scenario

    got = run_scenario(path, tmp_path / "out")
    assert compare(path.stem, got, load_baseline().get(path.stem)) == []
    metrics = json.loads((tmp_path / "out" / "metrics.json").read_text())
    scenario = load_scenario(path)
    if scenario.task == "pick_and_place":
        assert metrics["tilt_deg"] <= UPRIGHT_DEG
        held = HELD_TILT_NOT_MET.get(path.stem, UPRIGHT_DEG)
        assert metrics["held_tilt_deg"] <= held
    elif scenario.reproduction.orientation_constraints:
        assert metrics["sponge_angle_deg"] <= UPRIGHT_DEG
