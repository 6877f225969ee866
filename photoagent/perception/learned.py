"""The learned perception model of the embedded world: a small CNN that names an object
from its image crop and its 3D size, and for the kinds that have a front, tells which
way it faces relative to the camera.

It classifies what geometry already found (the clusters of photoagent/perception/
geometric.py, each projected into the views), so detection stays geometric and the model
only answers "what is this, and which way does it face". Trained on renders of random
layouts (photoagent/sim/synthetic.py, photoagent/training.py), never on data/scenes.

Inputs per crop: RGB [S, S, 3] uint8 and the object's visible pixels [S, S] bool (S = 64),
and the size of the box of its seen surface: the longer horizontal side and the height,
in metres (the shorter side is left out: the views see the front of an object, so its
depth is what they measure worst). Outputs: class
probabilities over `classes`, and the facing (radians) minus the azimuth from the object
to the camera, meaningful for `facing_classes` only.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from torch import Tensor, nn

from photoagent.errors import InputError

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
    return torch.cat([rgb_t, torch.from_numpy(mask).float()[:, None]], dim=1)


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
        self.classify = nn.Linear(128, n_classes)
        self.facing = nn.Linear(128, 2)  # (cos, sin) of the relative facing

    def forward(self, crops: Tensor, sizes: Tensor) -> tuple[Tensor, Tensor]:
        """crops [B, 4, S, S], sizes [B, 2] -> logits [B, C], facing [B, 2] (unnormalised)."""
        h = self.head(torch.cat([self.features(crops), sizes], dim=1))
        return self.classify(h), self.facing(h)


@dataclass
class Prediction:
    probabilities: np.ndarray  # [N, C] over Classifier.classes
    facing_rel: np.ndarray  # [N] radians, the facing minus the azimuth to the camera


class Classifier:
    """The trained model as the detect stage uses it: `model.pt` (weights) beside
    `model.json` (classes, the kinds with a front, training record)."""

    def __init__(self, net: CropNet, classes: list[str], facing_classes: list[str],
                 card: dict) -> None:
        self.net = net.eval()
        self.classes = classes
        self.facing_classes = frozenset(facing_classes)
        self.card = card

    @classmethod
    def load(cls, folder: Path) -> Classifier:
        card_path, weights = folder / "model.json", folder / "model.pt"
        if not card_path.exists() or not weights.exists():
            raise InputError(f"{folder}: no trained perception model (model.json and "
                             "model.pt); train one with `make train-perception`")
        card = json.loads(card_path.read_text())
        net = CropNet(len(card["classes"]), card["width"])
        net.load_state_dict(torch.load(weights, map_location="cpu", weights_only=True))
        return cls(net, card["classes"], card["facing_classes"], card)

    @torch.no_grad()
    def predict(self, rgb: np.ndarray, mask: np.ndarray, extent: np.ndarray) -> Prediction:
        """Crops [N, S, S, 3] uint8, masks [N, S, S] bool, box sizes [N, 3] m."""
        logits, facing = self.net(crop_tensor(rgb, mask),
                                  torch.from_numpy(size_features(extent)))
        return Prediction(torch.softmax(logits, dim=1).numpy(),
                          torch.atan2(facing[:, 1], facing[:, 0]).numpy())


def circular_mean(angles: np.ndarray, weights: np.ndarray) -> float:
    """The weighted mean direction of angles (radians)."""
    return math.atan2(float(np.sum(weights * np.sin(angles))),
                      float(np.sum(weights * np.cos(angles))))
