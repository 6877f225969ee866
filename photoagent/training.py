"""Train the perception model (photoagent/perception/learned.py) on renders of random
layouts of the embedded world (photoagent/sim/synthetic.py), from a fixed seed, on the
CPU: `make train-perception` or `python -m photoagent.training OUT`.

Writes OUT/model.pt (weights), OUT/model.json (the model card: classes, data, seed,
training time, accuracy on held-out layouts) and OUT/README.md (the same card in words).
Layouts are split by index: the last `val_share` of them are never trained on and give
the card's accuracy. The scene files
of data/scenes are not used at all; tests/benchmarks/bench_perception.py measures on
them.
"""

from __future__ import annotations

import argparse
import io
import json
import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from torch import nn

from photoagent.geometry import Intrinsics
from photoagent.perception.learned import CropNet, crop_tensor, size_features
from photoagent.progress import progress_bar
from photoagent.rundir import atomic_write_bytes, atomic_write_text
from photoagent.sim.synthetic import FACING_KINDS, KIND_NAMES, random_layout, samples


@dataclass
class Data:
    rgb: np.ndarray  # [N, S, S, 3] uint8
    mask: np.ndarray  # [N, S, S] bool
    size: np.ndarray  # [N, 3] size features
    label: np.ndarray  # [N] index into KIND_NAMES
    facing: np.ndarray  # [N] radians relative to the camera; nan where the kind has none

    def subset(self, keep: np.ndarray) -> Data:
        return Data(self.rgb[keep], self.mask[keep], self.size[keep], self.label[keep],
                    self.facing[keep])


def generate(layouts: range, views: int, seed: int, intrinsics: Intrinsics) -> Data:
    """Samples of the layouts `layouts` (indices; each layout is drawn from its own seed,
    so a layout is the same whichever range it is generated in)."""
    rgb, mask, extent, label, facing = [], [], [], [], []
    with progress_bar("render layouts", len(layouts)) as advance:
        for index in layouts:
            rng = np.random.default_rng([seed, index])
            for s in samples(random_layout(rng, index), intrinsics, views, rng):
                rgb.append(s.rgb)
                mask.append(s.mask)
                extent.append(s.extent)
                label.append(KIND_NAMES.index(s.label))
                facing.append(np.nan if s.facing_rel is None else s.facing_rel)
            advance()
    return Data(np.stack(rgb), np.stack(mask), size_features(np.stack(extent)),
                np.array(label), np.array(facing, dtype=np.float32))


def _batch(data: Data, index: np.ndarray, rng: np.random.Generator | None):
    """Tensors of one batch; with `rng`, a random half is mirrored (the facing too)."""
    rgb, mask, facing = data.rgb[index], data.mask[index], data.facing[index].copy()
    if rng is not None:
        flip = rng.random(len(index)) < 0.5
        rgb, mask = rgb.copy(), mask.copy()
        rgb[flip], mask[flip] = rgb[flip, :, ::-1], mask[flip, :, ::-1]
        facing[flip] = -facing[flip]  # a mirror turns a face to the camera's other side
    return (crop_tensor(rgb, mask), torch.from_numpy(data.size[index]),
            torch.from_numpy(data.label[index]), torch.from_numpy(facing))


def evaluate(net: CropNet, data: Data) -> dict[str, float]:
    """Label accuracy, and the median / 90th percentile facing error (deg) where the
    true kind has a front."""
    net.eval()
    correct, errors = 0, []
    with torch.no_grad():
        for start in range(0, len(data.label), 256):
            index = np.arange(start, min(start + 256, len(data.label)))
            crops, sizes, labels, facing = _batch(data, index, None)
            logits, pred = net(crops, sizes)
            correct += int((logits.argmax(1) == labels).sum())
            has = ~torch.isnan(facing)
            angle = torch.atan2(pred[has, 1], pred[has, 0])
            diff = torch.remainder(angle - facing[has] + math.pi, 2 * math.pi) - math.pi
            errors += torch.rad2deg(diff.abs()).tolist()
    return {"label_accuracy": round(correct / max(len(data.label), 1), 4),
            "facing_median_deg": round(float(np.median(errors)), 2) if errors else None,
            "facing_p90_deg": round(float(np.percentile(errors, 90)), 2) if errors else None,
            "samples": len(data.label)}


def train(out: Path, seed: int = 0, layouts: int = 700, views: int = 4, epochs: int = 24,
          width: int = 32, val_share: float = 0.15, image_size: tuple[int, int] = (320, 240)
          ) -> dict:
    """Generate, train, evaluate on the held-out layouts, write the weights and the card."""
    t0 = time.perf_counter()
    torch.manual_seed(seed)
    intrinsics = Intrinsics.from_fov(*image_size, 42.0)
    split = int(round(layouts * (1 - val_share)))
    train_data = generate(range(split), views, seed, intrinsics)
    val_data = generate(range(split, layouts), views, seed, intrinsics)
    generated = time.perf_counter() - t0
    net = CropNet(len(KIND_NAMES), width)
    optimiser = torch.optim.AdamW(net.parameters(), lr=3e-3, weight_decay=1e-4)
    batches = math.ceil(len(train_data.label) / 128)
    schedule = torch.optim.lr_scheduler.OneCycleLR(optimiser, 3e-3, total_steps=epochs * batches)
    rng = np.random.default_rng(seed)
    cross_entropy = nn.CrossEntropyLoss(label_smoothing=0.05)
    with progress_bar("train perception", epochs) as advance:
        for _ in range(epochs):
            net.train()
            order = rng.permutation(len(train_data.label))
            for b in range(batches):
                crops, sizes, labels, facing = _batch(train_data, order[b * 128:(b + 1) * 128],
                                                      rng)
                logits, pred = net(crops, sizes)
                loss = cross_entropy(logits, labels)
                has = ~torch.isnan(facing)
                if has.any():
                    target = torch.stack([torch.cos(facing[has]), torch.sin(facing[has])], 1)
                    loss = loss + nn.functional.mse_loss(pred[has], target)
                optimiser.zero_grad()
                loss.backward()
                optimiser.step()
                schedule.step()
            advance()
    held_out = evaluate(net, val_data)
    card = {
        "model": "CropNet", "width": width, "crop": 64, "classes": list(KIND_NAMES),
        "facing_classes": sorted(FACING_KINDS), "seed": seed,
        "data": {"generator": "photoagent/sim/synthetic.py", "layouts": layouts,
                 "views_per_layout": views, "image_size": list(image_size),
                 "train_samples": len(train_data.label), "held_out_layouts": layouts - split,
                 "scene_files_used": 0},
        "epochs": epochs, "seconds": {"generate": round(generated, 1),
                                      "total": round(time.perf_counter() - t0, 1)},
        "held_out": held_out, "parameters": sum(p.numel() for p in net.parameters()),
    }
    out.mkdir(parents=True, exist_ok=True)
    buffer = io.BytesIO()
    torch.save(net.state_dict(), buffer)
    atomic_write_bytes(out / "model.pt", buffer.getvalue())
    atomic_write_text(out / "model.json", json.dumps(card, indent=2) + "\n")
    atomic_write_text(out / "README.md", model_card(card))
    return card


def model_card(card: dict) -> str:
    """The card as a page a person reads."""
    held, data = card["held_out"], card["data"]
    return "\n".join([
        "# Perception model of the embedded world", "",
        "A small CNN (photoagent/perception/learned.py) that names a geometric cluster from "
        "its image crops and its size, and gives the facing of the kinds with a front. "
        "Made by `make train-perception` (photoagent/training.py).", "",
        f"- Classes ({len(card['classes'])}): {', '.join(card['classes'])}.",
        f"- Kinds with a facing: {', '.join(card['facing_classes'])}.",
        f"- Data: {data['layouts']} random layouts of the object library "
        f"(photoagent/sim/synthetic.py), {data['views_per_layout']} views each at "
        f"{data['image_size'][0]}x{data['image_size'][1]}, {data['train_samples']} training "
        f"crops; {data['held_out_layouts']} layouts held out; scene files used: "
        f"{data['scene_files_used']}.",
        f"- Seed {card['seed']}; {card['epochs']} epochs; {card['parameters']} parameters.",
        f"- Time on the 2-core CPU: {card['seconds']['total']:.0f} s "
        f"({card['seconds']['generate']:.0f} s of it rendering).",
        f"- Held-out layouts: label accuracy {100 * held['label_accuracy']:.1f}% over "
        f"{held['samples']} crops; facing error median {held['facing_median_deg']} deg, "
        f"90th percentile {held['facing_p90_deg']} deg.",
        "- On the scene files (never trained on): tests/benchmarks/bench_perception.py.", ""])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("out", type=Path)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--layouts", type=int, default=700)
    parser.add_argument("--views", type=int, default=4)
    parser.add_argument("--epochs", type=int, default=24)
    args = parser.parse_args()
    card = train(args.out, args.seed, args.layouts, args.views, args.epochs)
    print(json.dumps({k: card[k] for k in ("held_out", "seconds", "parameters")}, indent=2))


if __name__ == "__main__":
    main()
