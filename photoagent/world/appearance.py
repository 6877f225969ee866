"""Per-view exposure and white balance: an affine colour transform per training image,
`rgb' = A rgb + b` (A [3, 3], b [3]), learned with the Gaussians and applied to the
render before the loss, so that a photo taken brighter, warmer or at another time of day
does not pull the shared colours of the scene its way (the appearance embedding of
NeRF-W, Martin-Brualla et al. 2021, in its simplest, affine form).

One view, the anchor, keeps the identity: the scene's colours are those of that photo,
and the world model is rendered with no transform at all. A held-out view has no learned
transform; `fit_affine` fits one in closed form for the appearance-compensated PSNR.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import torch
from torch import Tensor

from photoagent.geometry import backproject, camera_center, project


class Appearance:
    """Affine colour transforms of `count` views, the `anchor` one fixed at identity."""

    def __init__(self, count: int, anchor: int):
        if not 0 <= anchor < count:
            raise ValueError(f"anchor view {anchor} is not one of {count} views")
        self.anchor = anchor
        # [3, 4] per view: A - I, then b; zeros are the identity. One tensor per view, so
        # Adam moves only the view that was rendered (a view without a gradient is skipped).
        self.deltas = [torch.zeros(3, 4, requires_grad=i != anchor) for i in range(count)]

    def parameters(self) -> list[Tensor]:
        return [d for i, d in enumerate(self.deltas) if i != self.anchor]

    def apply(self, rgb: Tensor, view: int) -> Tensor:
        """`rgb` [H, W, 3] rendered, as training view `view`'s camera saw it."""
        if view == self.anchor:
            return rgb
        d = self.deltas[view]
        return rgb + rgb @ d[:, :3].T + d[:, 3]

    def penalty(self, view: int) -> Tensor:
        """Mean square of the view's departure from identity (keeps the transforms from
        absorbing what the Gaussians should learn)."""
        return (self.deltas[view] ** 2).mean()

    def records(self) -> list[dict[str, Any]]:
        """Per view: `matrix` [3, 3] and `offset` [3], rounded for reconstruct.json."""
        out = []
        for d in self.deltas:
            m = d.detach().numpy().astype(float)
            out.append({"matrix": np.round(np.eye(3) + m[:, :3], 4).tolist(),
                        "offset": np.round(m[:, 3], 4).tolist()})
        return out


def fit_affine(predicted: Tensor, photo: Tensor) -> Tensor:
    """The affine colour transform [3, 4] (A | b) that best maps `predicted` [..., 3] to
    the captured `photo` [..., 3] in least squares."""
    x = predicted.reshape(-1, 3).double()
    X = torch.cat([x, torch.ones(len(x), 1, dtype=x.dtype)], dim=1)  # [N, 4]
    y = photo.reshape(-1, 3).double()
    # Normal equations with a tiny ridge: a flat-coloured view stays well posed.
    solution = torch.linalg.solve(X.T @ X + 1e-6 * torch.eye(4, dtype=x.dtype), X.T @ y)
    return solution.T.float()  # [3, 4]


def apply_affine(rgb: Tensor, transform: Tensor) -> Tensor:
    """`rgb` [..., 3] through `transform` [3, 4] (A | b)."""
    return rgb @ transform[:, :3].T + transform[:, 3]


def relative_gains(views: list[Any], cameras: list[Any]) -> list[np.ndarray]:
    """The log colour gains [3] between each RGB-D view (init.RGBDView) and its nearest
    other view, from the pixels both see of one surface: view i's pixels (a grid of some
    4,800, every pixel of a small image) back-projected by their depth into view j, kept
    where j's depth agrees within 2% and neither colour is dark or bright (clipped or
    noise-bound), and the median of log(rgb_i / rgb_j) per channel. A pair with fewer
    than 200 such pixels is left out. `cameras`: each view's intrinsics (geometry.Intrinsics)."""
    centres = np.array([camera_center(v.T_world_cam) for v in views])
    gains = []
    for i, (view, K) in enumerate(zip(views, cameras, strict=True)):
        distance = np.linalg.norm(centres - centres[i], axis=1)
        distance[i] = np.inf
        j = int(np.argmin(distance))
        other, K_j = views[j], cameras[j]
        step = max(1, int(math.sqrt(K.width * K.height / 4800)))
        v, u = np.mgrid[0:K.height:step, 0:K.width:step].reshape(2, -1)
        z = view.depth[v, u].astype(float)
        ok = z > 0
        world = backproject(np.stack([u[ok], v[ok]], 1).astype(float), z[ok],
                            view.T_world_cam, K)
        uv, zj = project(world, other.T_world_cam, K_j)
        pu, pv = np.round(uv[:, 0]).astype(int), np.round(uv[:, 1]).astype(int)
        inside = (zj > 0) & (pu >= 0) & (pu < K_j.width) & (pv >= 0) & (pv < K_j.height)
        pu, pv, zj = pu[inside], pv[inside], zj[inside]
        agree = np.abs(other.depth[pv, pu] - zj) < 0.02 * zj
        mine = view.rgb[v[ok][inside][agree], u[ok][inside][agree]] / 255.0
        theirs = other.rgb[pv[agree], pu[agree]] / 255.0
        usable = np.all((mine > 0.1) & (mine < 0.9) & (theirs > 0.1) & (theirs < 0.9), axis=1)
        if usable.sum() >= 200:
            gains.append(np.median(np.log(mine[usable] / theirs[usable]), axis=0))
    return gains
