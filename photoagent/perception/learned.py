"""The segmenter of the learned perception model of the embedded world: a small fully
convolutional network that labels every pixel of a view with the kind of object it shows
(or background).

It finds the objects where the geometric clusters fail (RANSAC takes a truck's flat top
for a plane, DBSCAN cuts a person in pieces): its labels, fused over the views
(photoagent/perception/fuse.py), say which surfaces belong to some object. Its kinds are
weak on small things, so fusion uses them only as object-or-background, and the crop
classifier (photoagent/perception/crop_classifier.py) names the objects and tells their
facing. Trained on renders of random layouts
(photoagent/sim/synthetic.py, photoagent/training.py), never on data/scenes.

Inputs per view, at `NET_SIZE` whatever the camera's resolution (the field of view stays):
RGB in [0, 1], the height of each pixel's surface above the support the objects stand on
(metres, from depth and the camera pose: the scale cue that tells a can from a bucket and
a doll from a person) and the inverse depth. Outputs at half that size: logits over
background + `classes`.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import torch
from torch import Tensor, nn

from photoagent.errors import InputError
from photoagent.geometry import Intrinsics, backproject

NET_SIZE = (160, 120)  # (width, height) the network sees
OUT_STRIDE = 2  # its outputs are at NET_SIZE / OUT_STRIDE
CHANNELS = 5  # RGB, height above the support, inverse depth
HEIGHT_RANGE = (-0.5, 2.5)  # m: heights are clipped to this
MAX_INVERSE_DEPTH = 5.0  # 1/m: nearer than 20 cm is clipped


def at_cell_centres(image: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    """The pixels of `image` [H, W, ...] at the centres of a (width, height) grid `size`
    over it: a resize that never mixes values across an object's edge."""
    w, h = size
    u = ((np.arange(w) + 0.5) * image.shape[1] / w).astype(int)
    v = ((np.arange(h) + 0.5) * image.shape[0] / h).astype(int)
    return image[v[:, None], u[None, :]]


def net_inputs(rgb: np.ndarray, depth: np.ndarray, T_world_cam: np.ndarray, K: Intrinsics,
               support_z: float) -> np.ndarray:
    """[CHANNELS, h, w] float32 at NET_SIZE from one view: RGB [H, W, 3] uint8, depth
    [H, W] m along the optical axis (0 or inf where unknown), T_world_cam [4, 4] (world z
    up), the world height of the support's top."""
    w, h = NET_SIZE
    small = cv2.resize(rgb, (w, h), interpolation=cv2.INTER_AREA).astype(np.float32) / 255
    # averaged depth would invent surfaces between an object and what lies behind it
    z = at_cell_centres(depth, NET_SIZE).astype(np.float64)
    uu, vv = np.meshgrid((np.arange(w) + 0.5) * K.width / w, (np.arange(h) + 0.5) * K.height / h)
    valid = np.isfinite(z) & (z > 0)
    height = np.zeros((h, w))
    points = backproject(np.stack([uu[valid], vv[valid]], 1), z[valid], T_world_cam, K)
    height[valid] = np.clip(points[:, 2] - support_z, *HEIGHT_RANGE)
    inverse = np.zeros((h, w))
    inverse[valid] = np.minimum(1.0 / z[valid], MAX_INVERSE_DEPTH)
    return np.concatenate([small.transpose(2, 0, 1), height[None], inverse[None] / 2]
                          ).astype(np.float32)


def _block(c_in: int, c_out: int, stride: int = 1, dilation: int = 1) -> nn.Sequential:
    return nn.Sequential(nn.Conv2d(c_in, c_out, 3, stride, padding=dilation, dilation=dilation,
                                   bias=False), nn.BatchNorm2d(c_out), nn.ReLU(inplace=True))


class SegNet(nn.Module):
    """A small U-Net: four stride-2 stages down to 1/16, dilated context at the bottom,
    three upsampling stages with skips back to 1/2."""

    def __init__(self, n_classes: int, width: int = 24) -> None:
        super().__init__()
        c1, c2, c3, c4 = width, 2 * width, 3 * width, 4 * width
        self.down1 = nn.Sequential(_block(CHANNELS, c1, 2), _block(c1, c1))
        self.down2 = nn.Sequential(_block(c1, c2, 2), _block(c2, c2))
        self.down3 = nn.Sequential(_block(c2, c3, 2), _block(c3, c3))
        self.down4 = nn.Sequential(_block(c3, c4, 2), _block(c4, c4, dilation=2),
                                   _block(c4, c4, dilation=4))
        self.up3 = _block(c4 + c3, c3)
        self.up2 = _block(c3 + c2, c2)
        self.up1 = _block(c2 + c1, c1)
        self.classify = nn.Conv2d(c1, n_classes + 1, 1)  # channel 0: background

    @staticmethod
    def _up(x: Tensor, skip: Tensor) -> Tensor:
        x = nn.functional.interpolate(x, size=skip.shape[-2:], mode="bilinear",
                                      align_corners=False)
        return torch.cat([x, skip], dim=1)

    def forward(self, x: Tensor) -> Tensor:
        """x [B, CHANNELS, h, w] -> logits [B, C + 1, h/2, w/2]."""
        d1 = self.down1(x)
        d2 = self.down2(d1)
        d3 = self.down3(d2)
        d4 = self.down4(d3)
        u = self.up1(self._up(self.up2(self._up(self.up3(self._up(d4, d3)), d2)), d1))
        return self.classify(u)


@dataclass
class Segmentation:
    """One view's per-pixel answer, at NET_SIZE / OUT_STRIDE."""

    probabilities: np.ndarray  # [C + 1, h, w]; channel 0 background, then Segmenter.classes


MODEL = "SegNet+CropNet v3"  # model.json's `model`: the two networks this code reads


def read_card(folder: Path, weights: str) -> tuple[dict, Path]:
    """The model card `folder`/model.json and the path of its `weights` file, checked."""
    card_path = folder / "model.json"
    if not card_path.exists() or not (folder / weights).exists():
        raise InputError(f"{folder}: no trained perception model (model.json and {weights}); "
                         "train one with `make train-perception`")
    card = json.loads(card_path.read_text())
    if card.get("model") != MODEL:
        raise InputError(f"{card_path}: field 'model' is {card.get('model')!r}, expected "
                         f"{MODEL!r}; retrain with `make train-perception`")
    return card, folder / weights


class Segmenter:
    """The trained segmenter as the detect stage uses it: `segmenter.pt` (weights) beside
    `model.json` (classes, training record)."""

    def __init__(self, net: SegNet, classes: list[str]) -> None:
        self.net = net.eval()
        self.classes = classes

    @classmethod
    def load(cls, folder: Path) -> Segmenter:
        card, weights = read_card(folder, "segmenter.pt")
        net = SegNet(len(card["classes"]), card["segmenter"]["width"])
        net.load_state_dict(torch.load(weights, map_location="cpu", weights_only=True))
        return cls(net, card["classes"])

    @torch.no_grad()
    def segment(self, inputs: np.ndarray) -> Segmentation:
        """`net_inputs` of one view -> its Segmentation."""
        logits = self.net(torch.from_numpy(inputs)[None])
        return Segmentation(torch.softmax(logits[0], dim=0).numpy())

