"""The paper's two pick-and-place experiments end to end (Sec. VI).

The shipped scenarios, unchanged (4 demonstrations each):

- pick_and_place.yaml: the human-like arm imitates with joint and task
  constraints; cup and target in a new situation (Fig. 4).
- pick_and_place_robot.yaml: a 6-DoF arm imitates without joint
  constraints; source and target swapped with respect to every
  demonstration (Fig. 5).

Besides the metrics the run reports, the placement, the grasp and the
generalisation are re-measured here from the saved files (reproduction.npz,
demos/*.npz), independently of `placement_metrics`.
"""

import json
from pathlib import Path

import numpy as np
import pytest

from drake_imitation.core.demonstration import Demonstration
from drake_imitation.core.relations import GaussianTrack, TaskModel
from drake_imitation.experiments.experiment import run_reproduction, simulate
from drake_imitation.station.loading import load_scenario

pytestmark = [
    pytest.mark.drake,  # needs pydrake (see conftest.py)
    pytest.mark.slow,  # minutes of simulation: the slow tier
]

SCENARIOS_DIR = Path(__file__).resolve().parent.parent / "scenarios"
HUMAN = SCENARIOS_DIR / "pick_and_place.yaml"
ROBOT = SCENARIOS_DIR / "pick_and_place_robot.yaml"
NUM_DEMOS = 4


class Run:
    def __init__(self, path, out):
        self.path = path
        self.scenario = load_scenario(path)
        assert self.scenario.demonstration.num_demonstrations == NUM_DEMOS
        self.out = out
        self.returned = simulate(self.scenario, out)
        self.metrics = json.loads((out / "metrics.json").read_text())
        self.log = Demonstration.load(out / "reproduction.npz")
        self.demos = [
            Demonstration.load(out / "demos" / f"demo_{i:03d}.npz")
            for i in range(NUM_DEMOS)
        ]
        self.model = TaskModel.load(out / "task_model.npz")


@pytest.fixture(scope="module")
def human(tmp_path_factory):
    return Run(HUMAN, tmp_path_factory.mktemp("human") / "out")


@pytest.fixture(scope="module")
def robot(tmp_path_factory):
    return Run(ROBOT, tmp_path_factory.mktemp("robot") / "out")


@pytest.fixture(params=["human", "robot"])
def run(request):
    return request.getfixturevalue(request.param)


def horizontal(a, b):
    return float(np.linalg.norm(np.asarray(a)[:2] - np.asarray(b)[:2]))


def test_scenarios_are_the_papers(human, robot):
    assert human.scenario.reproduction.joint_constraints is True
    assert robot.scenario.reproduction.joint_constraints is False
    assert human.scenario.imitator.file.endswith("human_arm.sdf")
    assert robot.scenario.imitator.file.endswith("schunk_arm.sdf")


def test_run_succeeds(run):
    m = run.metrics
    assert m == run.returned
    assert m["success"] is True, m
    assert m["num_demonstrations"] == NUM_DEMOS
    assert len(list((run.out / "demos").glob("*.npz"))) == NUM_DEMOS
    assert 0.0 <= m["placement_error_m"] < 0.02
    assert m["tilt_deg"] < 10.0


def test_placement_remeasured_from_the_log(run):
    cup_end = run.log.objects["cup"][-1]
    target = run.scenario.reproduction.placements["target"]
    error = horizontal(cup_end, target)
    assert error < 0.02, f"cup ends {error * 100:.1f} cm from the target"
    assert error == pytest.approx(run.metrics["placement_error_m"], abs=0.005)
    # Placed on the pad, not hovering or fallen off the table.
    height = cup_end[2] - target[2]
    place_height = run.scenario.demonstration.place_height
    assert height == pytest.approx(place_height, abs=0.01)
    # And the log's target is where the scenario put it.
    np.testing.assert_allclose(run.log.objects["target"][-1], target, atol=1e-9)


def test_grasped_once_never_dropped(run):
    m = run.metrics
    assert m["grasps"] == 1
    assert m["drops"] == 0
    assert m["released"] is True
    # Independently: the gripper closes exactly once in the log ...
    closed = run.log.gripper >= 0.5
    edges = np.flatnonzero(np.diff(closed.astype(int)))
    assert len(edges) == 2 and not closed[0] and not closed[-1], (
        f"gripper switches at t = {run.log.time[edges + 1]}"
    )
    # ... the cup stays with the hand while it is closed ...
    grasp = run.scenario.grasp
    distance = np.linalg.norm(
        run.log.objects["cup"] - run.log.end_effector, axis=1
    )
    assert distance[closed].max() < grasp.break_distance
    # ... it is lifted off the table (carried, not pushed) ...
    cup = run.log.objects["cup"]
    assert cup[closed, 2].max() - cup[0, 2] > 0.05
    # ... and left behind when the hand goes home.
    assert distance[-1] > grasp.break_distance


def test_path_is_not_a_replay_of_a_demonstration(run):
    distances = run.metrics["path_distance_to_demos_m"]
    assert len(distances) == NUM_DEMOS
    assert run.metrics["min_path_distance_to_demos_m"] == min(distances)
    assert min(distances) > 0.02


def test_cup_starts_where_no_demonstration_had_it(run):
    start = run.log.objects["cup"][0]
    np.testing.assert_allclose(
        start, run.scenario.reproduction.placements["cup"], atol=1e-6
    )
    for i, demo in enumerate(run.demos):
        assert horizontal(start, demo.objects["cup"][0]) > 0.03, i


def test_target_is_where_no_demonstration_had_it(run):
    target = run.log.objects["target"][0]
    for i, demo in enumerate(run.demos):
        assert horizontal(target, demo.objects["target"][0]) > 0.03, i


def test_robot_source_and_target_are_swapped(robot):
    put_down = np.mean([d.objects["cup"][-1] for d in robot.demos], axis=0)
    picked_up = np.mean([d.objects["cup"][0] for d in robot.demos], axis=0)
    assert horizontal(put_down, picked_up) > 0.2  # the task moves the cup
    # The cup starts where the person put it down ...
    assert horizontal(robot.log.objects["cup"][0], put_down) < 0.03
    # ... and goes where the person picked it up.
    target = robot.scenario.reproduction.placements["target"]
    assert horizontal(target, picked_up) < 0.05


def test_imitator_has_its_own_number_of_joints(human, robot):
    assert human.log.joints.shape[1] == 7
    assert robot.log.joints.shape[1] == 6
    # The model was learned from the human demonstrator (7 joints) in both.
    assert robot.model.joints is not None and robot.model.joints.dim == 7
    assert all(d.num_joints == 7 for d in robot.demos)


def shifted_joints(model, offset):
    """`model` with every learned joint mean moved by `offset` rad."""
    joints = model.joints
    return TaskModel(
        duration=model.duration,
        relations=dict(model.relations),
        joints=GaussianTrack(
            joints.times, joints.means + offset, joints.variances
        ),
        gripper=model.gripper,
        bandwidth=model.bandwidth,
        num_demonstrations=model.num_demonstrations,
        orientations=dict(model.orientations),
    )


def rerun_with_shifted_joints(run):
    result = run_reproduction(
        load_scenario(run.path), shifted_joints(run.model, 0.3)
    )
    return result["log"]


def test_robot_reproduction_ignores_the_joint_relation(robot):
    """joint_constraints: false -> the learned joints have no effect."""
    log = rerun_with_shifted_joints(robot)
    np.testing.assert_array_equal(log.time, robot.log.time)
    np.testing.assert_allclose(log.joints, robot.log.joints, atol=1e-9)
    np.testing.assert_allclose(
        log.end_effector, robot.log.end_effector, atol=1e-9
    )


def test_human_reproduction_uses_the_joint_relation(human):
    """The counterpart: with joint constraints on, the same change does
    move the arm (so the robot test above can fail)."""
    log = rerun_with_shifted_joints(human)
    assert np.abs(log.joints - human.log.joints).max() > 0.05
