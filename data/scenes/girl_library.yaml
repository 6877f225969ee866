# Portrait stand-in (tab:scenarios d): a person among library shelves.
name: girl_library
description: A standing person between library shelves.
instruction: Take a beautiful photo.
subject: person
support: {kind: floor}
robot: {base: [1.3, -0.3, 165.0]}
capture: {focus: [0.0, 0.0, 1.2], radius: 1.45, elevation_deg: 8.0, azimuth_deg: -15.0}
jitter: {position_m: 0.04, yaw_deg: 10.0, color: 0.08}
objects:
  - {label: person, shape: humanoid, params: {height: 1.6}, position: [0.0, 0.0], yaw_deg: -10.0, front_deg: 0.0, color: [0.85, 0.7, 0.3]}
  - {label: shelf, shape: shelf, params: {size: [1.0, 0.35, 1.9], seed: 8}, position: [-0.7, -0.6], jitter: false}
  - {label: shelf, shape: shelf, params: {size: [1.0, 0.35, 1.9], seed: 9}, position: [-0.7, 0.6], jitter: false}
  - {label: book, shape: book, position: [0.5, 0.6], params: {size: [0.15, 0.22, 0.03]}, color: [0.2, 0.5, 0.3]}
