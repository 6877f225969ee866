"""The second network of the learned perception model: a small CNN that names one object
from its image crop and its 3D size, and for the kinds that have a front, tells which way
it faces relative to the camera.

The segmenter (photoagent/perception/learned.py) finds what is an object and groups it in
3D; this network then looks at each object at the camera's full resolution, where a
mug's handle or a duck's bill is more than the few pixels the segmenter sees. Two trunks
read each crop: one names the object, the other tells its facing, apart so that learning
the facing of the few kinds with a front takes nothing from telling all kinds apart.

Inputs per crop: RGB [S, S, 3] uint8 and the object's visible pixels [S, S] bool (S =
CROP), and the size of the box of its seen surface: the longer horizontal side and the
height, in metres (the shorter side is left out: the views see the front of an object,
so its depth is what they measure worst). Outputs: probabilities over "no object" (a
patch of the support, where the segmenter's labels spilled past an object or onto its
shadow) and then `classes`; and probabilities over `FACING_BINS` bins of the facing minus
the azimuth from the object to the camera (bin b centred at b * 360 / FACING_BINS degrees;
0: it faces the camera), meaningful for `facing_classes` only. A distribution, not one
angle, as the facing of a crop is often in doubt between two (a person seen from behind or
from the front); the views' distributions then agree on the one that is right
(`world_facing`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from torch import Tensor, nn

from photoagent.errors import InputError
from photoagent.geometry import wrap_angle
from photoagent.perception.learned import read_card

CROP = 64
SIZE_FEATURES = 2
FACING_BINS = 36
BIN_CENTRES = np.arange(FACING_BINS) * 2 * math.pi / FACING_BINS  # radians
# A mirror turns relative facing r into -r: bin b into bin -b.
MIRRORED_BINS = (-np.arange(FACING_BINS)) % FACING_BINS
FACING_SPREAD = 2 * math.pi / FACING_BINS  # radians: the blur of one bin's facings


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


def _features(width: int) -> nn.Sequential:
    """Four strided conv blocks and global pooling: [B, 4, S, S] -> [B, 4 * width]."""
    layers: list[nn.Module] = []
    channels = [4, width, 2 * width, 3 * width, 4 * width]
    for c_in, c_out in zip(channels[:-1], channels[1:], strict=True):
        layers += [nn.Conv2d(c_in, c_out, 3, stride=2, padding=1), nn.BatchNorm2d(c_out),
                   nn.ReLU(inplace=True)]
    return nn.Sequential(*layers, nn.AdaptiveAvgPool2d(1), nn.Flatten())


class NameNet(nn.Module):
    """Names a crop. It also learns the facing's (cos, sin), a second task whose output
    nothing reads: trained without it, naming did worse on the scene files (labels 89.1%
    against 96.4%, a person called a shelf 8 times), at the same held-out accuracy."""

    def __init__(self, n_classes: int, width: int) -> None:
        super().__init__()
        self.features = _features(width)
        self.head = nn.Sequential(nn.Linear(4 * width + SIZE_FEATURES, 128), nn.ReLU(inplace=True))
        self.classify = nn.Linear(128, n_classes + 1)  # 0: no object
        self.facing = nn.Linear(128, 2)

    def forward(self, crops: Tensor, sizes: Tensor) -> tuple[Tensor, Tensor]:
        """crops [B, 4, S, S], sizes [B, 2] -> logits [B, C + 1], (cos, sin) [B, 2]."""
        h = self.head(torch.cat([self.features(crops), sizes], dim=1))
        return self.classify(h), self.facing(h)


class FacingNet(nn.Module):
    """The relative facing of a crop: logits [B, FACING_BINS]."""

    def __init__(self, width: int) -> None:
        super().__init__()
        self.features = _features(width)
        self.head = nn.Sequential(nn.Linear(4 * width + SIZE_FEATURES, 128), nn.ReLU(inplace=True),
                                  nn.Linear(128, FACING_BINS))

    def forward(self, crops: Tensor, sizes: Tensor) -> Tensor:
        return self.head(torch.cat([self.features(crops), sizes], dim=1))


class CropNet(nn.Module):
    """`names` (logits [B, C + 1], 0: no object) and `facing` (logits [B, FACING_BINS] of
    the relative facing), trained apart."""

    def __init__(self, n_classes: int, width: int = 32) -> None:
        super().__init__()
        self.names = NameNet(n_classes, width)
        self.facing = FacingNet(width)

    def forward(self, crops: Tensor, sizes: Tensor) -> tuple[Tensor, Tensor]:
        return self.names(crops, sizes)[0], self.facing(crops, sizes)


def facing_target(facing: Tensor) -> Tensor:
    """[N, FACING_BINS] the soft bin targets of relative facings [N] (radians): a von
    Mises blur of `FACING_SPREAD` around each, so near bins are near misses."""
    logits = torch.cos(torch.from_numpy(BIN_CENTRES).float()[None] - facing[:, None])
    return torch.softmax(logits / FACING_SPREAD**2, dim=1)


def world_facing(facing: np.ndarray, azimuths: np.ndarray, weights: np.ndarray) -> float:
    """The world yaw (radians) likeliest under the views' facing distributions
    `facing` [V, FACING_BINS] (relative to each view's camera, whose azimuth from the
    object is `azimuths` [V] radians), mixed with `weights` [V]. On a grid of 1 degree,
    each bin blurred by `FACING_SPREAD`: a mixture, so one view sure of a wrong facing
    cannot veto the others."""
    grid = np.deg2rad(np.arange(360.0))
    centres = BIN_CENTRES[None] + np.asarray(azimuths)[:, None]  # [V, F] world yaw
    kernel = np.exp((np.cos(grid[:, None, None] - centres[None]) - 1) / FACING_SPREAD**2)
    density = np.einsum("gvf,vf,v->g", kernel, facing, weights)
    return wrap_angle(float(grid[int(np.argmax(density))]))


@dataclass
class Prediction:
    probabilities: np.ndarray  # [N, C + 1]: no object, then Classifier.classes
    facing: np.ndarray  # [N, FACING_BINS]: the facing minus the azimuth to the camera


class Classifier:
    """The trained crop classifier as the detect stage uses it: `classifier.pt` beside
    `model.json`."""

    def __init__(self, net: CropNet, classes: list[str], facing_classes: list[str],
                 holders: list[str], temperature: float = 1.0) -> None:
        self.net = net.eval()
        self.classes = classes
        self.facing_classes = frozenset(facing_classes)
        self.holders = frozenset(holders)  # the kinds things rest on or in
        # the names' softmax temperature fitted on held-out crops (photoagent/training.py
        # calibrate): their probabilities then say how often the name is right
        self.temperature = temperature

    @classmethod
    def load(cls, folder: Path) -> Classifier:
        card, weights = read_card(folder, "classifier.pt")
        if "holders" not in card:
            raise InputError(f"{folder / 'model.json'}: no field 'holders' (the kinds things "
                             "rest on or in); retrain with `make train-perception`")
        if "calibration" not in card["classifier"]:
            raise InputError(f"{folder / 'model.json'}: no field 'classifier.calibration'; "
                             f"fit it: `python -m photoagent.training {folder} "
                             "--calibrate-only`")
        net = CropNet(len(card["classes"]), card["classifier"]["width"])
        net.load_state_dict(torch.load(weights, map_location="cpu", weights_only=True))
        return cls(net, card["classes"], card["facing_classes"], card["holders"],
                   card["classifier"]["calibration"]["temperature"])

    @torch.no_grad()
    def predict(self, rgb: np.ndarray, mask: np.ndarray, extent: np.ndarray) -> Prediction:
        """Crops [N, S, S, 3] uint8, masks [N, S, S] bool, box sizes [N, 3] m. Each crop
        is read as it is and mirrored (the mirror's facing bins turned back), and the two
        answers averaged: the network's errors on an object and on its mirror image
        differ, and their mean errs less."""
        n = len(rgb)
        crops = crop_tensor(np.concatenate([rgb, rgb[:, :, ::-1]]),
                            np.concatenate([mask, mask[:, :, ::-1]]))
        sizes = torch.from_numpy(size_features(np.concatenate([extent, extent])))
        names, facing = self.net(crops, sizes)
        probabilities = torch.softmax(names / self.temperature, dim=1).numpy()
        facing = torch.softmax(facing, dim=1).numpy()
        facing = (facing[:n] + facing[n:, MIRRORED_BINS]) / 2
        return Prediction((probabilities[:n] + probabilities[n:]) / 2, facing)
