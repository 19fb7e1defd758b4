# Pick-and-place learned from a video (issue 18): `simulate` captures the
# demonstrations from scenarios/capture/demo.mp4 itself (what `drake-imitation
# capture` does: the camera's pose from the world markers on the table, the
# marker tracker on every frame, the arm model, the video cut where the
# person rests), learns from them, and reproduces the task on the 6-DoF
# modular arm in a new situation. The video was rendered by our own Drake
# camera (tools/render_capture_example.py): the simulated person wearing
# scenarios/capture/rig.yaml, with motion blur, pixel noise and lost frames;
# its ground truth (capture/ground_truth/) measures the capture.
directives:
- add_model:
    name: table
    file: package://drake_imitation/table.sdf
- add_weld:
    parent: world
    child: table::table
    X_PC:
      translation: [0.5, 0.0, 0.72]

# The rig's objects, in its order.
objects:
- {name: cup, file: package://drake_imitation/cup.sdf, free: true}
- {name: target, file: package://drake_imitation/target_pad.sdf, free: false}

# The person in the video (not simulated; named for the checks of the arms).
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
  end_effector_rpy_deg: [0.0, 90.0, 180.0]
  base_position: [-0.05, 0.0, 0.72]
  initial_positions: [0.0, 0.2, 1.8, 0.0, 1.0, 0.0]
  kp: 1500.0
  kd: 80.0

demonstration:
  capture: video
  # The most segments of the video used (it holds 4).
  num_demonstrations: 4
  sample_rate: 5.0
  carried: cup
  goal: target
  place_height: 0.05

video:
  file: capture/demo.mp4
  camera: capture/camera.yaml
  rig: capture/rig.yaml
  # Grasp and release from the cup's own motion (or: annotations, with
  # grasps: capture/grasps.csv).
  gripper: derived
  ground_truth: capture/ground_truth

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

time_step: 0.005
