"""The embedded simulated world: pybullet scenes, the mobile arm and its wrist camera."""
