"""The world model checked at a captured view it was not trained on: PSNR and SSIM of its
render against the capture, and, with depth, the PSNR over the pixels some training view
saw (the masked PSNR of sparse-view evaluation): what a view uncovers that no capture saw,
no reconstruction can know.

`psnr` and `ssim` compare the render as it is, with no colour transform (the world model as
later stages render it); `psnr_appearance` compares it after the affine colour transform
fitted to this view in least squares, the "appearance-compensated" figure of photo
collections, where the held-out photo's exposure and white balance cannot be known."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import torch

from photoagent.geometry import Intrinsics, backproject, project
from photoagent.world.appearance import apply_affine, fit_affine
from photoagent.world.gaussians import Gaussians
from photoagent.world.init import RGBDView
from photoagent.world.rasterize import render
from photoagent.world.ssim import ssim
from photoagent.world.train import psnr


@dataclass(frozen=True)
class HeldOutCheck:
    # reconstruct.json's `heldout` but `views`: psnr, ssim (the render as it is),
    # psnr_appearance (after the view's fitted colour transform) and `compensation` saying
    # so; with depth also covisible (the share of the view's pixels a training view saw)
    # and psnr_covisible (PSNR over them)
    metrics: dict[str, Any]
    side_by_side: np.ndarray  # [H, 2W, 3] uint8: the render | the captured view


def check_heldout(gaussians: Gaussians, view: RGBDView, K: Intrinsics, background: torch.Tensor,
                  training: list[RGBDView]) -> HeldOutCheck:
    """Render `gaussians` at the held-out `view` over `background` [3] (RGB in [0, 1]) and
    compare. `view` and the `training` views are at the intrinsics `K`; the covisible
    figures need depth in all of them."""
    truth = torch.from_numpy(view.rgb).float() / 255
    with torch.no_grad():
        predicted = render(gaussians, view.T_world_cam, K, background).rgb.clamp(0, 1)
    side_by_side = np.hstack([predicted.numpy(), truth.numpy()])
    compensated = apply_affine(predicted, fit_affine(predicted, truth)).clamp(0, 1)
    metrics = {"psnr": psnr(predicted, truth), "ssim": float(ssim(predicted, truth)),
               "psnr_appearance": psnr(compensated, truth),
               "compensation": "psnr, ssim: the render with no colour transform; "
                               "psnr_appearance: after the affine colour transform "
                               "fitted to this view by least squares"}
    if view.depth is not None and all(v.depth is not None for v in training):
        seen = covisible(view, training, K)
        metrics["covisible"] = round(float(seen.mean()), 4)
        if seen.any():
            mask = torch.from_numpy(seen)
            metrics["psnr_covisible"] = psnr(predicted[mask], truth[mask])
    return HeldOutCheck(metrics, (side_by_side * 255).round().astype(np.uint8))


def covisible(view: RGBDView, others: list[RGBDView], K: Intrinsics, tolerance: float = 0.02
              ) -> np.ndarray:
    """[H, W] bool: True where the surface `view` sees (its depth) is seen by one of the
    `others` too: it projects inside that view at the depth measured there, within
    `tolerance` (a fraction of the depth). All views are at the intrinsics `K` and have
    depth (metres, 0 where unknown: never covisible)."""
    depth = view.depth
    v, u = np.mgrid[0:K.height, 0:K.width]
    points = backproject(np.stack([u.ravel(), v.ravel()], axis=1), depth.ravel(),
                         view.T_world_cam, K)
    seen = np.zeros(len(points), dtype=bool)
    for other in others:
        uv, z = project(points, other.T_world_cam, K)
        iu, iv = np.round(uv[:, 0]).astype(int), np.round(uv[:, 1]).astype(int)
        inside = (z > 0) & (iu >= 0) & (iv >= 0) & (iu < K.width) & (iv < K.height)
        measured = np.zeros(len(points))
        measured[inside] = other.depth[iv[inside], iu[inside]]
        seen |= inside & (np.abs(measured - z) <= tolerance * z)
    return (seen & (depth.ravel() > 0)).reshape(K.height, K.width)
