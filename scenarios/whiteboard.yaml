# Whiteboard cleaning (the paper's Fig. 8): a person wipes boards of varying
# position and size in a zig-zag with the same number of ups and downs; the
# 6-DoF arm, with a sponge, wipes a board like the demonstrated ones. The
# relations are to the board's 4 corner markers.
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
  file: package://drake_imitation/schunk_arm.sdf
  base_frame: base
  end_effector_frame: tool
  # The Schunk's tool points down at its start: its hand (whose rotation
  # is learned) faces forward then, so the sponge is wiped with the tool
  # pointing down (see pick_and_place_robot.yaml).
  end_effector_rpy_deg: [0.0, 90.0, 180.0]
  base_position: [-0.05, 0.0, 0.72]
  initial_positions: [0.0, 0.2, 1.8, 0.0, 1.0, 0.0]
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
