"""Optimise Gaussians against the captured views (3DGS training, Kerbl et al. 2023):
L1 + D-SSIM photometric loss, an L1 depth loss where the capture has depth, Adam with
per-parameter learning rates, and densification (clone small, split large Gaussians with
large view-space gradients; prune transparent ones) within a Gaussian budget. With
`appearance` on, each view but the anchor learns an affine colour transform applied to
its render before the loss (photoagent/world/appearance.py). With `pose_refinement` on,
each view but the anchor learns a small SE(3) correction of its believed pose
(photoagent/world/pose_refinement.py).

`iterations: auto` scales the count with the views and their pixels (`planned_iterations`);
the densification schedule's `from` and `until` are iterations, or fractions of the count.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import torch
from torch import Tensor

from photoagent.errors import PhotoAgentError
from photoagent.geometry import Intrinsics
from photoagent.world.appearance import Appearance
from photoagent.world.gaussians import Gaussians
from photoagent.world.pose_refinement import PoseCorrections
from photoagent.world.rasterize import composite, project, quat_to_rotmat
from photoagent.world.ssim import ssim

PARAMS = ("means", "quats", "log_scales", "opacity_logits", "sh")


class TrainingDiverged(PhotoAgentError):
    """The loss became NaN or infinite: the learning rates are too high for this capture."""

    exit_code = 9


@dataclass
class View:
    rgb: Tensor  # [H, W, 3] float in [0, 1]
    depth: Tensor | None  # [H, W] metres, 0 where unknown
    T_world_cam: np.ndarray  # [4, 4]
    K: Intrinsics | None = None  # this view's camera (a photo set from several cameras);
    # None: the camera `train` is given


@dataclass
class TrainResult:
    gaussians: Gaussians
    losses: list[float] = field(default_factory=list)  # every 10 iterations
    densified: list[dict[str, int]] = field(default_factory=list)
    iterations: int = 0  # run
    planned: int = 0  # before the early stop
    # per training view: its colour transform ({matrix, offset}); empty without appearance
    appearance: list[dict[str, Any]] = field(default_factory=list)
    # per training view: its pose correction (pose_refinement.PoseCorrections.records);
    # empty without pose refinement
    poses: list[dict[str, Any]] = field(default_factory=list)


def psnr(a: Tensor, b: Tensor) -> float:
    mse = float(((a - b) ** 2).mean())
    return 10 * math.log10(1.0 / max(mse, 1e-12))


def background_color(choice: str | list[float], views: list[Any]) -> Tensor:
    """[3] RGB in [0, 1]: what the world model shows where it has no Gaussians. `choice`
    is an RGB triple, or `mean`, the mean colour of the `views`' images (`rgb` [H, W, 3]
    uint8): unseen surfaces of a room look more like its average than like white or
    black, and the held-out metrics are fairer for it."""
    if choice == "mean":
        means = [v.rgb.reshape(-1, 3).mean(axis=0) / 255.0 for v in views]
        return torch.tensor(np.mean(means, axis=0), dtype=torch.float32)
    return torch.tensor(choice, dtype=torch.float32)


def planned_iterations(conf: dict[str, Any], views: list[View]) -> int:
    """`conf["iterations"]`, or for `auto`: `passes` over every view, times the square root
    of a view's pixels over `reference_pixels` (a larger image has more detail to fit, and
    costs more per iteration), clamped to [`min`, `max`]."""
    if conf["iterations"] != "auto":
        return int(conf["iterations"])
    auto = conf["auto_iterations"]
    pixels = float(np.mean([v.rgb.shape[0] * v.rgb.shape[1] for v in views]))
    count = auto["passes"] * len(views) * math.sqrt(pixels / auto["reference_pixels"])
    return int(min(max(round(count), auto["min"]), auto["max"]))


def nearest_view(views: list[Any], T_world_cam: np.ndarray) -> int:
    """The index of the view (with `T_world_cam` [4, 4]) whose camera centre is nearest
    that of `T_world_cam`: the anchor of the colours for a reference view kept out."""
    centers = np.stack([v.T_world_cam[:3, 3] for v in views])
    return int(np.argmin(np.linalg.norm(centers - T_world_cam[:3, 3], axis=1)))


def _schedule(value: int | float, iterations: int) -> int:
    """An iteration of the densification schedule: an int as it is, a fraction of
    `iterations` rounded."""
    return value if isinstance(value, int) else round(value * iterations)


def _optimizer(g: Gaussians, lr: dict[str, float], extent: float) -> torch.optim.Adam:
    groups = [
        {"params": [g.means], "lr": lr["means"] * extent, "name": "means"},
        {"params": [g.quats], "lr": lr["quats"], "name": "quats"},
        {"params": [g.log_scales], "lr": lr["scales"], "name": "log_scales"},
        {"params": [g.opacity_logits], "lr": lr["opacity"], "name": "opacity_logits"},
        {"params": [g.sh], "lr": lr["sh"], "name": "sh"},
    ]
    # fused: one kernel for every group's update (CPU and CUDA), same arithmetic to float
    # rounding; the per-tensor loop it replaces cost 4 ms an iteration of 60k Gaussians
    return torch.optim.Adam(groups, eps=1e-15, fused=True)


def train(
    g: Gaussians,
    views: list[View],
    K: Intrinsics,
    conf: dict[str, Any],
    background: Tensor,
    progress: Callable[[float], None] | None = None,
    anchor: int = 0,
) -> TrainResult:
    """Optimise `g` in place on `views` (images at the intrinsics `K`, or at their own
    `View.K`); `views[anchor]` keeps the identity colour transform and its believed pose."""
    torch.manual_seed(conf["seed"])
    rng = np.random.default_rng(conf["seed"])
    centers = np.stack([v.T_world_cam[:3, 3] for v in views])
    extent = float(max(np.linalg.norm(centers - centers.mean(0), axis=1).max(), 0.1)) * 1.1
    for name in PARAMS:
        getattr(g, name).requires_grad_(True)
    lr = conf["lr"]
    opt = _optimizer(g, lr, extent)
    dens = conf["densify"]
    grad_accum = torch.zeros(len(g))
    seen = torch.zeros(len(g))
    iterations = planned_iterations(conf, views)
    result = TrainResult(g, iterations=iterations, planned=iterations)
    window_losses: list[float] = []  # every iteration's, for the early stop
    colour = conf["appearance"]
    # `auto` is the caller's to resolve (reconstruct: on for photo sets); unresolved, off
    appearance = Appearance(len(views), anchor) if colour["enabled"] is True else None
    colour_opt = (torch.optim.Adam(appearance.parameters(), lr=colour["lr"])
                  if appearance and len(views) > 1 else None)
    refine = conf["pose_refinement"]
    corrections = (PoseCorrections(len(views), anchor)
                   if refine["enabled"] is True and len(views) > 1 else None)
    pose_opt = (torch.optim.Adam(corrections.parameters(), lr=refine["lr"])
                if corrections else None)
    start, until = _schedule(dens["from"], iterations), _schedule(dens["until"], iterations)
    order: list[int] = []
    for it in range(1, iterations + 1):
        if not order:
            order = list(rng.permutation(len(views)))
        index = order.pop()
        view = views[index]
        decay = (lr["means_final"] / lr["means"]) ** (it / iterations)
        opt.param_groups[0]["lr"] = lr["means"] * extent * decay
        camera = view.K or K
        posed = corrections.moved(g, index, view.T_world_cam) if corrections else g
        pg = project(posed, view.T_world_cam, camera)
        pg.mean2d.retain_grad()
        out = composite(pg, camera.width, camera.height, background)
        rgb = appearance.apply(out.rgb, index) if appearance else out.rgb
        loss = (1 - conf["lambda_dssim"]) * (rgb - view.rgb).abs().mean() + conf[
            "lambda_dssim"] * (1 - ssim(rgb, view.rgb))
        if appearance and index != anchor:
            loss = loss + colour["regularisation"] * appearance.penalty(index)
        if corrections and index != anchor:
            loss = loss + refine["regularisation"] * corrections.penalty(index, extent)
        if view.depth is not None and conf["lambda_depth"] > 0:
            valid = (view.depth > 0) & (out.alpha.detach() > 0.5)
            if valid.any():
                loss = loss + conf["lambda_depth"] * (out.depth - view.depth)[valid].abs().mean()
        if not torch.isfinite(loss):
            raise TrainingDiverged(
                f"training diverged: loss is {float(loss.detach())} at iteration {it}")
        opt.zero_grad(set_to_none=True)
        for extra in (colour_opt, pose_opt):
            if extra:
                extra.zero_grad(set_to_none=True)
        loss.backward()
        with torch.no_grad():
            in_view = pg.radius > 0
            # View-space gradient in NDC units, as the 3DGS threshold expects.
            scale = torch.tensor([0.5 * camera.width, 0.5 * camera.height])
            grad_accum[in_view] += (pg.mean2d.grad[in_view] * scale).norm(dim=-1)
            seen[in_view] += 1
        opt.step()
        for extra in (colour_opt, pose_opt):
            if extra:
                extra.step()
        if it % 10 == 0:
            result.losses.append(round(float(loss.detach()), 5))
        if start <= it <= until and it % dens["every"] == 0:
            stats = _densify(g, grad_accum / seen.clamp_min(1), extent, centers.mean(0), dens,
                             conf["max_gaussians"])
            result.densified.append({"iteration": it, **stats})
            opt = _optimizer(g, lr, extent)
            opt.param_groups[0]["lr"] = lr["means"] * extent * decay
            grad_accum, seen = torch.zeros(len(g)), torch.zeros(len(g))
        if progress:
            progress(float(loss.detach()))
        window_losses.append(float(loss.detach()))
        if it > until and levelled_off(window_losses, conf["early_stop"]):
            result.iterations = it
            break
    for name in PARAMS:
        getattr(g, name).requires_grad_(False)
    if appearance:
        result.appearance = appearance.records()
    if corrections:
        result.poses = corrections.records([v.T_world_cam for v in views])
    return result


def levelled_off(losses: list[float], conf: dict[str, Any]) -> bool:
    """Whether the training `losses` (one an iteration) have levelled off (`conf`, the
    `early_stop` section): the mean of the last `window` is less than `min_improvement`
    below the mean of the `window` before it. Checked at whole windows only, so the
    views' order within one does not count."""
    w = conf["window"]
    if not conf["enabled"] or len(losses) < 2 * w or len(losses) % w:
        return False
    before, last = float(np.mean(losses[-2 * w:-w])), float(np.mean(losses[-w:]))
    return last > before * (1 - conf["min_improvement"])


@torch.no_grad()
def _densify(g: Gaussians, grad: Tensor, extent: float, center: np.ndarray,
             dens: dict[str, Any], budget: int) -> dict[str, int]:
    """Clone and split Gaussians with large view-space gradients, prune transparent ones
    and ones larger than `prune_scale` of the scene `extent` or, beyond it, of their
    distance from the cameras' `center` [3] (what looks small from the cameras: a far
    background's Gaussians are large); the tensors of `g` are replaced (new leaves)."""
    scales = torch.exp(g.log_scales).amax(dim=1)
    candidates = grad >= dens["grad_threshold"]
    room = max(0, budget - len(g))
    if int(candidates.sum()) > room:  # the budget keeps the largest gradients
        top = torch.topk(torch.where(candidates, grad, torch.zeros_like(grad)), room).indices
        candidates = torch.zeros_like(candidates)
        candidates[top] = True
    small = scales <= dens["percent_dense"] * extent
    clone, split = candidates & small, candidates & ~small
    tensors = {name: getattr(g, name).detach() for name in ("means", "quats", "log_scales",
                                                              "opacity_logits", "sh")}
    new = {name: [t, t[clone]] for name, t in tensors.items()}
    if split.any():
        std = torch.exp(tensors["log_scales"][split])
        samples = torch.randn(2, *std.shape) * std
        R = quat_to_rotmat(tensors["quats"][split])
        offsets = torch.einsum("nij,knj->kni", R, samples).reshape(-1, 3)
        new["means"].append(tensors["means"][split].repeat(2, 1) + offsets)
        new["log_scales"].append((tensors["log_scales"][split] - math.log(1.6)).repeat(2, 1))
        for name in ("quats", "opacity_logits", "sh"):
            t = tensors[name][split]
            new[name].append(t.repeat(2, *([1] * (t.dim() - 1))))
    merged = {name: torch.cat(parts) for name, parts in new.items()}
    keep = torch.ones(len(merged["means"]), dtype=torch.bool)
    keep[: len(g)][split] = False  # a split Gaussian is replaced by its two samples
    keep &= torch.sigmoid(merged["opacity_logits"]) >= dens["prune_opacity"]
    reach = (merged["means"] - torch.as_tensor(center, dtype=torch.float32)).norm(dim=1)
    keep &= (torch.exp(merged["log_scales"]).amax(dim=1)
             <= dens["prune_scale"] * reach.clamp_min(extent))
    for name, t in merged.items():
        setattr(g, name, t[keep].contiguous().requires_grad_(True))
    return {"cloned": int(clone.sum()), "split": int(split.sum()),
            "pruned": int((~keep).sum()) - int(split.sum()), "total": len(g)}
