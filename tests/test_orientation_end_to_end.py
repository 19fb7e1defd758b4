"""The orientation relations are what keep the cup upright (issue 14): the
same learned task on the UR5, reproduced with and without them, the cup
held by the rigid grasp. Marked slow: two full runs, about 2 minutes."""

import copy
from pathlib import Path

import pytest

pytestmark = [pytest.mark.drake, pytest.mark.slow]

ROOT = Path(__file__).resolve().parent.parent


def test_the_orientation_relations_keep_the_cup_upright(tmp_path):
    from drake_imitation.experiments.experiment import simulate
    from drake_imitation.station.loading import load_scenario

    scenario = load_scenario(ROOT / "scenarios" / "pick_and_place_ur5.yaml")
    kept = simulate(scenario, tmp_path / "with")
    assert kept["success"]
    assert kept["held_tilt_deg"] <= 10.0 and kept["tilt_deg"] <= 10.0
    assert kept["orientation_error_deg"] <= 10.0

    positions_only = copy.deepcopy(scenario)
    positions_only.reproduction.orientation_constraints = False
    lost = simulate(positions_only, tmp_path / "without")
    # The same model (the demonstrations kept the cup upright), but the
    # wrist is left to the positions: the cup turns with it.
    assert lost["held_tilt_deg"] > kept["held_tilt_deg"] + 20.0
    assert lost["orientation_error_deg"] > kept["orientation_error_deg"]
