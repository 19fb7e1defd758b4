# Whiteboard cleaning on a resized board (the paper's Fig. 8): the board is
# 1.5 times as wide and as high as the largest demonstrated one, and
# elsewhere. The zig-zag stretches with the corner markers: at a turnaround
# the relations to the near corners are tight and those to the far ones
# wide, so the fused target keeps the near corners' distance. Two settings
# make that hold on a board this much larger: demonstrations over a wider
# range of sizes (the far corners' relations widen with it; the largest
# demonstrated board stays the same), and a Parzen window of 0.1 s, so the
# brief turnarounds are not averaged with the legs (with 0.2 s the ups and
# downs stop short of the edges: coverage 0.66, or 0.75 with the wider
# sizes). The legs spread 7 cm apart with an 8 cm sponge: on a still larger
# board strips between them would be missed, as the paper observes.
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
    width: [0.18, 0.38]
    height: [0.14, 0.30]
  reproduced:
    center: [0.50, 0.0, 1.08]
    width: 0.57
    height: 0.45
  strokes: 4
  sponge_radius: 0.04

learning:
  bandwidth: 0.1

reproduction:
  # The larger board's top is out of the Schunk's reach with the hand held
  # as the person held it (tool down, sponge flat): positions only here.
  orientation_constraints: false
  joint_constraints: false
  controller_rate: 200.0

success:
  min_coverage: 0.8

# The plant's discrete (SAP) step, seconds: 5 ms, as Drake's hardware_sim
# and the manipulation course run, keeps every metric of this scenario
# within the baseline's tolerances of the 1 ms default and simulates
# about 1.7 times as fast (tools/scenario_metrics.py, bench).
time_step: 0.005
