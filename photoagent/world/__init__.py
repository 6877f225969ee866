"""The 3DGS world model: Gaussians, PLY io, the rasterizer, initialisation and training."""
