# Spatial reasoning, Hard (Sec. IV-A): centre the cup and put the can in the upper-right
# quadrant, without moving anything.
name: cup_can
description: A cup and a can with two distractors (a duck and a book).
instruction: Center the cup and put the can in the upper-right quadrant.
subject: cup
support: {kind: table, height: 0.7, size: [1.2, 0.8], color: [0.55, 0.42, 0.3]}
robot: {base: [0.95, 0.0, 180.0]}
capture: {focus: [0.0, 0.0, 0.75], radius: 0.75, elevation_deg: 25.0, azimuth_deg: 0.0}
jitter: {position_m: 0.03, yaw_deg: 15.0, color: 0.06}
objects:
  - {label: cup, asset: objects/mug.urdf, position: [0.02, 0.1], yaw_deg: 0.0, color: [0.95, 0.95, 0.95]}
  - {label: can, shape: can, position: [-0.18, -0.12], color: [0.8, 0.1, 0.1]}
  - {label: duck, asset: duck_vhacd.urdf, upright_rpy_deg: [90.0, 0.0, 0.0], position: [0.18, -0.2], yaw_deg: 120.0}
  - {label: book, shape: book, position: [-0.25, 0.25], yaw_deg: -20.0, color: [0.2, 0.35, 0.7]}
