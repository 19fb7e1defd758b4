# The whiteboard of Fig. 8 (scenarios/whiteboard.yaml) wiped by a UR5
# (6-DoF), a real robot description from the PyPI package
# example-robot-data 6.0.0 (models/ur5/, see its SOURCE.md; licence BSD).
# Only the imitator differs from whiteboard.yaml: its initial pose holds
# the sponge in front of the board (solved by inverse kinematics for the
# point [0.30, 0.0, 1.05]; the UR5's usual ready pose puts its flange
# behind the board's plane).
task: whiteboard

directives:
- add_model:
    name: table
    file: package://drake_imitation/table.sdf
- add_weld:
    parent: world
    child: table::table
    X_PC:
      translation: [0.5, 0.0, 0.72]

demonstrator:
  file: package://drake_imitation/human_arm.sdf
  base_frame: base
  end_effector_frame: tool
  # The person stands back from the board (15 cm), slightly to its right,
  # so that the hand can hold the sponge flat on all of it.
  base_position: [-0.15, -0.05, 1.12]
  initial_positions: [0.2, 0.15, 0.0, 1.9, 0.0, 0.0, 0.0]

imitator:
  file: package://drake_imitation/ur5/ur5_robot.urdf
  base_frame: base_link
  end_effector_frame: tool0
  srdf: package://drake_imitation/ur5/ur5.srdf
  base_position: [-0.05, 0.0, 0.72]
  initial_positions: [-0.317, -1.93, 2.131, -1.808, -1.57, 0.0]
  kp: 1500.0
  kd: 80.0

demonstration:
  num_demonstrations: 4
  seed: 2
  sample_rate: 5.0
  duration: [16.0, 19.0]

whiteboard:
  demonstrated:
    center: {low: [0.46, -0.08, 1.02], high: [0.50, -0.02, 1.08]}
    width: [0.28, 0.38]
    height: [0.22, 0.30]
  reproduced:
    center: [0.48, -0.04, 1.05]
    width: 0.34
    height: 0.26
  strokes: 4
  sponge_radius: 0.04

reproduction:
  joint_constraints: false
  controller_rate: 200.0

success:
  min_coverage: 0.9

# The plant's discrete (SAP) step, seconds: 5 ms, as Drake's hardware_sim
# and the manipulation course run, keeps every metric of this scenario
# within the baseline's tolerances of the 1 ms default and simulates
# about 1.7 times as fast (tools/scenario_metrics.py, bench).
time_step: 0.005
