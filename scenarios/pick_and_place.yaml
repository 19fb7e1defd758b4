# Pick-and-place, imitated by a human-like arm with joint and task
# constraints (the paper's Fig. 4), in a new situation: the cup and the
# target are placed where no demonstration had them.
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
  file: package://drake_imitation/human_arm.sdf
  base_frame: base
  end_effector_frame: tool
  base_position: [0.0, 0.0, 1.12]
  initial_positions: [0.2, 0.15, 0.0, 1.9, 0.0, 0.0, 0.0]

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
  joint_constraints: true
  placements:
    cup: [0.38, -0.16, 0.77]
    target: [0.29, 0.21, 0.72]
  # 200 Hz, as pick_and_place_obstacle, whose obstacle-free twin (Fig. 7)
  # this scenario is: `experiments` takes that twin from this run. (The
  # other pick-and-places without obstacles run at 100 Hz.)
  controller_rate: 200.0

# The plant's discrete (SAP) step, seconds: 5 ms, as Drake's hardware_sim
# and the manipulation course run, keeps every metric of this scenario
# within the baseline's tolerances of the 1 ms default and simulates
# about 1.7 times as fast (tools/scenario_metrics.py, bench).
time_step: 0.005
