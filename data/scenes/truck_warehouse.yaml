# Simulated scene (tab:scenarios h): a truck among warehouse shelves.
name: truck_warehouse
description: A toy truck on the warehouse floor between shelves.
instruction: Capture a full shot of the truck.
subject: truck
support: {kind: floor}
robot: {base: [1.1, 0.1, 180.0]}
capture: {focus: [0.0, 0.0, 0.2], radius: 0.85, elevation_deg: 25.0, azimuth_deg: 15.0}
jitter: {position_m: 0.04, yaw_deg: 10.0, color: 0.05}
objects:
  - {label: truck, shape: truck, params: {length: 0.7}, position: [0.0, 0.0], yaw_deg: 75.0, front_deg: 0.0}
  - {label: shelf, shape: shelf, params: {size: [1.0, 0.4, 1.6], seed: 5}, position: [-0.7, 0.0], yaw_deg: 0.0, jitter: false}
  - {label: shelf, shape: shelf, params: {size: [1.0, 0.4, 1.6], seed: 6}, position: [0.0, 1.0], yaw_deg: -90.0, jitter: false}
  - {label: crate, shape: block, params: {size: [0.3, 0.3, 0.3]}, position: [0.3, -0.7], color: [0.6, 0.45, 0.25]}
