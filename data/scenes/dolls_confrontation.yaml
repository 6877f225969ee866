# Still life (tab:scenarios f): two dolls facing each other.
name: dolls_confrontation
description: Two dolls facing each other across the table.
instruction: Take a photo of the toys with visual tension, like the reference.
subject: doll
support: {kind: table, height: 0.7, size: [1.2, 0.8], color: [0.6, 0.5, 0.4]}
robot: {base: [0.95, 0.0, 180.0]}
capture: {focus: [0.0, 0.0, 0.85], radius: 0.8, elevation_deg: 20.0, azimuth_deg: 0.0}
jitter: {position_m: 0.02, yaw_deg: 8.0, color: 0.06}
objects:
  - {label: doll, shape: humanoid, params: {height: 0.32}, position: [0.0, -0.14], yaw_deg: 90.0, front_deg: 0.0, color: [0.8, 0.2, 0.3]}
  - {label: doll, shape: humanoid, params: {height: 0.3}, position: [0.0, 0.14], yaw_deg: -90.0, front_deg: 0.0, color: [0.2, 0.4, 0.8]}
  - {label: block, shape: block, params: {size: [0.06, 0.06, 0.06]}, position: [-0.25, 0.3], color: [0.9, 0.7, 0.2]}
