"""What `experiments` shares between scenarios (`shared_work`) and how it
sends scenarios to its worker processes: only work that the scenarios'
definitions make the same is shared, and a scenario arrives in a worker
as it was loaded."""

import copy
from pathlib import Path

import numpy as np
import pytest

pytestmark = pytest.mark.drake  # needs pydrake (see conftest.py)

SCENARIOS = Path(__file__).resolve().parent.parent / "scenarios"


@pytest.fixture
def load(shipped_scenario):
    """A copy of a shipped scenario by name, loaded once per session."""
    return lambda name: shipped_scenario(SCENARIOS / f"{name}.yaml")


def test_scenarios_that_demonstrate_alike_share_their_demonstrations(load):
    from drake_imitation.experiments.shared_work import demonstration_key

    key = {
        name: demonstration_key(load(name))
        for name in (
            "pick_and_place",
            "pick_and_place_obstacle",
            "pick_and_place_robot",
            "whiteboard",
            "whiteboard_obstacle",
            "whiteboard_resized",
            "pick_and_place_markers",
        )
    }
    # Only the reproduction differs (obstacles, speed caps, the plant's
    # step, the success criteria).
    assert key["pick_and_place"] == key["pick_and_place_obstacle"]
    assert key["whiteboard"] == key["whiteboard_obstacle"]
    # Other demonstrators, other boards demonstrated, a camera.
    assert key["pick_and_place"] != key["pick_and_place_robot"]
    assert key["whiteboard"] != key["whiteboard_resized"]
    assert key["pick_and_place_markers"] is None
    scenario = load("pick_and_place")
    other_seed = copy.deepcopy(scenario)
    other_seed.demonstration.seed += 1
    assert demonstration_key(other_seed) != key["pick_and_place"]
    # A simulated person's demonstrations depend on the plant's step.
    dynamic = copy.deepcopy(scenario)
    dynamic.demonstration.person = "dynamic"
    finer = copy.deepcopy(dynamic)
    finer.time_step = scenario.time_step / 2
    assert demonstration_key(dynamic) != demonstration_key(finer)


def test_the_kinematic_person_does_not_step_the_plant(load):
    """The premise of leaving the time step out of the key: one
    demonstration recorded at two steps is the same, array for array."""
    from drake_imitation.experiments.recording import record_demonstrations

    scenario = load("pick_and_place")
    scenario.demonstration.num_demonstrations = 1
    other = copy.deepcopy(scenario)
    other.time_step = 0.001 if scenario.time_step != 0.001 else 0.005
    (a, _), (b, _) = (record_demonstrations(s)[0] for s in (scenario, other))
    for field in ("time", "end_effector", "joints", "gripper", "orientation"):
        np.testing.assert_array_equal(getattr(a, field), getattr(b, field))
    for name in a.objects:
        np.testing.assert_array_equal(a.objects[name], b.objects[name])


def test_a_scenario_reaches_a_worker_as_it_was_loaded(load):
    from pydrake.common.yaml import yaml_dump_typed

    from drake_imitation.experiments.report import (
        PAPER_SCENARIOS,
        _portable,
        _restored,
    )

    for name in [n for n, _, _ in PAPER_SCENARIOS] + ["convergence"]:
        scenario = load(name)
        restored = _restored(*_portable(scenario))
        assert restored.source_path == scenario.source_path
        assert yaml_dump_typed(restored) == yaml_dump_typed(scenario), name
        assert [o.name for o in restored.objects] == [
            o.name for o in scenario.objects
        ]


def test_shared_work_hands_back_only_what_it_was_given(load):
    from drake_imitation.experiments.shared_work import SharedWork

    shared = SharedWork()
    scenario = load("pick_and_place")
    obstacle = load("pick_and_place_obstacle")
    assert shared.demonstrations(obstacle) is None
    shared.keep_demonstrations(scenario, ["demo"], b"<html>")
    assert shared.demonstrations(obstacle) == (["demo"], b"<html>")
    assert shared.demonstrations(load("pick_and_place_robot")) is None
    free = copy.deepcopy(obstacle)
    free.reproduction.obstacles = []
    assert shared.reproduction(free) is None
    shared.keep_reproduction(scenario, "log")
    # The obstacle scenario's obstacle-free twin is pick_and_place.
    assert shared.reproduction(free) == "log"
    assert shared.reproduction(obstacle) is None
    assert len(shared.reused) == 2
    assert shared.reused == [
        "pick_and_place_obstacle: demonstrations of pick_and_place",
        "pick_and_place_obstacle: reproduction of pick_and_place",
    ]
