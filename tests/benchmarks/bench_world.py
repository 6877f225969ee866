"""The 3DGS world model: render time per view and reconstruction time and quality.

1. Render (forward, and forward + backward) at 160x120, 320x240 and 640x480 for 10k, 50k
   and 200k Gaussians drawn from a reconstructed teddy_lab world model, beside a naive
   per-tile torch rasterizer measured in the same run (ratio).
2. Reconstruct (capture + train) on three sim scenes: wall time, held-out PSNR / SSIM.
Targets: >= 30 dB held-out at 320x240 (the sim scenes also print PSNR over the pixels
some training view saw); <= 60 s from six RGB-D views; 50k Gaussians at 320x240 in
<= 60 ms (>= 6x the naive baseline).
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np
import torch
from timing import best_of

from photoagent.artifacts import CaptureArtifact, ReconstructArtifact
from photoagent.config import load_config
from photoagent.geometry import Intrinsics
from photoagent.rundir import RunSpec, load_artifact, save_run_spec
from photoagent.world.gaussians import Gaussians, read_ply
from photoagent.world.rasterize import (
    ALPHA_MAX,
    ALPHA_MIN,
    T_MIN,
    Projected,
    composite,
    project,
)
from stages.registry import get_stage, run_stage

SCENES = ("teddy_lab", "cup_can", "robodog_factory")
FOX = Path(__file__).resolve().parents[3] / "shared" / "data" / "fox"
# 270x480 as the issue asks; more iterations for 49 views.
FOX_OVERRIDES = ["reconstruct.max_side=480", "reconstruct.iterations=1500",
                 "reconstruct.densify.until=1000"]


def naive_tiles(pg: Projected, width: int, height: int, background: torch.Tensor,
                tile: int = 16) -> torch.Tensor:
    """Baseline: a Python loop over tiles; each tile composites all Gaussians whose box
    touches it as a dense [pixels, gaussians] block with a cumulative product."""
    image = background.expand(height, width, 3).clone()
    order = torch.argsort(pg.depth)
    keep = order[pg.radius[order] > 0]
    mx, my, r = pg.mean2d[keep, 0], pg.mean2d[keep, 1], pg.radius[keep]
    ys, xs = torch.meshgrid(torch.arange(tile, dtype=torch.float32),
                            torch.arange(tile, dtype=torch.float32), indexing="ij")
    for y0 in range(0, height, tile):
        for x0 in range(0, width, tile):
            hit = (mx + r >= x0) & (mx - r <= x0 + tile - 1) & (my + r >= y0) & (
                my - r <= y0 + tile - 1)
            ids = keep[hit]
            if not len(ids):
                continue
            px, py = (xs + x0).reshape(-1, 1), (ys + y0).reshape(-1, 1)
            dx, dy = px - pg.mean2d[ids, 0], py - pg.mean2d[ids, 1]
            c = pg.conic[ids]
            power = -0.5 * (c[:, 0] * dx * dx + c[:, 2] * dy * dy) - c[:, 1] * dx * dy
            alpha = torch.clamp_max(pg.opacity[ids] * torch.exp(power.clamp_max(0)), ALPHA_MAX)
            alpha = torch.where(alpha >= ALPHA_MIN, alpha, torch.zeros_like(alpha))
            T = torch.cumprod(torch.cat([torch.ones(len(px), 1), 1 - alpha[:, :-1]], 1), 1)
            w = alpha * T * (T * (1 - alpha) >= T_MIN)
            rgb = w @ pg.color[ids] + (1 - w.sum(1, keepdim=True)) * background
            h, wd = min(tile, height - y0), min(tile, width - x0)
            image[y0:y0 + h, x0:x0 + wd] = rgb.reshape(tile, tile, 3)[:h, :wd]
    return image


def resample(g: Gaussians, n: int, rng: np.random.Generator) -> Gaussians:
    """n Gaussians like those of g (with jitter when duplicating)."""
    idx = torch.from_numpy(rng.choice(len(g), n, replace=n > len(g)))
    out = g.subset(idx)
    if n > len(g):
        out.means = out.means + torch.randn_like(out.means) * torch.exp(out.log_scales)
    return out


def reconstruct(spec: RunSpec, name: str, root: Path, overrides: list[str] | None = None
                ) -> tuple[float, ReconstructArtifact]:
    """Capture, then reconstruct (timed), in a new run directory `root / name`."""
    run = root / name
    run.mkdir(parents=True)
    save_run_spec(run, spec)
    config = load_config(cli_overrides=overrides)
    run_stage(get_stage("capture"), run, config)
    t0 = time.perf_counter()
    run_stage(get_stage("reconstruct"), run, config)
    return time.perf_counter() - t0, load_artifact(run, ReconstructArtifact)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--render-only", action="store_true",
                        help="reconstruct only teddy_lab (the render's Gaussians), no fox")
    args = parser.parse_args()
    root = Path(tempfile.mkdtemp(prefix="bench-world-"))
    print("reconstruct from six RGB-D views at 320x240 (capture not timed)")
    worlds = {}
    for scene in SCENES[:1] if args.render_only else SCENES:
        seconds, art = reconstruct(RunSpec(scene=scene), scene, root)
        worlds[scene] = root / scene
        print(f"  {scene:<16} {seconds:5.1f} s, {art.num_gaussians} Gaussians, held-out "
              f"PSNR {art.heldout.psnr:.2f} dB, SSIM {art.heldout.ssim:.3f}; over the "
              f"{100 * art.heldout.covisible:.1f}% of pixels a training view saw "
              f"{art.heldout.psnr_covisible:.2f} dB")
    if args.render_only:
        print("  --render-only: the other scenes and the fox are skipped")
    elif FOX.exists():
        seconds, art = reconstruct(RunSpec(source=f"folder:{FOX}"), "fox", root,
                                   FOX_OVERRIDES)
        extra = art.model_extra
        print(f"  fox (49 real RGB views with poses, 270x480) {seconds:5.1f} s: triangulated "
              f"{extra['init_points']} points from {extra['registered_views']}/{extra['views']}"
              f" views at {extra['reprojection_error_px']:.2f} px; {art.num_gaussians} "
              f"Gaussians, held-out PSNR {art.heldout.psnr:.2f} dB, SSIM {art.heldout.ssim:.3f}")
    else:
        print(f"  fox: skipped, {FOX} is not here")

    run = worlds["teddy_lab"]
    base, _ = read_ply(run / "reconstruct/gaussians.ply")
    capture = load_artifact(run, CaptureArtifact)
    K_full = Intrinsics.from_json(capture.intrinsics.model_dump())
    T = np.array(capture.frames[0].T_world_cam)
    background = torch.tensor(load_artifact(run, ReconstructArtifact).background)
    rng = np.random.default_rng(0)
    print("render one view (best of 3), ours vs the naive per-tile torch baseline")
    for n in (10_000, 50_000, 200_000):
        g = resample(base, n, rng)
        for width, height in ((160, 120), (320, 240), (640, 480)):
            forward, both, naive = measure(g, T, K_full.scaled(width, height), background)
            print(f"  {n // 1000:>4}k {width}x{height}: forward {1e3 * forward:7.1f} ms, "
                  f"forward+backward {1e3 * both:7.1f} ms; naive forward "
                  f"{1e3 * naive:8.1f} ms (ours {naive / forward:5.1f}x faster)")


def measure(g: Gaussians, T: np.ndarray, K: Intrinsics, background: torch.Tensor
            ) -> tuple[float, float, float]:
    """Seconds for our forward, our forward + backward, and the naive forward."""
    params = ("means", "quats", "log_scales", "opacity_logits", "sh")
    with torch.no_grad():
        forward = best_of(lambda: composite(project(g, T, K), K.width, K.height, background), 3,
                          warmup=True)
        pg = project(g, T, K)
        naive = best_of(lambda: naive_tiles(pg, K.width, K.height, background), 1, warmup=True)
    for name in params:
        getattr(g, name).requires_grad_(True)

    def step() -> None:
        composite(project(g, T, K), K.width, K.height, background).rgb.mean().backward()

    both = best_of(step, 2, warmup=True)
    for name in params:
        getattr(g, name).requires_grad_(False)
        getattr(g, name).grad = None
    return forward, both, naive


if __name__ == "__main__":
    main()
