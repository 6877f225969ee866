# Still life (tab:scenarios a): a teddy bear among lab objects on a bench.
name: teddy_lab
description: A teddy bear among lab objects (a mug, a duck, a tray, a can, a book).
instruction: Give the teddy bear a close-up shot.
subject: teddy bear
support: {kind: table, height: 0.7, size: [1.2, 0.8], color: [0.62, 0.6, 0.58]}
robot: {base: [0.95, 0.0, 180.0]}
capture: {focus: [0.0, 0.0, 0.82], radius: 0.75, elevation_deg: 25.0, azimuth_deg: 0.0}
jitter: {position_m: 0.03, yaw_deg: 12.0, color: 0.06}
objects:
  - label: teddy bear
    asset: teddy_vhacd.urdf
    scale: 3.0
    upright_rpy_deg: [90.0, 0.0, 0.0]
    front_deg: 90.0        # the mesh's face, once stood up, looks along its +y
    yaw_deg: -90.0         # so it faces +x, the robot
    color: [0.62, 0.42, 0.25]
    position: [0.0, 0.0]
  - {label: mug, asset: objects/mug.urdf, position: [-0.12, 0.24], yaw_deg: 30.0, color: [0.9, 0.9, 0.92]}
  - {label: duck, asset: duck_vhacd.urdf, upright_rpy_deg: [90.0, 0.0, 0.0], position: [0.16, -0.22], yaw_deg: 60.0}
  - {label: tray, asset: tray/traybox.urdf, scale: 0.45, position: [-0.3, -0.18], color: [0.35, 0.5, 0.7]}
  - {label: can, shape: can, position: [-0.2, 0.05], color: [0.15, 0.55, 0.25]}
  - {label: book, shape: book, position: [0.2, 0.2], yaw_deg: 15.0, color: [0.7, 0.2, 0.2]}
