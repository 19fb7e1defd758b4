"""Why a failed run failed (`experiments.failure`): the reasons a
metrics.json gives, on runs made to fail each way, and the log analyses
against known answers."""

import json
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from cli_contract import edit

from drake_imitation.core.demonstration import Demonstration
from drake_imitation.core.relations import GaussianTrack, TaskModel
from drake_imitation.experiments.experiment import simulate
from drake_imitation.experiments.failure import (
    joints_at_limits,
    stalled_joints,
    worst_relation,
)
from drake_imitation.station.loading import load_scenario

pytestmark = pytest.mark.drake  # needs pydrake (see conftest.py)

SCENARIOS = Path(__file__).resolve().parent.parent / "scenarios"
SHORT = (
    ("num_demonstrations: 4", "num_demonstrations: 1"),
    ("duration: [5.5, 7.5]", "duration: [4.0, 4.0]"),
)


def log_of(time, hand, cup, joints):
    return Demonstration(
        time, hand, {"cup": cup}, joints=joints, gripper=np.zeros(len(time))
    )


def test_a_joint_held_at_a_limit_is_found_with_its_duration():
    t = np.linspace(0.0, 2.0, 101)
    joints = np.zeros((101, 2))
    joints[50:, 1] = 1.5  # at the upper limit for the last second
    log = log_of(t, np.zeros((101, 3)), np.zeros((101, 3)), joints)
    kinematics = SimpleNamespace(
        position_lower_limits=np.array([-2.0, -1.5]),
        position_upper_limits=np.array([2.0, 1.5]),
    )
    (found,) = joints_at_limits(log, kinematics, ["a", "b"])
    assert found[:2] == ("b", "upper")
    assert found[2] == pytest.approx(1.0, abs=0.03)


def test_a_joint_asked_to_move_that_does_not_is_stalled():
    t = np.arange(0.0, 2.0, 0.005)
    measured = np.zeros((len(t), 2))
    commanded = measured.copy()
    commanded[:, 0] = 0.002  # every update asks joint a for 2 mrad more
    measured[:, 1] = np.linspace(0.0, 0.8, len(t))  # joint b moves,
    commanded[:, 1] = measured[:, 1] + 0.002  # as asked
    (found,) = stalled_joints((t, measured, commanded), ["a", "b"])
    name, start, seconds, wanted = found
    assert name == "a" and start == 0.0
    assert seconds == pytest.approx(0.3) and wanted == pytest.approx(0.12)


def test_the_worst_relation_is_its_mahalanobis_distance():
    t = np.linspace(0.0, 1.0, 11)
    track = GaussianTrack([0.0, 1.0], np.zeros((2, 3)), np.full((2, 3), 1e-4))
    model = TaskModel(duration=1.0, relations={"cup": track})
    hand = np.zeros((11, 3))
    hand[7] = [-0.05, 0.0, 0.0]  # cup - hand = 5 cm at t = 0.7 s: 5 sigma
    log = log_of(t, hand, np.zeros((11, 3)), np.zeros((11, 1)))
    name, when, distance = worst_relation(log, model)
    assert name == "cup" and when == pytest.approx(0.7)
    assert distance == pytest.approx(5.0)


def test_a_grasp_that_cannot_happen_is_named(tmp_path):
    text = edit((SCENARIOS / "pick_and_place.yaml").read_text(), *SHORT)
    text += "grasp:\n  reach: 0.0001\n  break_distance: 0.06\n"
    path = tmp_path / "no_grasp.yaml"
    path.write_text(text)
    metrics = simulate(load_scenario(path), tmp_path / "out")
    assert metrics["success"] is False
    reason = metrics["failure_reason"]
    assert reason.startswith("grasp missed: the end effector came no nearer")
    assert "(a grasp needs 0.0 cm)" in reason
    on_disk = json.loads((tmp_path / "out" / "metrics.json").read_text())
    assert on_disk["failure_reason"] == reason
