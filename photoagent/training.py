"""Train the perception model, the segmenter (photoagent/perception/learned.py) and the
crop classifier (photoagent/perception/crop_classifier.py), on renders of random layouts
of the embedded world (photoagent/sim/synthetic.py), from a fixed seed, on the CPU:
`make train-perception` or `python -m photoagent.training OUT`.

Writes OUT/segmenter.pt and OUT/classifier.pt (weights), OUT/model.json (the model card:
classes, data, seed, training time, accuracy on held-out layouts) and OUT/README.md (the
same card in words).
Layouts are split by index: the last `val_share` of them are never trained on and give
the card's accuracy. The scene files of data/scenes are not used at all;
tests/benchmarks/bench_perception.py measures on them.
"""

from __future__ import annotations

import argparse
import io
import json
import math
import multiprocessing
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from torch import nn

from photoagent.geometry import Intrinsics
from photoagent.perception.crop_classifier import (
    BIN_CENTRES,
    CROP,
    CropNet,
    FacingNet,
    NameNet,
    crop_tensor,
    facing_target,
    size_features,
)
from photoagent.perception.learned import (
    MODEL,
    NET_SIZE,
    OUT_STRIDE,
    SegNet,
    at_cell_centres,
    net_inputs,
)
from photoagent.perception.model_card import model_card
from photoagent.progress import progress_bar
from photoagent.rundir import atomic_write_bytes, atomic_write_text
from photoagent.sim.synthetic import (
    FACING_KINDS,
    HOLDER_KINDS,
    KIND_NAMES,
    Sample,
    frames,
    random_layout,
    samples,
    support_samples,
)

OUT_SIZE = (NET_SIZE[0] // OUT_STRIDE, NET_SIZE[1] // OUT_STRIDE)
SEGMENTER_WIDTH = 24
CLASSIFIER_WIDTH = 32
# The chance that a small thing of a naming layout rests on a thing that holds things
# (where the layout has one):
# people put a bin on a cleaning robot, a box on a robot dog, a teddy on a book, and a
# model that never saw one object on another takes the pair for one thing.
NAMING_REST_SHARE = 0.25
FACING_LAYOUTS = 100_000  # the first index of the facing layouts


@dataclass
class Data:
    inputs: np.ndarray  # [N, CHANNELS, h, w] float16 net inputs
    labels: np.ndarray  # [N, h/2, w/2] uint8: 0 background, 1 + KIND_NAMES index


@dataclass
class Crops:
    rgb: np.ndarray  # [M, S, S, 3] uint8
    mask: np.ndarray  # [M, S, S] bool
    size: np.ndarray  # [M, 2] size features
    label: np.ndarray  # [M] 0 no object (a patch of the support), 1 + KIND_NAMES index
    facing: np.ndarray  # [M] radians relative to the camera; nan where the kind has none


def _layout(job: tuple[int, int, int, tuple[int, int]]) -> tuple[list, list[Sample]]:
    """The segmenter's inputs and targets of every view of one layout, and the crops of
    its objects and of patches of its support (a worker's job)."""
    seed, index, views, image_size = job
    torch.set_num_threads(1)
    intrinsics = Intrinsics.from_fov(*image_size, 42.0)
    rng = np.random.default_rng([seed, index])
    rows, crops = [], []
    # facing layouts (FACING_LAYOUTS onward): the kinds with a front, half of the small
    # things resting on what holds things
    layout = (random_layout(rng, index, rest_share=0.5, fronted_only=True)
              if index >= FACING_LAYOUTS else random_layout(rng, index, NAMING_REST_SHARE))
    for f in frames(layout, intrinsics, views, rng):
        rows.append((net_inputs(f.rgb, f.depth, f.T_world_cam, intrinsics,
                                f.support_z + rng.normal(0, 0.01)).astype(np.float16),
                     at_cell_centres(f.labels, OUT_SIZE).astype(np.uint8)))
        crops += samples(f, intrinsics, CROP)
        crops += support_samples(f, intrinsics, CROP, rng)
    return rows, crops


def generate(layouts: range, views: int, seed: int, image_size: tuple[int, int],
             workers: int = 2) -> tuple[Data, Crops]:
    """The views and crops of the layouts `layouts` (indices; each layout is drawn from
    its own seed, so a layout is the same whichever range or worker renders it)."""
    jobs = [(seed, index, views, image_size) for index in layouts]
    rows: list[tuple[np.ndarray, ...]] = []
    crops: list[Sample] = []
    with (multiprocessing.get_context("spawn").Pool(workers) as pool,
          progress_bar("render layouts", len(jobs)) as advance):
        for layout_rows, layout_crops in pool.imap(_layout, jobs):
            rows += layout_rows
            crops += layout_crops
            advance()
    inputs, labels = (np.stack(column) for column in zip(*rows, strict=True))
    return Data(inputs, labels), Crops(
        np.stack([c.rgb for c in crops]), np.stack([c.mask for c in crops]),
        size_features(np.stack([c.extent for c in crops])),
        np.array([c.kind for c in crops]), np.array([c.facing_rel for c in crops],
                                                        np.float32))


def _view_batch(data: Data, index: np.ndarray, rng: np.random.Generator | None):
    """Tensors of one batch; with `rng`, a random half is mirrored and the brightness of
    each view is scaled."""
    inputs = data.inputs[index].astype(np.float32)
    labels = data.labels[index].astype(np.int64)
    if rng is not None:
        flip = rng.random(len(index)) < 0.5
        inputs[flip], labels[flip] = inputs[flip, :, :, ::-1], labels[flip, :, ::-1]
        inputs[:, :3] = np.clip(inputs[:, :3] * rng.uniform(0.75, 1.25, (len(index), 1, 1, 1)),
                                0, 1)
    return torch.from_numpy(inputs), torch.from_numpy(labels)


def _crop_batch(data: Crops, index: np.ndarray, rng: np.random.Generator | None):
    """Tensors of one batch of crops; with `rng`, a random half is mirrored and most masks
    are grown by a few pixels, as the fused masks of photoagent/perception/fuse.py take in
    some of what the object stands on."""
    import cv2

    rgb, mask, facing = data.rgb[index], data.mask[index], data.facing[index].copy()
    if rng is not None:
        flip = rng.random(len(index)) < 0.5
        rgb, mask = rgb.copy(), mask.copy()
        rgb[flip], mask[flip] = rgb[flip, :, ::-1], mask[flip, :, ::-1]
        facing[flip] = -facing[flip]  # a mirror turns a face to the camera's other side
        for n, grow in enumerate(rng.integers(0, 5, len(index))):
            if grow:
                kernel = np.ones((2 * grow + 1, 2 * grow + 1), np.uint8)
                mask[n] = cv2.dilate(mask[n].astype(np.uint8), kernel).astype(bool)
    return (crop_tensor(rgb, mask), torch.from_numpy(data.size[index]),
            torch.from_numpy(data.label[index]), torch.from_numpy(facing))


def _segmenter_loss(net: SegNet, batch, class_weights: torch.Tensor) -> torch.Tensor:
    inputs, labels = batch
    return nn.functional.cross_entropy(net(inputs), labels, weight=class_weights)


def _names_loss(net: NameNet, batch) -> torch.Tensor:
    """Cross-entropy of the names, plus the MSE of the (cos, sin) of the facing where the
    kind has one (NameNet's second task)."""
    crops, sizes, labels, facing = batch
    logits, direction = net(crops, sizes)
    loss = nn.functional.cross_entropy(logits, labels, label_smoothing=0.05)
    has = ~torch.isnan(facing)
    if has.any():
        target = torch.stack([torch.cos(facing[has]), torch.sin(facing[has])], 1)
        loss = loss + nn.functional.mse_loss(direction[has], target)
    return loss


def _facing_loss(net: FacingNet, batch) -> torch.Tensor:
    """Cross-entropy against the soft bins of the true relative facing (every crop of the
    batch is of a kind with a front)."""
    crops, sizes, _, facing = batch
    return -(facing_target(facing) * torch.log_softmax(net(crops, sizes), dim=1)).sum(1).mean()


def _fit(net: nn.Module, epochs: int, n: int, batch_size: int, loss_of, rng, name: str
         ) -> None:
    """AdamW with a one-cycle schedule over `epochs` passes of `n` samples;
    `loss_of(indices)` gives a batch's loss."""
    optimiser = torch.optim.AdamW(net.parameters(), lr=3e-3, weight_decay=1e-4)
    batches = math.ceil(n / batch_size)
    schedule = torch.optim.lr_scheduler.OneCycleLR(optimiser, 3e-3, total_steps=epochs * batches)
    with progress_bar(name, epochs * batches) as advance:
        for _ in range(epochs):
            net.train()
            order = rng.permutation(n)
            for b in range(batches):
                loss = loss_of(order[b * batch_size:(b + 1) * batch_size])
                optimiser.zero_grad()
                loss.backward()
                optimiser.step()
                schedule.step()
                advance()


def evaluate_segmenter(net: SegNet, data: Data, min_pixels: int = 20) -> dict[str, float]:
    """Per (view, kind seen in it by at least `min_pixels` output pixels): is the
    majority of its pixels given that kind, and is most of it taken for background
    (missed)."""
    net.eval()
    correct, missed, total = 0, 0, 0
    with torch.no_grad():
        for start in range(0, len(data.labels), 16):
            index = np.arange(start, min(start + 16, len(data.labels)))
            inputs, labels = _view_batch(data, index, None)
            guess = net(inputs).argmax(1)
            for b in range(len(index)):
                for kind in labels[b].unique().tolist():
                    pixels = labels[b] == kind
                    if kind == 0 or int(pixels.sum()) < min_pixels:
                        continue
                    total += 1
                    votes = torch.bincount(guess[b][pixels], minlength=len(KIND_NAMES) + 1)
                    missed += int(votes[0] * 2 > pixels.sum())
                    votes[0] = 0
                    correct += int(votes.argmax() == kind)
    return {"label_accuracy": round(correct / max(total, 1), 4),
            "missed": round(missed / max(total, 1), 4), "objects": total}


def evaluate_classifier(net: CropNet, data: Crops) -> dict[str, float]:
    """On the objects' crops: label accuracy, the share called no object, and the median
    / 90th percentile facing error (deg) where the true kind has a front; on the support
    patches: the share called no object."""
    net.eval()
    guesses, errors = [], []
    with torch.no_grad():
        for start in range(0, len(data.label), 256):
            index = np.arange(start, min(start + 256, len(data.label)))
            crops, sizes, labels, facing = _crop_batch(data, index, None)
            logits, pred = net(crops, sizes)
            guesses.append(logits.argmax(1).numpy())
            has = ~torch.isnan(facing)
            angle = torch.from_numpy(BIN_CENTRES).float()[pred[has].argmax(1)]
            diff = torch.remainder(angle - facing[has] + math.pi, 2 * math.pi) - math.pi
            errors += torch.rad2deg(diff.abs()).tolist()
    guess = np.concatenate(guesses)
    objects, patches = data.label > 0, data.label == 0
    return {"label_accuracy": round(float(np.mean(guess[objects] == data.label[objects])), 4),
            "objects_called_none": round(float(np.mean(guess[objects] == 0)), 4),
            "patches_called_none": round(float(np.mean(guess[patches] == 0)), 4),
            "facing_median_deg": round(float(np.median(errors)), 2) if errors else None,
            "facing_p90_deg": round(float(np.percentile(errors, 90)), 2) if errors else None,
            "crops": int(objects.sum()), "patches": int(patches.sum())}


TEMPERATURES = np.exp(np.linspace(math.log(0.25), math.log(4.0), 49))


def calibrate(net: CropNet, data: Crops) -> dict[str, float]:
    """The temperature T of the names' softmax (crop_classifier.Classifier.predict:
    softmax(logits / T), averaged with the mirror image's) that gives the held-out crops
    (`data`) the least negative log-likelihood, and the expected calibration error (10
    bins of the top probability: |accuracy - mean probability|, weighted by the bin's
    share) at T = 1 and at T."""
    net.eval()
    logits = []
    with torch.no_grad():
        for start in range(0, len(data.label), 256):
            index = np.arange(start, min(start + 256, len(data.label)))
            crops, sizes, _, _ = _crop_batch(data, index, None)
            logits.append(torch.stack([net.names(crops, sizes)[0],
                                       net.names(crops.flip(3), sizes)[0]]).numpy())
    both = np.concatenate(logits, axis=1)  # [2, N, C + 1]

    def probabilities(t: float) -> np.ndarray:
        z = both / t
        e = np.exp(z - z.max(axis=2, keepdims=True))
        return (e / e.sum(axis=2, keepdims=True)).mean(axis=0)

    def nll(t: float) -> float:
        return float(-np.mean(np.log(probabilities(t)[np.arange(len(data.label)),
                                                      data.label] + 1e-12)))

    def ece(t: float) -> float:
        p = probabilities(t)
        top, right = p.max(1), p.argmax(1) == data.label
        bins = np.minimum((top * 10).astype(int), 9)
        return float(sum(np.mean(bins == b) * abs(right[bins == b].mean() - top[bins == b].mean())
                         for b in range(10) if np.any(bins == b)))

    best = min(TEMPERATURES, key=nll)
    return {"temperature": round(float(best), 4), "crops": int(len(data.label)),
            "ece_at_1": round(ece(1.0), 4), "ece": round(ece(best), 4)}


def train(out: Path, seed: int = 0, layouts: int = 1200, views: int = 4,
          segmenter_epochs: int = 10, classifier_epochs: int = 20, facing_epochs: int = 60,
          facing_layouts: int = 400, val_share: float = 0.1,
          image_size: tuple[int, int] = (320, 240), workers: int = 2) -> dict:
    """Generate, train both networks, evaluate on the held-out layouts, write the weights
    and the card."""
    t0 = time.perf_counter()
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    split = int(round(layouts * (1 - val_share)))
    views_train, crops_train = generate(range(split), views, seed, image_size, workers)
    views_val, crops_val = generate(range(split, layouts), views, seed, image_size, workers)
    _, crops_fronted = generate(range(FACING_LAYOUTS, FACING_LAYOUTS + facing_layouts), views,
                                seed, image_size, workers)
    seconds = {"generate": time.perf_counter() - t0}
    segmenter = SegNet(len(KIND_NAMES), SEGMENTER_WIDTH)
    # rare kinds count more, by the inverse square root of their share of the pixels
    share = np.bincount(views_train.labels.ravel(), minlength=len(KIND_NAMES) + 1) + 1.0
    weights = torch.from_numpy(np.minimum((share.max() / share) ** 0.5, 10.0)).float()
    _fit(segmenter, segmenter_epochs, len(views_train.labels), 16,
         lambda i: _segmenter_loss(segmenter, _view_batch(views_train, i, rng), weights), rng,
         "train segmenter")
    seconds["segmenter"] = time.perf_counter() - t0 - sum(seconds.values())
    classifier = CropNet(len(KIND_NAMES), CLASSIFIER_WIDTH)
    _fit(classifier.names, classifier_epochs, len(crops_train.label), 128,
         lambda i: _names_loss(classifier.names, _crop_batch(crops_train, i, rng)), rng,
         "train classifier")
    seconds["classifier"] = time.perf_counter() - t0 - sum(seconds.values())
    # the facing trunk sees only the crops of kinds with a front (of the naming layouts and
    # of the facing layouts), so more passes of them; its own generators, so that it is
    # the same whatever the other two networks consumed
    facing_crops = Crops(*(np.concatenate([getattr(crops_train, f), getattr(crops_fronted, f)])
                           for f in ("rgb", "mask", "size", "label", "facing")))
    fronted = np.flatnonzero(~np.isnan(facing_crops.facing))
    torch.manual_seed(seed + 1)
    classifier.facing = FacingNet(CLASSIFIER_WIDTH)
    facing_rng = np.random.default_rng(seed + 1)
    _fit(classifier.facing, facing_epochs, len(fronted), 128,
         lambda i: _facing_loss(classifier.facing, _crop_batch(facing_crops, fronted[i],
                                                               facing_rng)),
         facing_rng, "train facing")
    seconds["facing"] = time.perf_counter() - t0 - sum(seconds.values())
    card = {
        "model": MODEL, "net_size": list(NET_SIZE), "crop": CROP,
        "classes": list(KIND_NAMES), "facing_classes": sorted(FACING_KINDS),
        "holders": sorted(HOLDER_KINDS), "seed": seed,
        "data": {"generator": "photoagent/sim/synthetic.py", "layouts": layouts,
                 "views_per_layout": views, "image_size": list(image_size),
                 "train_views": len(views_train.labels),
                 "train_crops": len(crops_train.label),
                 "train_patches": int(np.sum(crops_train.label == 0)),
                 "held_out_layouts": layouts - split, "facing_layouts": facing_layouts,
                 "naming_rest_share": NAMING_REST_SHARE,
                 "scene_files_used": 0},
        "segmenter": {"width": SEGMENTER_WIDTH, "epochs": segmenter_epochs,
                      "parameters": sum(p.numel() for p in segmenter.parameters()),
                      "held_out": evaluate_segmenter(segmenter, views_val)},
        "classifier": {"width": CLASSIFIER_WIDTH, "epochs": classifier_epochs,
                       "facing_epochs": facing_epochs, "facing_crops": len(fronted),
                       "parameters": sum(p.numel() for p in classifier.parameters()),
                       "held_out": evaluate_classifier(classifier, crops_val),
                       "calibration": calibrate(classifier, crops_val)},
        "seconds": {**{k: round(v, 1) for k, v in seconds.items()},
                    "total": round(time.perf_counter() - t0, 1)},
    }
    out.mkdir(parents=True, exist_ok=True)
    for name, net in (("segmenter.pt", segmenter), ("classifier.pt", classifier)):
        buffer = io.BytesIO()
        torch.save(net.state_dict(), buffer)
        atomic_write_bytes(out / name, buffer.getvalue())
    atomic_write_text(out / "model.json", json.dumps(card, indent=2) + "\n")
    atomic_write_text(out / "README.md", model_card(card))
    return card


def recalibrate(folder: Path, workers: int = 2) -> dict[str, float]:
    """Fit the temperature of the trained model in `folder` on its own held-out layouts
    (rendered again from the card's seed: each layout is drawn from its own seed) and
    write it into its card; the weights are not touched."""
    from photoagent.perception.learned import read_card

    card, weights = read_card(folder, "classifier.pt")
    data = card["data"]
    net = CropNet(len(card["classes"]), card["classifier"]["width"])
    net.load_state_dict(torch.load(weights, map_location="cpu", weights_only=True))
    first = data["layouts"] - data["held_out_layouts"]
    _, crops = generate(range(first, data["layouts"]), data["views_per_layout"], card["seed"],
                        tuple(data["image_size"]), workers)
    card["classifier"]["calibration"] = calibrate(net, crops)
    atomic_write_text(folder / "model.json", json.dumps(card, indent=2) + "\n")
    atomic_write_text(folder / "README.md", model_card(card))
    return card["classifier"]["calibration"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("out", type=Path)
    parser.add_argument("--calibrate-only", action="store_true",
                        help="fit the temperature of the model in OUT on its held-out "
                             "layouts and write it to its card; no training")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--layouts", type=int, default=1200)
    parser.add_argument("--views", type=int, default=4)
    parser.add_argument("--segmenter-epochs", type=int, default=10)
    parser.add_argument("--classifier-epochs", type=int, default=20)
    parser.add_argument("--facing-epochs", type=int, default=60)
    parser.add_argument("--facing-layouts", type=int, default=400)
    args = parser.parse_args()
    if args.calibrate_only:
        print(json.dumps(recalibrate(args.out), indent=2))
        return
    card = train(args.out, args.seed, args.layouts, args.views, args.segmenter_epochs,
                 args.classifier_epochs, args.facing_epochs, args.facing_layouts)
    print(json.dumps({k: card[k] for k in ("segmenter", "classifier", "seconds")}, indent=2))


if __name__ == "__main__":
    main()
