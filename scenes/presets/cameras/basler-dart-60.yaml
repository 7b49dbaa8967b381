%YAML:1.0
---
# The paper's camera: Basler Dart 1280x960 monochrome with 60 deg horizontal field of view,
# with a mild barrel distortion.
image_width: 1280
image_height: 960
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 1108.5125168440816, 0., 639.5, 0., 1108.5125168440816, 479.5, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 5
   cols: 1
   dt: d
   data: [ -0.08, 0.02, 0., 0., 0. ]
