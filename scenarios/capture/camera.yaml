%YAML:1.0
---
calibration_time: "2026-12-17 15:43:58 UTC"
image_width: 640
image_height: 480
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 1234.6929638328745, 0., 319., 0., 1234.6929638328745, 239.,
       0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 5
   cols: 1
   dt: d
   data: [ 0., 0., 0., 0., 0. ]
