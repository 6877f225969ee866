# Portrait stand-in (tab:scenarios c): a person by a whiteboard.
name: man_whiteboard
description: A standing person beside a whiteboard.
instruction: Capture a thoughtful-looking expression.
subject: person
support: {kind: floor}
robot: {base: [1.3, 0.3, 195.0]}
capture: {focus: [0.0, 0.0, 1.3], radius: 1.45, elevation_deg: 5.0, azimuth_deg: 15.0}
jitter: {position_m: 0.04, yaw_deg: 10.0, color: 0.08}
objects:
  - {label: person, shape: humanoid, params: {height: 1.78}, position: [0.0, 0.0], yaw_deg: 10.0, front_deg: 0.0, color: [0.35, 0.35, 0.4]}
  - {label: whiteboard, shape: whiteboard, params: {width: 1.4, height: 0.9, bottom: 0.8}, position: [-0.6, 0.5], yaw_deg: 0.0, jitter: false}
