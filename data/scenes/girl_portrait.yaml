# Portrait stand-in (tab:scenarios a): a person before a plain backdrop.
name: girl_portrait
description: A standing person in front of a backdrop.
instruction: Take a close-up from the front.
subject: person
support: {kind: floor}
robot: {base: [1.6, 0.5, 200.0]}
capture: {focus: [0.0, 0.0, 1.25], radius: 1.6, elevation_deg: 5.0, azimuth_deg: 20.0}
jitter: {position_m: 0.04, yaw_deg: 10.0, color: 0.08}
objects:
  - {label: person, shape: humanoid, params: {height: 1.62}, position: [0.0, 0.0], yaw_deg: 0.0, front_deg: 0.0, color: [0.75, 0.3, 0.45]}
  - {label: backdrop, shape: block, params: {size: [0.05, 2.0, 2.0]}, position: [-0.8, 0.0], color: [0.55, 0.6, 0.65], jitter: false}
