# Spatial reasoning, Easy (Sec. IV-A): centre-frame a single banana, low clutter.
name: banana
description: One banana on a bare table, a napkin beside it.
instruction: Center the banana in the frame.
subject: banana
support: {kind: table, height: 0.7, size: [1.2, 0.8], color: [0.55, 0.42, 0.3]}
robot: {base: [0.95, 0.0, 180.0]}
# The operator points the robot roughly at the table, not at the banana.
capture: {focus: [0.05, 0.1, 0.72], radius: 0.7, elevation_deg: 35.0, azimuth_deg: 0.0}
jitter: {position_m: 0.08, yaw_deg: 40.0, color: 0.05}
objects:
  - {label: banana, shape: banana, position: [-0.08, -0.1], yaw_deg: 20.0}
  - {label: napkin, shape: block, params: {size: [0.18, 0.18, 0.004]}, position: [-0.3, 0.2], color: [0.92, 0.92, 0.95]}
