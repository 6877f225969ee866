# Portrait stand-in (tab:scenarios b): a seated person reading a book.
name: girl_reading
description: A seated person holding a book in front of her.
instruction: Capture her reading intently.
subject: person
support: {kind: floor}
robot: {base: [1.2, 0.4, 200.0]}
capture: {focus: [0.0, 0.0, 0.95], radius: 1.4, elevation_deg: 10.0, azimuth_deg: 20.0}
jitter: {position_m: 0.03, yaw_deg: 10.0, color: 0.08}
objects:
  - {label: person, shape: humanoid, params: {height: 1.6, seated: true}, position: [0.0, 0.0], yaw_deg: 0.0, front_deg: 0.0, color: [0.3, 0.6, 0.45]}
  - {label: book, shape: book, params: {size: [0.16, 0.24, 0.03]}, position: [0.28, 0.0, 0.9], yaw_deg: 0.0, color: [0.7, 0.25, 0.2]}
  - {label: shelf, shape: shelf, params: {size: [1.0, 0.35, 1.8], seed: 7}, position: [-0.9, 0.3], jitter: false}
