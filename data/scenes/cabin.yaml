# Spatial reasoning, Medium (Sec. IV-A): a top-down look into a cleaning robot's cabin
# to tell whether it is full.
name: cabin
description: A floor-cleaning robot with an open cabin (bin) on top holding debris.
instruction: Capture a top-down image of the cleaning robot's cabin to check whether it is full.
subject: cabin
support: {kind: floor}
robot: {base: [0.85, 0.0, 180.0]}
capture: {focus: [0.0, 0.0, 0.15], radius: 0.8, elevation_deg: 30.0, azimuth_deg: 0.0}
jitter: {position_m: 0.04, yaw_deg: 20.0, color: 0.05}
objects:
  - {label: cleaning robot, shape: cleaning_robot, position: [0.0, 0.0], front_deg: 0.0}
  - {label: cabin, shape: open_box, params: {size: [0.2, 0.18, 0.12], wall: 0.008}, rests_on: cleaning robot, position: [-0.02, 0.0], color: [0.2, 0.55, 0.75]}
  - {label: debris, shape: debris, params: {spread: 0.12, count: 6}, rests_on: cabin, position: [-0.02, 0.0], jitter: false}
  - {label: bucket, shape: can, params: {radius: 0.09, height: 0.25}, position: [-0.4, 0.45], color: [0.85, 0.6, 0.1]}
