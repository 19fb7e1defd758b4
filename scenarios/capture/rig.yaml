# The marker rig of the shipped example video (tools/render_capture_example.py
# renders the simulated person wearing exactly this rig): the paper's three
# cuffs of 4 markers on the arm, a top marker and a side cuff on the cup, a
# top marker on the target pad, and three markers lying on the table that
# define the world frame. Lengths in metres, angles in degrees. Print the
# markers to scale with `drake-imitation markers --rig rig.yaml -o sheet.pdf`.
dictionary: DICT_4X4_50
marker_size: 0.06

# Markers lying flat on the table; their poses here ARE the world frame
# (z up, against gravity: the table must be level). Position: the centre of
# the black square; rpy_deg [0, 0, 0]: the printed marker's "up" edge points
# along the world's +y, its face up.
world:
  markers:
  - {id: 18, size: 0.08, position: [0.50, 0.00, 0.722]}
  - {id: 19, size: 0.08, position: [0.20, -0.32, 0.722]}
  - {id: 20, size: 0.08, position: [0.60, 0.08, 0.722]}

# The demonstrator's right arm. Segment frames as in models/human_arm.sdf:
# origins at the shoulder, elbow and wrist centres, z along the segment
# pointing back up to the joint above. A cuff is 4 markers on the faces
# +x, +y, -x, -y of a square `half_width` around the segment's axis,
# `offset` below the joint (x: the back of the hand / the front of the arm
# when it hangs, palm inwards).
arm:
  hand_length: 0.08        # wrist centre to the point between the fingers
  calibration_frames: 10
  base_rpy_deg: [0, 0, 0]  # the torso: x forward, y to the person's left
  # shoulder: [0.0, 0.0, 1.12]   # omit: the upper-arm cuff's tracked origin
  upper_arm: {cuff: {ids: [0, 1, 2, 3], half_width: 0.056, offset: 0.20,
                     size: 0.08}}
  forearm: {cuff: {ids: [4, 5, 6, 7], half_width: 0.050, offset: 0.17,
                   size: 0.07}}
  hand: {cuff: {ids: [8, 9, 10, 11], half_width: 0.056, offset: 0.03,
                size: 0.06}}

# Objects: their frame's origin is the point whose position is learned (the
# cup: its middle, 5 cm below its rim; the pad: its bottom face).
objects:
  cup:
    moves: true
    markers: [{id: 12, position: [0.0, 0.0, 0.051], size: 0.06}]
    cuff: {ids: [13, 14, 15, 16], half_width: 0.042, offset: 0.0,
           size: 0.06, direction: up}
  target:
    moves: false
    markers: [{id: 17, position: [0.0, 0.0, 0.003], size: 0.10}]
