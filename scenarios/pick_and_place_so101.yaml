# The swapped pick-and-place of Fig. 5 (scenarios/pick_and_place_robot.yaml)
# imitated by the SO-101 (5-DoF and a gripper joint, TheRobotStudio and
# Hugging Face): a real robot description from the PyPI package
# example-robot-data 6.0.0, made Drake-ready under
# models/so101/ (see its SOURCE.md; licence Apache-2.0). Only the imitator
# differs from pick_and_place_robot.yaml: the person, the demonstrations and
# the new situation (source and target swapped) are the same.
# The arm is small (0.44 m reach), so its base stands 17 cm nearer the
# objects, on a 14 cm riser: from the table it could not hold its tool
# vertical (the top grasp that keeps the cup upright) at the carry's
# height. Its URDF lists its actuators in reverse joint order (the
# station permutes the command), its gripper joint (the moving jaw; the
# grasp here is the rigid grasp of `grasp`) is fixed closed, so the arm
# has 5 positions, and it ships no SRDF: so101.srdf beside it was derived
# by `drake-imitation import-arm` (see its SOURCE.md).
directives:
- add_model:
    name: table
    file: package://drake_imitation/table.sdf
- add_weld:
    parent: world
    child: table::table
    X_PC:
      translation: [0.5, 0.0, 0.72]
- add_model:
    name: riser
    file: package://drake_imitation/riser.sdf
- add_weld:
    parent: world
    child: riser::riser
    X_PC:
      translation: [0.12, 0.0, 0.72]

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
  file: package://drake_imitation/so101/so101.urdf
  base_frame: base_link
  end_effector_frame: gripper_frame_link
  # A top grasp where the person grasped from the side: the hand whose
  # rotation is learned is the tool turned so that its approach axis is
  # the tool's horizontal axis that points forward at the start (the
  # tool's +z, pointing down, is the hand's -x).
  end_effector_rpy_deg: [0.0, 90.0, 180.0]
  srdf: package://drake_imitation/so101/so101.srdf
  base_position: [0.12, 0.0, 0.86]
  fixed_joints: {gripper: 0.0}
  initial_positions: [0.0, 0.0, 0.0, 1.5708, 0.0]
  # Gains for a 0.6 kg arm whose links' rotational inertias are 2e-5 to
  # 2e-4 kg m^2 (its URDF). At the 6-DoF arm's 1500 and 80, Drake's SAP
  # solver failed to converge when this arm, at rest in the whiteboard's
  # scene after the last stroke, was commanded a step of 2e-8 to 2e-4 rad;
  # it converged at kp 50-100 (kd 2-5) and failed from kp 200 up
  # (tests/test_arms.py holds the case). Here they place the cup 2.2 mm
  # from the target, against 1.2 mm at 1500 and 80.
  kp: 100.0
  kd: 5.0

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
