"""Detected objects' silhouettes in the world model: which Gaussians belong to which
object, and what a view of the world model shows of each.

Membership: a Gaussian belongs to the smallest detected box that holds its mean (the cup
rather than the table whose box holds it too), unless it lies on a detected horizontal
support (within `SUPPORT_BAND_M` of the plane: the table's surface under the cup is in
the cup's box, and is not the cup). A group of objects is the union of its members.

A silhouette is measured as the judge measures a photo's (photoagent/sim/evaluate.py),
from renders rather than from the box's corners:
- the object rendered alone (only its Gaussians) on a canvas `PAD` wider than the frame on
  every side: its silhouette (alpha > 0.5), in the frame and beyond its edges (cut);
- its visible pixels: those of its silhouette where the whole world model's render is not
  nearer than the object by more than `HIDDEN_MARGIN_M` (something else in front);
- `center_uv` is the centre of the visible pixels' box, `span` the larger side of the
  silhouette's box in the frame, both normalised ((0, 0) top-left, (1, 1) bottom-right).

Rendering one object costs little: a few thousand Gaussians, composited only over the
window their splats reach.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import torch

from photoagent.geometry import Intrinsics, invert, transform_points
from photoagent.world.gaussians import Gaussians

Box = tuple[np.ndarray, np.ndarray]  # (low [3], high [3]) world
PAD = 0.5  # the alone render's canvas reaches this share of the frame beyond each edge
HIDDEN_MARGIN_M = 0.03  # nearer than the object by this much is in front of it
SUPPORT_BAND_M = 0.01  # Gaussians this near a support plane are the support's
SILHOUETTE_ALPHA = 0.5


@dataclass(frozen=True)
class Silhouette:
    """One object (or group) in one view; pixel counts at the render's resolution."""

    in_frame: int  # silhouette pixels inside the frame (nothing in front counted)
    beyond: int  # silhouette pixels past the frame's edges, on the padded canvas
    visible: int  # in-frame silhouette pixels that nothing else hides
    behind: float  # share of its Gaussians behind the camera (never rendered)
    box_uv: tuple[float, float, float, float] | None  # the in-frame silhouette's box
    visible_box_uv: tuple[float, float, float, float] | None  # the visible pixels' box

    @property
    def cut(self) -> float:
        """Share of the silhouette outside the frame (the part behind the camera too)."""
        total = self.in_frame + self.beyond
        return max(self.behind, self.beyond / total if total else 0.0)

    @property
    def hidden(self) -> float:
        """Share of the in-frame silhouette that other things hide."""
        return 1.0 - self.visible / self.in_frame if self.in_frame else 0.0

    @property
    def span(self) -> float:
        b = self.box_uv
        return 0.0 if b is None else max(b[2] - b[0], b[3] - b[1])

    @property
    def center_uv(self) -> tuple[float, float] | None:
        """The visible pixels' box centre, else the silhouette's; None when the frame
        shows none of it."""
        b = self.visible_box_uv or self.box_uv
        return None if b is None else ((b[0] + b[2]) / 2, (b[1] + b[3]) / 2)


class ObjectSilhouettes:
    """The Gaussians of each detected object (by id), and their silhouettes in a view."""

    def __init__(self, gaussians: Gaussians, members: dict[str, torch.Tensor]):
        self.gaussians = gaussians
        self.members = {name: idx for name, idx in members.items() if len(idx)}

    @classmethod
    def from_boxes(cls, gaussians: Gaussians, boxes: dict[str, Box],
                   groups: dict[str, list[str]] | None = None,
                   support_heights: list[float] = ()) -> ObjectSilhouettes:
        """Members by box (the smallest holding a Gaussian's mean wins); `groups`: ids
        whose members become the union of the listed objects' (a group framed as one,
        named after one of its members)."""
        means = gaussians.means.detach().numpy().astype(np.float64)
        owner = np.full(len(means), -1)
        best_volume = np.full(len(means), np.inf)
        singles = list(boxes)
        for k, name in enumerate(singles):
            low, high = boxes[name]
            volume = float(np.prod(np.maximum(np.subtract(high, low), 1e-6)))
            inside = np.all((means >= low) & (means <= high), axis=1) & (volume < best_volume)
            owner[inside], best_volume[inside] = k, volume
        on_support = np.zeros(len(means), bool)
        for height in support_heights:
            on_support |= np.abs(means[:, 2] - height) < SUPPORT_BAND_M
        owner[on_support] = -1
        members = {name: torch.from_numpy(np.flatnonzero(owner == k))
                   for k, name in enumerate(singles)}
        alone = dict(members)
        for name, parts in (groups or {}).items():
            members[name] = torch.cat([alone[p] for p in parts if p in alone]
                                      or [torch.zeros(0, dtype=torch.long)])
        return cls(gaussians, members)

    def has(self, name: str) -> bool:
        return name in self.members

    def measure(self, names: list[str], T_world_cam: np.ndarray, K: Intrinsics,
                scene_depth: np.ndarray, scene_alpha: np.ndarray) -> Silhouette:
        """The silhouette of the objects `names` together (an anchor with what rests on
        it) from `T_world_cam`, against the whole model's render (`scene_depth`,
        `scene_alpha` [H, W] at K's resolution)."""
        from photoagent.world.rasterize import composite, project

        idx = torch.cat([self.members[n] for n in names if n in self.members])
        part = self.gaussians.subset(idx)
        pad_x, pad_y = round(PAD * K.width), round(PAD * K.height)
        canvas = Intrinsics(K.width + 2 * pad_x, K.height + 2 * pad_y, K.fx, K.fy,
                            K.cx + pad_x, K.cy + pad_y)
        alpha = np.zeros((canvas.height, canvas.width), np.float32)
        depth = np.zeros_like(alpha)
        with torch.no_grad():
            pg = project(part, T_world_cam, canvas)
            on = pg.radius > 0
            if on.any():  # composite only the window the object's splats reach
                low = (pg.mean2d[on] - pg.radius[on, None]).min(0).values.floor()
                high = (pg.mean2d[on] + pg.radius[on, None]).max(0).values.ceil() + 1
                x0, y0 = (int(v) for v in low.clamp_min(0))
                x1 = int(min(float(high[0]), canvas.width))
                y1 = int(min(float(high[1]), canvas.height))
                if x1 > x0 and y1 > y0:
                    window = replace(pg, mean2d=pg.mean2d - torch.tensor([x0, y0],
                                                                         dtype=torch.float32))
                    out = composite(window, x1 - x0, y1 - y0, torch.zeros(3))
                    alpha[y0:y1, x0:x1] = out.alpha.numpy()
                    depth[y0:y1, x0:x1] = out.depth.numpy()
        mask = alpha > SILHOUETTE_ALPHA
        frame = (slice(pad_y, pad_y + K.height), slice(pad_x, pad_x + K.width))
        inside, own_depth = mask[frame], depth[frame]
        nearer = (scene_alpha > SILHOUETTE_ALPHA) & (scene_depth < own_depth - HIDDEN_MARGIN_M)
        shown = inside & ~nearer
        z = transform_points(invert(T_world_cam), part.means.numpy().astype(np.float64))[:, 2]
        return Silhouette(
            in_frame=int(inside.sum()), beyond=int(mask.sum() - inside.sum()),
            visible=int(shown.sum()), behind=float(np.mean(z <= 0)) if len(z) else 0.0,
            box_uv=_box_uv(inside), visible_box_uv=_box_uv(shown))


def _box_uv(mask: np.ndarray) -> tuple[float, float, float, float] | None:
    """The normalised box of `mask`'s pixels (their outer edges), None without any."""
    if not mask.any():
        return None
    v, u = np.nonzero(mask)
    h, w = mask.shape
    return (float(u.min()) / w, float(v.min()) / h, float(u.max() + 1) / w,
            float(v.max() + 1) / h)
