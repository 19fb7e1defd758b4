# Pick-and-place demonstrated by a person and imitated by a 6-DoF modular
# arm (the paper's Fig. 5): the bodies differ, so the joint constraints are
# off, and source and target are swapped with respect to every
# demonstration: the cup starts where the person always put it down and
# goes where the person always picked it up.
directives:
- add_model:
    name: table
    file: package://drake_imitation/table.sdf
- add_weld:
    parent: world
    child: table::table
    X_PC:
      translation: [0.5, 0.0, 0.72]

objects:
- {name: cup, file: package://drake_imitation/cup.sdf, free: true}
- {name: target, file: package://drake_imitation/target_pad.sdf, free: false}

demonstrator:
  file: package://drake_imitation/human_arm.sdf
  base_frame: base
  end_effector_frame: tool
  base_position: [0.0, 0.0, 1.12]
  initial_positions: [0.2, 0.15, 0.0, 1.9, 0.0, 0.0, 0.0]

imitator:
  file: package://drake_imitation/schunk_arm.sdf
  base_frame: base
  end_effector_frame: tool
  # A top grasp where the person grasped from the side: the hand whose
  # rotation is learned is the tool turned so that its approach axis is
  # the tool's horizontal axis that points forward at the start (the
  # tool's +z, pointing down, is the hand's -x).
  end_effector_rpy_deg: [0.0, 90.0, 180.0]
  base_position: [-0.05, 0.0, 0.72]
  initial_positions: [0.0, 0.2, 1.8, 0.0, 1.0, 0.0]
  kp: 1500.0
  kd: 80.0

demonstration:
  num_demonstrations: 4
  seed: 1
  sample_rate: 5.0
  capture: ground_truth
  carried: cup
  goal: target
  place_height: 0.05
  placements:
    cup: {low: [0.30, -0.20, 0.77], high: [0.36, -0.12, 0.77]}
    target: {low: [0.30, 0.10, 0.72], high: [0.36, 0.18, 0.72]}
  duration: [5.5, 7.5]

learning:
  bandwidth: 0.2

reproduction:
  joint_constraints: false
  placements:
    cup: [0.33, 0.14, 0.77]
    target: [0.33, -0.16, 0.72]
  # 50 Hz (and the grasp latch with it): a pick-and-place without
  # obstacles gives the same results as at 200 Hz within the baseline's
  # tolerances, at a quarter of the controller's cost; the obstacle and
  # whiteboard scenarios keep 200 Hz (at 100 Hz their clearances fell by
  # 2.5-5 mm and the board's coverage moved by 0.01-0.02).
  controller_rate: 50.0

# The plant's discrete (SAP) step, seconds: 5 ms, as Drake's hardware_sim
# and the manipulation course run, keeps every metric of this scenario
# within the baseline's tolerances of the 1 ms default and simulates
# about 1.7 times as fast (tools/scenario_metrics.py, bench).
time_step: 0.005
