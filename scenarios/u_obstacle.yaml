# The paper's Fig. 10: a U-shaped obstacle that no demonstration had, across
# the demonstrated carry. Three plates make the U, lying on its side: a floor
# on the table, a back wall across the carry and a roof over the pocket,
# which opens towards the oncoming hand (-y). The incremental method
# (Sec. V-B) follows the relations into the pocket and is held there against
# the back wall by its obstacle constraints; the global method (Sec. V-C)
# plans the whole task at once and carries the cup round the U. The pocket's
# side towards the arm (-x) is open: walls there would cut through the
# human-like arm's forearm, which comes in low from the shoulder.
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
    cup: {low: [0.38, -0.20, 0.77], high: [0.46, -0.12, 0.77]}
    target: {low: [0.36, 0.14, 0.72], high: [0.44, 0.22, 0.72]}
  duration: [5.5, 7.5]

learning:
  bandwidth: 0.2

reproduction:
  # The whole task planned at once (Sec. V-C); metrics.json also reports
  # the incremental method in the same situation (incremental_*).
  mode: global
  planner:
    time_steps: 100
    budget_s: 120.0
  joint_constraints: true
  placements:
    cup: [0.44, -0.16, 0.77]
    target: [0.42, 0.20, 0.72]
  controller_rate: 200.0
  obstacles:
  - {name: u_back, shape: box, size: [0.18, 0.02, 0.26],
     position: [0.49, 0.06, 0.85], alpha: 0.05, beta: 1.0e-5}
  - {name: u_top, shape: box, size: [0.18, 0.12, 0.02],
     position: [0.49, 0.01, 0.97], alpha: 0.05, beta: 1.0e-5}
  - {name: u_bottom, shape: box, size: [0.18, 0.12, 0.02],
     position: [0.49, 0.01, 0.73], alpha: 0.05, beta: 1.0e-5}

# The plant's step stays at the 1 ms default: at 5 ms the incremental
# twin's placement error moved from 0.32 to 0.20 m (it fails either way),
# beyond the baseline's tolerance (tools/scenario_metrics.py).
time_step: 0.001
