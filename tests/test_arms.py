"""Arms as robot descriptions ship them (issue 13): real URDFs from
example-robot-data under models/, actuators added where a model has none,
an SRDF's pairs as collision filters, and an arm touching itself refused.

The three shipped arm scenarios (scenarios/pick_and_place_ur5.yaml,
_xarm7, _so101) run in full in the slow tier, against the metrics
baseline (tests/test_scenario_metrics.py): each succeeds there.
"""

import re
import tempfile
from pathlib import Path

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from drake_imitation.errors import ScenarioError
from drake_imitation.station.loading import load_scenario
from drake_imitation.station.station import build_station

pytestmark = pytest.mark.drake  # needs pydrake (see conftest.py)

ROOT = Path(__file__).resolve().parent.parent
SCENARIOS = ROOT / "scenarios"
ARMS = ["ur5", "xarm7", "so101"]


def arm_scenario(name):
    return load_scenario(SCENARIOS / f"pick_and_place_{name}.yaml")


def imitator_station(scenario):
    return build_station(
        scenario,
        scenario.imitator,
        scenario.reproduction.placements,
        field="imitator",
        record_rate=5.0,
    )


def held_positions(station, target, seconds=1.0):
    """The arm's positions after `seconds` of a fixed command to hold
    `target` (zero velocity, gripper open)."""
    diagram = station.diagram
    context = diagram.CreateDefaultContext()
    diagram.GetInputPort("imitator.desired_state").FixValue(
        context, np.concatenate([target, np.zeros_like(target)])
    )
    diagram.GetInputPort("gripper_command").FixValue(context, [0.0])
    station.advance(Simulator(diagram, context), seconds)
    return diagram.GetOutputPort("imitator.positions").Eval(context)


@pytest.mark.parametrize("name", ARMS)
def test_the_station_holds_each_real_arm_at_its_command(name):
    """The station's <arm>.desired_state is in the arm's position order
    whatever order the URDF lists its actuators in (the SO-101's are
    reversed): a fixed command holds each joint where it was sent."""
    scenario = arm_scenario(name)
    station = imitator_station(scenario)
    q0 = np.array(scenario.imitator.initial_positions)
    kinematics = station.kinematics
    target = np.clip(  # a different move for each joint, inside its limits
        q0 + np.linspace(0.05, 0.15, len(q0)),
        kinematics.position_lower_limits + 0.05,
        kinematics.position_upper_limits - 0.05,
    )
    np.testing.assert_allclose(
        held_positions(station, target), target, atol=2e-3
    )


def stripped_ur5(folder):
    """A copy of the UR5's URDF without its <transmission>s (as many
    robot descriptions come), its meshes referred to where they are."""
    text = (ROOT / "models" / "ur5" / "ur5_robot.urdf").read_text()
    text, count = re.subn(
        r"<transmission.*?</transmission>", "", text, flags=re.S
    )
    assert count == 6
    meshes = ROOT / "models" / "ur5" / "meshes"
    text = text.replace('filename="meshes/', f'filename="{meshes}/')
    path = Path(folder) / "ur5_no_transmissions.urdf"
    path.write_text(text)
    return path


def test_a_urdf_without_transmissions_gets_actuators(tmp_path):
    text = (SCENARIOS / "pick_and_place_ur5.yaml").read_text()
    text = text.replace(
        "file: package://drake_imitation/ur5/ur5_robot.urdf",
        f"file: {stripped_ur5(tmp_path)}\n  effort_limit: 150.0",
    )
    path = tmp_path / "scenario.yaml"
    path.write_text(text)
    scenario = load_scenario(path)
    station = imitator_station(scenario)
    plant, arm = station.plant, station.arm
    actuators = [
        plant.get_joint_actuator(i) for i in plant.GetJointActuatorIndices(arm)
    ]
    assert [a.joint().name() for a in actuators] == [
        "shoulder_pan_joint",
        "shoulder_lift_joint",
        "elbow_joint",
        "wrist_1_joint",
        "wrist_2_joint",
        "wrist_3_joint",
    ]
    # Each from the URDF's <limit effort> (the scenario's 150 N m is for
    # joints whose model gives none).
    assert [a.effort_limit() for a in actuators] == [150.0] * 3 + [28.0] * 3
    assert plant.num_actuated_dofs(arm) == plant.num_positions(arm) == 6


def test_urdf_effort_limits_leave_out_a_joint_whose_effort_is_zero():
    from drake_imitation.station.models import urdf_effort_limits

    with tempfile.TemporaryDirectory() as folder:
        path = stripped_ur5(folder)
        assert urdf_effort_limits(path)["wrist_1_joint"] == 28.0
        path.write_text(path.read_text().replace('effort="28.0"', 'effort="0"'))
        limits = urdf_effort_limits(path)
    assert "wrist_1_joint" not in limits
    assert limits["elbow_joint"] == 150.0


OVERLAPPING_ARM = """<?xml version="1.0"?>
<robot name="overlapping">
  <link name="base">
    <inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01"
      ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><origin xyz="0 0 0.05"/>
      <geometry><box size="0.1 0.1 0.1"/></geometry></collision>
  </link>
  <link name="link1">
    <inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01"
      ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><origin xyz="0 0 0.2"/>
      <geometry><cylinder radius="0.02" length="0.2"/></geometry></collision>
  </link>
  <link name="link2">
    <inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01"
      ixy="0" ixz="0" iyz="0"/></inertial>
    <!-- a housing reaching back into the base at every pose -->
    <collision><origin xyz="0.03 0 -0.33"/>
      <geometry><sphere radius="0.04"/></geometry></collision>
  </link>
  <link name="tool"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="link1"/>
    <origin xyz="0 0 0.1"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="10" velocity="2"/></joint>
  <joint name="j2" type="revolute"><parent link="link1"/><child link="link2"/>
    <origin xyz="0 0 0.3"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="10" velocity="2"/></joint>
  <joint name="tool_joint" type="fixed"><parent link="link2"/>
    <child link="tool"/><origin xyz="0.1 0 0"/></joint>
</robot>
"""
SRDF = """<?xml version="1.0"?>
<robot name="overlapping">
  <disable_collisions link1="base" link2="link2" reason="Never"/>
</robot>
"""


def overlapping_scenario(tmp_path, srdf):
    (tmp_path / "arm.urdf").write_text(OVERLAPPING_ARM)
    (tmp_path / "arm.srdf").write_text(SRDF)
    text = (SCENARIOS / "pick_and_place_robot.yaml").read_text()
    start = text.index("imitator:\n")
    end = text.index("  initial_positions:", start)
    end = text.index("\n", end)
    old = text[start:end]
    new = """imitator:
  file: arm.urdf
  base_frame: base
  end_effector_frame: tool
  base_position: [-0.05, 0.0, 0.72]
  initial_positions: [0.0, 0.5]"""
    if srdf:
        new += "\n  srdf: arm.srdf"
    path = tmp_path / "scenario.yaml"
    path.write_text(text.replace(old, new))
    return path


def test_an_arm_touching_itself_is_refused_without_its_srdf(tmp_path):
    with pytest.raises(ScenarioError) as info:
        load_scenario(overlapping_scenario(tmp_path, srdf=False))
    message = str(info.value)
    assert "imitator.initial_positions" in message
    assert "'base'" in message and "'link2'" in message
    assert "in contact" in message and "imitator.srdf" in message


def test_with_its_srdf_the_same_arm_loads_and_holds_its_pose(tmp_path):
    scenario = load_scenario(overlapping_scenario(tmp_path, srdf=True))
    assert Path(scenario.imitator.srdf) == tmp_path / "arm.srdf"
    station = imitator_station(scenario)
    target = np.array([0.3, 0.8])
    # Without the filter the housing's contact with the base (kilonewtons)
    # would hold the joints; with it they go where they are sent.
    np.testing.assert_allclose(
        held_positions(station, target), target, atol=1e-2
    )


def test_an_srdf_naming_an_unknown_link_is_refused(tmp_path):
    path = overlapping_scenario(tmp_path, srdf=True)
    (tmp_path / "arm.srdf").write_text(
        SRDF.replace('link2="link2"', 'link2="x"')
    )
    with pytest.raises(ScenarioError, match="imitator.srdf.*no link 'x'"):
        load_scenario(path)


def mjcf_scenario(tmp_path):
    """pick_and_place_robot.yaml with the MJCF arm of tests/data as the
    imitator (two of its four joints without an actuator)."""
    text = (SCENARIOS / "pick_and_place_robot.yaml").read_text()
    new = f"""imitator:
  file: {ROOT / "tests" / "data" / "mjcf_arm.xml"}
  base_frame: base
  end_effector_frame: link4
  base_position: [0.0, 0.0, 0.72]
  effort_limit: 60.0
  initial_positions: [0.0, -0.6, 1.2, 0.4]"""
    path = tmp_path / "scenario.yaml"
    path.write_text(text.replace(imitator_block(text), new))
    return path


def test_an_mjcf_arm_loads_gets_its_missing_actuators_and_holds_a_pose(
    tmp_path,
):
    scenario = load_scenario(mjcf_scenario(tmp_path))
    station = imitator_station(scenario)
    plant, arm = station.plant, station.arm
    efforts = {
        plant.get_joint_actuator(i).joint().name(): plant.get_joint_actuator(
            i
        ).effort_limit()
        for i in plant.GetJointActuatorIndices(arm)
    }
    # The MJCF's <motor>s keep their ctrlrange; the other two get the
    # scenario's effort_limit.
    assert efforts == {
        "yaw": 50.0,
        "shoulder": 80.0,
        "elbow": 60.0,
        "wrist": 60.0,
    }
    target = np.array([0.3, -0.4, 1.0, 0.6])
    np.testing.assert_allclose(
        held_positions(station, target), target, atol=2e-3
    )


def so101_config(**changes):
    config = arm_scenario("so101").imitator
    for key, value in changes.items():
        setattr(config, key, value)
    return config


def test_a_fixed_joint_is_welded_at_its_position_and_leaves_the_arm():
    from drake_imitation.station.models import make_arm_kinematics

    # The SO-101 with its jaw free (6 positions) against the shipped one,
    # whose jaw is fixed: the same hand wherever the jaw is fixed.
    free = make_arm_kinematics(so101_config(fixed_joints={}), "imitator")
    assert free.num_positions == 6
    q = np.array([0.1, -0.3, 0.4, 1.2, 0.5])
    for jaw in (0.0, 0.7):
        fixed = make_arm_kinematics(
            so101_config(fixed_joints={"gripper": jaw}), "imitator"
        )
        assert fixed.num_positions == 5
        np.testing.assert_allclose(
            fixed.position(q), free.position(np.append(q, jaw)), atol=1e-12
        )
        np.testing.assert_allclose(
            fixed.rotation(q), free.rotation(np.append(q, jaw)), atol=1e-12
        )


@pytest.mark.parametrize(
    "fixed, needle",
    [
        ({"jaw": 0.0}, "fixed_joints.jaw: the arm has no joint 'jaw'"),
        ({"gripper": 3.0}, "fixed_joints.gripper: 3.0 is outside"),
        ({"gripper_frame_joint": 0.0}, "a weld joint cannot be fixed"),
    ],
)
def test_a_bad_fixed_joint_is_refused_naming_it(fixed, needle):
    from drake_imitation.station.models import make_arm_kinematics

    with pytest.raises(ScenarioError, match=re.escape(needle)):
        make_arm_kinematics(so101_config(fixed_joints=fixed), "imitator")


def test_an_srdfs_passive_joint_is_fixed(tmp_path):
    from drake_imitation.station.models import (
        fixed_joint_positions,
        make_arm_kinematics,
    )

    shipped = Path(arm_scenario("so101").imitator.srdf).read_text()
    srdf = tmp_path / "so101.srdf"
    srdf.write_text(
        shipped.replace(
            "</robot>", '  <passive_joint name="gripper"/>\n</robot>'
        )
    )
    config = so101_config(fixed_joints={}, srdf=str(srdf))
    assert fixed_joint_positions(config, "imitator") == {"gripper": 0.0}
    assert make_arm_kinematics(config, "imitator").num_positions == 5
    # The scenario's position wins over the SRDF's default 0.
    config.fixed_joints = {"gripper": 0.5}
    assert fixed_joint_positions(config, "imitator") == {"gripper": 0.5}


# -------------------------------------------------- every task, every arm

# Each arm as the imitator block of a scenario (its file, frames, SRDF,
# a pose in front of the table), from the shipped arm scenarios.
ARM_SOURCES = {
    "human_arm": "pick_and_place.yaml",
    "schunk_arm": "pick_and_place_robot.yaml",
    "ur5": "pick_and_place_ur5.yaml",
    "xarm7": "pick_and_place_xarm7.yaml",
    "so101": "pick_and_place_so101.yaml",
}
TASKS = {
    "pick_and_place": "pick_and_place_robot.yaml",
    "whiteboard": "whiteboard.yaml",
}


def imitator_block(text):
    start = text.index("imitator:\n")
    end = text.index("\n\n", start)
    return text[start:end]


def arm_task_scenario(arm, task, folder):
    """The shipped scenario of `task` with `arm`'s imitator block (and the
    joint constraints off, the bodies differing, unless the arm is the
    person's), written into `folder` and loaded."""
    text = (SCENARIOS / TASKS[task]).read_text()
    arm_text = (SCENARIOS / ARM_SOURCES[arm]).read_text()
    text = text.replace(imitator_block(text), imitator_block(arm_text))
    if arm != "human_arm":
        text = text.replace(
            "joint_constraints: true", "joint_constraints: false"
        )
    path = folder / f"{task}_{arm}.yaml"
    path.write_text(text)
    return load_scenario(path)


ARM_TASKS = [
    (arm, task) for arm in sorted(ARM_SOURCES) for task in sorted(TASKS)
]


@pytest.mark.slow
@pytest.mark.parametrize("arm, task", ARM_TASKS)
def test_every_task_on_every_arm_runs_or_says_why_not(arm, task, tmp_path):
    """A short run (one 4 s demonstration) of each task on each arm: it
    completes with finite metrics and, if it failed, a reason; or the arm
    cannot reach the task, which check_reach says before anything runs.
    (Success is the business of the full scenarios' baseline.)"""
    from drake_imitation.experiments.experiment import simulate
    from drake_imitation.station.reach import check_reach

    scenario = arm_task_scenario(arm, task, tmp_path)
    scenario.demonstration.num_demonstrations = 1
    scenario.demonstration.duration = [4.0, 4.0]
    if task == "whiteboard":
        scenario.demonstration.duration = [8.0, 8.0]
    try:
        check_reach(scenario)
    except ScenarioError as e:
        assert "cannot reach" in str(e) and "cm" in str(e)
        return
    metrics = simulate(scenario, tmp_path / "out")
    measured = metrics.get("coverage", metrics.get("placement_error_m"))
    assert measured is not None and np.isfinite(measured)
    if not metrics["success"]:
        assert metrics["failure_reason"]


def test_a_joint_too_weak_to_move_is_reported_stalled(tmp_path):
    """Actuators too weak for the arm: the run fails and says which joints
    stalled (asked to move, they did not) and why it failed."""
    from drake_imitation.experiments.experiment import simulate

    text = (SCENARIOS / "pick_and_place_ur5.yaml").read_text()
    text = text.replace(
        "file: package://drake_imitation/ur5/ur5_robot.urdf",
        f"file: {stripped_ur5(tmp_path)}\n  effort_limit: 0.05",
    )
    path = tmp_path / "weak.yaml"
    path.write_text(text)
    scenario = load_scenario(path)
    scenario.demonstration.num_demonstrations = 1
    scenario.demonstration.duration = [4.0, 4.0]
    metrics = simulate(scenario, tmp_path / "out")
    assert metrics["success"] is False
    assert metrics["failure_reason"].startswith("grasp missed")
    stalled = [d for d in metrics["failure_details"] if "stalled" in d]
    assert stalled, metrics["failure_details"]
    assert any("shoulder" in d or "elbow" in d for d in stalled)


def test_a_point_inside_the_table_is_not_reached_free_of_collision():
    from drake_imitation.station.reach import reach

    scenario = arm_scenario("ur5")
    inside = [("inside the table top", [0.5, 0.0, 0.70])]
    (free,) = reach(scenario.imitator, inside)  # no table: it gets there
    assert free.reached
    (blocked,) = reach(
        scenario.imitator, inside, directives=scenario.directives
    )
    assert not blocked.reached and blocked.gap_m > 0.01


def test_the_contact_monitor_logs_an_arm_touching_itself(tmp_path):
    """The overlapping arm, no SRDF filter: the monitor finds the base and
    link2 in contact, and nothing in a fresh context."""
    from pydrake.multibody.parsing import Parser
    from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
    from pydrake.systems.framework import DiagramBuilder

    from drake_imitation.systems.contact_monitor import ContactMonitor

    (tmp_path / "arm.urdf").write_text(OVERLAPPING_ARM)
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.001)
    (arm,) = Parser(plant).AddModels(str(tmp_path / "arm.urdf"))
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("base", arm))
    plant.Finalize()
    monitor = builder.AddSystem(ContactMonitor(plant, arm, rate=10.0))
    builder.Connect(
        scene_graph.get_query_output_port(),
        monitor.GetInputPort("geometry_query"),
    )
    diagram = builder.Build()
    simulator = Simulator(diagram)
    simulator.AdvanceTo(0.2)
    (pair, depth, when) = monitor.worst(simulator.get_context())
    assert pair == ("base", "link2") and 0.0 < depth < 0.1 and when == 0.0
    assert monitor.contacts(diagram.CreateDefaultContext()) == {}


def test_a_hand_in_the_table_is_the_reason(tmp_path):
    from drake_imitation.experiments.experiment import simulate
    from drake_imitation.station.reach import reach

    scenario = arm_scenario("ur5")
    scenario.demonstration.num_demonstrations = 1
    scenario.demonstration.duration = [4.0, 4.0]
    # The hand starts inside the table top (solved without the table).
    (inside,) = reach(scenario.imitator, [("in the table", [0.4, 0.1, 0.70])])
    scenario.imitator.initial_positions = [float(x) for x in inside.q]
    metrics = simulate(scenario, tmp_path / "out")
    assert metrics["success"] is False
    reason = metrics["failure_reason"]
    assert reason.startswith("collision: ") and "table" in reason, reason


# Where the SO-101 came to rest after wiping the board, its shoulder lift
# and elbow moved off their limits (-1.745 and 1.658 rad).
SO101_AT_REST = [
    0.6577664821513548,
    -1.7,
    0.7508848199266406,
    1.6,
    0.634254313345995,
]


def _so101_small_step_from_rest(kp, kd):
    """The SO-101's whiteboard station, its arm at rest and commanded a
    2e-4 rad step of the wrist roll (what the controller asks after the
    whiteboard's last stroke): the wrist roll's position after 1 s."""
    from drake_imitation.experiments.experiment import reproduction_station

    with tempfile.TemporaryDirectory() as folder:
        scenario = arm_task_scenario("so101", "whiteboard", Path(folder))
    scenario.imitator.kp, scenario.imitator.kd = kp, kd
    station = reproduction_station(scenario)
    context = station.diagram.CreateDefaultContext()
    plant = station.plant
    plant_context = plant.GetMyContextFromRoot(context)
    arm = plant.GetModelInstanceByName("so101_new_calib")
    q = np.array(SO101_AT_REST)
    plant.SetPositions(plant_context, arm, q)
    desired = q.copy()
    desired[4] += 2e-4
    station.diagram.GetInputPort("imitator.desired_state").FixValue(
        context, np.concatenate([desired, np.zeros(5)])
    )
    station.diagram.GetInputPort("gripper_command").FixValue(context, [0.0])
    simulator = Simulator(station.diagram, context)
    simulator.Initialize()
    station.advance(simulator, 1.0)
    return plant.GetPositions(plant_context, arm)[4]


def test_the_so101s_gains_let_sap_converge_near_rest():
    """At the shipped gains the small step is simulated and reached; at
    the 6-DoF arm's gains (1500, 80), which the SO-101 had before, SAP
    fails to converge (the SO-101 could not finish the whiteboard)."""
    shipped = arm_scenario("so101").imitator
    reached = _so101_small_step_from_rest(shipped.kp, shipped.kd)
    assert reached == pytest.approx(SO101_AT_REST[4] + 2e-4, abs=2e-5)
    with pytest.raises(RuntimeError, match="SAP solver failed to converge"):
        _so101_small_step_from_rest(1500.0, 80.0)
