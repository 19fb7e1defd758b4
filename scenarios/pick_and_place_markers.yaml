# Pick-and-place from marker capture (the paper's Sec. IV-A and Fig. 4):
# the demonstrations are filmed by one camera (640x480, 30 Hz, about 1.5 m
# from the workspace); the tracker's estimates of the demonstrator's arm
# (3 cuffs of 4 markers), the cup (a top marker and a side cuff, so that
# the hand does not hide it at the grasp) and the target pad (a top
# marker) are all that is learned from. The reproduction is the same as
# pick_and_place.yaml's: the human-like arm, with joint and task
# constraints, in a new situation.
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
  capture: markers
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
  # 50 Hz (and the grasp latch with it): a pick-and-place without
  # obstacles gives the same results as at 200 Hz within the baseline's
  # tolerances, at a quarter of the controller's cost; the obstacle and
  # whiteboard scenarios keep 200 Hz (at 100 Hz their clearances fell by
  # 2.5-5 mm and the board's coverage moved by 0.01-0.02).
  controller_rate: 50.0

capture:
  dictionary: DICT_4X4_50
  camera:
    # 1.52 m from the workspace, framed to it as one would set up a real
    # rig: a 22 deg lens (29 deg across, e.g. 6 mm on a 1/4" sensor) aimed
    # at the middle of what the markers cover in every demonstration (they
    # span 15.4 deg of it, measured). With the default 35 deg lens the
    # markers have 1.6 times fewer pixels per side and the tracker's depth
    # errors are larger (marker_position_rmse 5.2 mm vs 1.8 mm, the
    # learned cup-to-hand offset at the grasp up to 2.4 cm off vs 0.8 cm;
    # it still succeeded, 3.1 mm, but with little margin: the grasp reach
    # is 3 cm).
    position: [1.3, -1.0, 1.5]
    target: [0.29, -0.05, 0.87]
    width: 640
    height: 480
    fov_y_deg: 22.0
    rate: 30.0
    noise_sigma: 0.0
    blur_sigma: 0.0
    drop_probability: 0.0
    seed: 0
  objects:
    # Cup: body origin at mid-height, top face 0.05 above it, radius 0.035.
    cup: {top_height: 0.05, top_length: 0.06,
          cuff_half_width: 0.042, cuff_height: 0.0, cuff_length: 0.06}
    # Target pad: body origin at the bottom of the 2 mm disc; a large
    # marker (its plate overhangs the 9 cm pad): a flat marker seen at
    # about 60 deg from its normal errs in depth by up to 2.6 cm at 7 cm,
    # under 1 mm at 10 cm (measured).
    target: {top_height: 0.002, top_length: 0.10, cuff_length: 0.0}

# The plant's discrete (SAP) step, seconds: 5 ms, as Drake's hardware_sim
# and the manipulation course run, keeps every metric of this scenario
# within the baseline's tolerances of the 1 ms default and simulates
# about 1.7 times as fast (tools/scenario_metrics.py, bench).
time_step: 0.005
