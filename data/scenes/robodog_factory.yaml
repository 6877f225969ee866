# Simulated scene (tab:scenarios g): a robot dog carrying a box with contents.
name: robodog_factory
description: A quadruped robot on a factory floor with an open box on its back.
instruction: Carefully photograph the contents of the box on the robotic dog.
subject: box
support: {kind: floor}
robot: {base: [1.05, 0.0, 180.0]}
capture: {focus: [0.0, 0.0, 0.45], radius: 0.9, elevation_deg: 15.0, azimuth_deg: 10.0}
jitter: {position_m: 0.04, yaw_deg: 12.0, color: 0.05}
objects:
  - {label: robot dog, asset: laikago/laikago_toes_zup.urdf, position: [0.0, 0.0], yaw_deg: 0.0, front_deg: 0.0}
  - {label: box, shape: open_box, params: {size: [0.24, 0.18, 0.1], wall: 0.008}, position: [-0.02, 0.0, 0.596], color: [0.65, 0.48, 0.3]}   # resting on its back (top 0.596)
  - {label: contents, shape: debris, params: {spread: 0.14, count: 5, seed: 3}, rests_on: box, position: [-0.02, 0.0], jitter: false}
  - {label: crate, shape: block, params: {size: [0.4, 0.4, 0.4]}, position: [-0.6, 0.7], color: [0.5, 0.5, 0.45]}
  - {label: pallet, shape: block, params: {size: [0.8, 0.6, 0.12]}, position: [-0.9, -0.6], color: [0.55, 0.42, 0.25]}
