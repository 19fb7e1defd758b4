# The paper's Fig. 6: how many demonstrations the task needs. The cup is
# picked up and placed about 1 m away (cup on the arm's right, target on
# its left, 1.0 m apart). The human-like arm reaches 0.65 m from a fixed
# shoulder, too little for 1 m, so the demonstrations are given on the
# 6-DoF modular arm (0.9 m reach from its shoulder), as by kinesthetic
# teaching, with the person's hand motion; the same arm imitates, with
# joint and task constraints (the same body). `drake-imitation
# experiments` learns from 1..8 of these demonstrations and reproduces on
# new placements inside the demonstrated ranges; `reproduction.placements`
# is the scenario's own new situation, beyond every demonstration.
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
  file: package://drake_imitation/schunk_arm.sdf
  base_frame: base
  end_effector_frame: tool
  # The person's side grasp done from above (see pick_and_place_robot.yaml);
  # the base stands 10 cm nearer the objects than pick_and_place_robot's,
  # for the tool to reach them held vertical.
  end_effector_rpy_deg: [0.0, 90.0, 180.0]
  base_position: [0.05, 0.0, 0.72]
  initial_positions: [0.0, 0.2, 1.8, 0.0, 1.0, 0.0]
  kp: 1500.0
  kd: 80.0

imitator:
  file: package://drake_imitation/schunk_arm.sdf
  base_frame: base
  end_effector_frame: tool
  # The person's side grasp done from above (see pick_and_place_robot.yaml).
  end_effector_rpy_deg: [0.0, 90.0, 180.0]
  base_position: [0.05, 0.0, 0.72]
  initial_positions: [0.0, 0.2, 1.8, 0.0, 1.0, 0.0]
  kp: 1500.0
  kd: 80.0

demonstration:
  num_demonstrations: 8
  seed: 6
  sample_rate: 5.0
  capture: ground_truth
  carried: cup
  goal: target
  place_height: 0.05
  placements:
    cup: {low: [0.32, -0.54, 0.77], high: [0.40, -0.46, 0.77]}
    target: {low: [0.32, 0.46, 0.72], high: [0.40, 0.54, 0.72]}
  duration: [7.0, 9.0]

learning:
  bandwidth: 0.2

reproduction:
  joint_constraints: true
  placements:
    cup: [0.44, -0.42, 0.77]
    target: [0.28, 0.58, 0.72]
  # 50 Hz (and the grasp latch with it): a pick-and-place without
  # obstacles gives the same results as at 200 Hz within the baseline's
  # tolerances, at a quarter of the controller's cost; the obstacle and
  # whiteboard scenarios keep 200 Hz (at 100 Hz their clearances fell by
  # 2.5-5 mm and the board's coverage moved by 0.01-0.02).
  controller_rate: 50.0

# The plant's step stays at the 1 ms default: at 5 ms the cup tilted up
# to 14.6 degrees in the hand (the suite asks for at most 10).
time_step: 0.001
