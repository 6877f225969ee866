"""The second network of the learned perception model: a small CNN that names one object
from its image crop and its 3D size, and for the kinds that have a front, tells which way
it faces relative to the camera.

The segmenter (photoagent/perception/learned.py) finds what is an object and groups it in
3D; this network then looks at each object at the camera's full resolution, where a
mug's handle or a duck's bill is more than the few pixels the segmenter sees.

Inputs per crop: RGB [S, S, 3] uint8 and the object's visible pixels [S, S] bool (S =
CROP), and the size of the box of its seen surface: the longer horizontal side and the
height, in metres (the shorter side is left out: the views see the front of an object,
so its depth is what they measure worst). Outputs: probabilities over "no object" (a
patch of the support, where the segmenter's labels spilled past an object or onto its
shadow) and then `classes`, and the facing (radians) minus the azimuth from the object to
the camera, meaningful for `facing_classes` only.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from torch import Tensor, nn

from photoagent.perception.learned import read_card

CROP = 64
SIZE_FEATURES = 2


def size_features(extent: np.ndarray) -> np.ndarray:
    """[N, 2] log (longer horizontal side, height) of box sizes [N, 3] (world x, y, z;
    metres): independent of the object's yaw."""
    extent = np.maximum(np.asarray(extent, dtype=np.float32).reshape(-1, 3), 1e-3)
    return np.log(np.stack([extent[:, :2].max(1), extent[:, 2]], 1)).astype(np.float32)


def crop_tensor(rgb: np.ndarray, mask: np.ndarray) -> Tensor:
    """[N, 4, S, S] float: RGB in [0, 1] and the mask, from [N, S, S, 3] and [N, S, S]."""
    rgb_t = torch.from_numpy(np.ascontiguousarray(rgb)).float().div(255).permute(0, 3, 1, 2)
    return torch.cat([rgb_t, torch.from_numpy(np.ascontiguousarray(mask)).float()[:, None]],
                     dim=1)


class CropNet(nn.Module):
    """Four strided conv blocks, global pooling, the size features, then two heads."""

    def __init__(self, n_classes: int, width: int = 32) -> None:
        super().__init__()
        layers: list[nn.Module] = []
        channels = [4, width, 2 * width, 3 * width, 4 * width]
        for c_in, c_out in zip(channels[:-1], channels[1:], strict=True):
            layers += [nn.Conv2d(c_in, c_out, 3, stride=2, padding=1), nn.BatchNorm2d(c_out),
                       nn.ReLU(inplace=True)]
        self.features = nn.Sequential(*layers, nn.AdaptiveAvgPool2d(1), nn.Flatten())
        self.head = nn.Sequential(nn.Linear(channels[-1] + SIZE_FEATURES, 128),
                                  nn.ReLU(inplace=True))
        self.classify = nn.Linear(128, n_classes + 1)  # 0: no object
        self.facing = nn.Linear(128, 2)  # (cos, sin) of the relative facing

    def forward(self, crops: Tensor, sizes: Tensor) -> tuple[Tensor, Tensor]:
        """crops [B, 4, S, S], sizes [B, 2] -> logits [B, C + 1] (0: no object), facing [B, 2]
        (unnormalised)."""
        h = self.head(torch.cat([self.features(crops), sizes], dim=1))
        return self.classify(h), self.facing(h)


@dataclass
class Prediction:
    probabilities: np.ndarray  # [N, C + 1]: no object, then Classifier.classes
    facing_rel: np.ndarray  # [N] radians, the facing minus the azimuth to the camera
    # [N] in [0, 1]: the length of the predicted (cos, sin), trained toward the mean of
    # the facings a crop could show, so short where the crop leaves the facing in doubt
    facing_certainty: np.ndarray


class Classifier:
    """The trained crop classifier as the detect stage uses it: `classifier.pt` beside
    `model.json`."""

    def __init__(self, net: CropNet, classes: list[str], facing_classes: list[str]) -> None:
        self.net = net.eval()
        self.classes = classes
        self.facing_classes = frozenset(facing_classes)

    @classmethod
    def load(cls, folder: Path) -> Classifier:
        card, weights = read_card(folder, "classifier.pt")
        net = CropNet(len(card["classes"]), card["classifier"]["width"])
        net.load_state_dict(torch.load(weights, map_location="cpu", weights_only=True))
        return cls(net, card["classes"], card["facing_classes"])

    @torch.no_grad()
    def predict(self, rgb: np.ndarray, mask: np.ndarray, extent: np.ndarray) -> Prediction:
        """Crops [N, S, S, 3] uint8, masks [N, S, S] bool, box sizes [N, 3] m. Each crop
        is read as it is and mirrored (the mirror's facing turned back), and the two
        answers averaged: the network's errors on an object and on its mirror image
        differ, and their mean errs less."""
        n = len(rgb)
        crops = crop_tensor(np.concatenate([rgb, rgb[:, :, ::-1]]),
                            np.concatenate([mask, mask[:, :, ::-1]]))
        sizes = torch.from_numpy(size_features(np.concatenate([extent, extent])))
        logits, facing = self.net(crops, sizes)
        probabilities = torch.softmax(logits, dim=1)
        cos = (facing[:n, 0] + facing[n:, 0]) / 2
        sin = (facing[:n, 1] - facing[n:, 1]) / 2  # a mirror negates the relative facing
        return Prediction(((probabilities[:n] + probabilities[n:]) / 2).numpy(),
                          torch.atan2(sin, cos).numpy(),
                          torch.hypot(cos, sin).clamp(max=1.0).numpy())
