"""The world model a run reconstructed, ready to render views as images."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from photoagent.geometry import Intrinsics


@dataclass(frozen=True)
class View:
    rgb: np.ndarray  # [H, W, 3] uint8
    depth: np.ndarray  # [H, W] float32 metres along the optical axis (expected depth)
    alpha: np.ndarray  # [H, W] float32 accumulated opacity: 0 where nothing was built


class WorldModel:
    def __init__(self, gaussians: Any, background: list[float], resolution: tuple[int, int]):
        self.gaussians = gaussians
        self.background = background
        self.resolution = resolution  # (width, height) it was trained at

    @classmethod
    def load(cls, inputs: Any, world: Any) -> WorldModel:
        """From a run's reconstruct.json (`world`), reading its PLY through `inputs`."""
        from photoagent.world.gaussians import read_ply

        gaussians, _ = read_ply(inputs.file(world.gaussians))
        width, height = world.resolution
        return cls(gaussians, world.background, (width, height))

    def render(self, T_world_cam: np.ndarray, K: Intrinsics) -> View:
        import torch

        from photoagent.world.rasterize import render

        background = torch.tensor(self.background, dtype=torch.float32)
        with torch.no_grad():
            out = render(self.gaussians, T_world_cam, K, background)
        rgb = (out.rgb.clamp(0, 1).numpy() * 255).round().astype(np.uint8)
        return View(rgb, out.depth.numpy().astype(np.float32),
                    out.alpha.numpy().astype(np.float32))
