# Whiteboard cleaning with an obstacle marker on the board (the paper's
# Fig. 9): no demonstration had it. The sponge lifts off the board around it
# (away from the board) and wipes the rest.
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
  # With the hand held as the person held it the Schunk's tool points down
  # and its wrist passes over the marker, whose constraints then keep the
  # sponge off a wider area (coverage 0.58 of the rest): positions only here.
  orientation_constraints: false
  # Wiping strokes are fast: a lagging sponge catches up faster than the
  # default cap (2 m/s) allows (coverage 0.79 with it).
  max_speed: 5.0
  joint_constraints: false
  controller_rate: 200.0
  obstacles:
  - name: marker
    shape: box
    size: [0.01, 0.06, 0.06]
    position: [0.475, -0.04, 1.05]
    alpha: 0.06
    # The constraint's variance at contact, m^2: against 4 corner relations
    # of ~1e-5 m^2 each. Measured (beta 1e-6 .. 2e-6, the marker moved by
    # 5-10 mm): clearance 14-20 mm, no wiping in its area, coverage
    # 0.84-0.88 of the rest; 5e-6 still clears it but wipes its edge. With
    # the person standing back and the speed cap (2026-12-17): beta 2e-6
    # gave coverage 0.78, 3e-6 gives 0.82 at 30 mm clearance.
    beta: 3.0e-6
    length_scale: 0.03

success:
  min_coverage: 0.8

# The plant's step stays at the 1 ms default: at 5 ms the smallest
# clearance to the marker fell from 30.3 to 28.9 mm, beyond the
# baseline's 1 mm tolerance (tools/scenario_metrics.py).
time_step: 0.001
