"""The wrist camera as a real one sees: a D435-class active-stereo RGB-D camera's errors
applied to the simulator's exact renders (`capture.sensor: d435`), or none (`ideal`).

Depth (`capture.d435`), in the order a stereo camera makes them:
- disparity noise of `disparity_noise_px`, so sigma_z = z^2 * noise / (f * baseline);
- stereo shadows: a surface the second imager, `baseline_m` to the right, cannot see
  behind a nearer edge has no depth;
- holes where the projected pattern is lost: dark surfaces (grey below
  `dark_below`, with probability `dark_hole_share`) and specular highlights (every
  channel at or above `saturated_at`);
- flying pixels: near a depth jump the matching window mixes both sides, so a share
  `flying_share` of the pixels there take a depth between the two;
- nothing nearer than `min_depth_m` or beyond `max_depth_m`, and 1 mm steps.

Colour: a per-frame exposure gain (log-normal, `exposure_sigma`), a per-frame white
balance drift (`white_balance_sigma`) and per-pixel noise (`colour_noise` levels).

Intrinsics: the calibration the robot holds (the `camera` config) is off from the lens
by `intrinsics_error` (a share of the focal length, and of the image size for the
principal point); the simulator renders with the true lens, the capture records the
calibration.

All draws come from one generator seeded by the run's seed, so a run is reproducible.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from photoagent.geometry import Intrinsics

SENSORS = ("d435", "ideal")


def sensor_rng(seed: int) -> np.random.Generator:
    """The generator of a run's sensor errors (its own stream, apart from the scene's)."""
    return np.random.default_rng([seed, 0xD435])


def true_intrinsics(calibrated: Intrinsics, conf: dict[str, Any],
                    rng: np.random.Generator) -> Intrinsics:
    """The lens the simulator renders with, for a camera calibrated as `calibrated`."""
    if conf["sensor"] == "ideal":
        return calibrated
    e = conf["d435"]["intrinsics_error"]
    fx, fy = calibrated.fx * (1 + e * rng.standard_normal(2))
    cx = calibrated.cx + e * calibrated.width * rng.standard_normal()
    cy = calibrated.cy + e * calibrated.height * rng.standard_normal()
    return Intrinsics(calibrated.width, calibrated.height, float(fx), float(fy), float(cx),
                      float(cy))


@dataclass(frozen=True)
class SensedFrame:
    rgb: np.ndarray  # [H, W, 3] uint8
    depth: np.ndarray  # [H, W] float32 metres, 0 where the sensor gave no depth


def sense(rgb: np.ndarray, depth: np.ndarray, fx: float, conf: dict[str, Any],
          rng: np.random.Generator) -> SensedFrame:
    """What the sensor reports for an exact render: `rgb` [H, W, 3] uint8, `depth`
    [H, W] z in metres (inf where nothing is hit), `fx` the depth camera's focal length
    (px), `conf` the capture config section."""
    exact = np.where(np.isfinite(depth), depth, 0.0).astype(np.float64)
    if conf["sensor"] == "ideal":
        return SensedFrame(rgb.copy(), exact.astype(np.float32))
    c = conf["d435"]
    return SensedFrame(_colour(rgb, c, rng), _depth(exact, rgb, fx, c, rng))


def _colour(rgb: np.ndarray, c: dict[str, Any], rng: np.random.Generator) -> np.ndarray:
    gain = np.exp(c["exposure_sigma"] * rng.standard_normal())
    balance = np.exp(c["white_balance_sigma"] * rng.standard_normal(3))
    out = rgb.astype(np.float64) * (gain * balance)
    out += c["colour_noise"] * rng.standard_normal(rgb.shape)
    return np.clip(np.rint(out), 0, 255).astype(np.uint8)


def _depth(z: np.ndarray, rgb: np.ndarray, fx: float, c: dict[str, Any],
           rng: np.random.Generator) -> np.ndarray:
    valid = z > 0
    fb = fx * c["baseline_m"]  # disparity (px) = fb / z
    disparity = np.where(valid, fb / np.where(valid, z, 1.0), 0.0)
    hole = valid & _stereo_shadow(disparity, valid)
    grey = rgb.astype(np.float64).mean(axis=2) / 255.0
    hole |= (grey < c["dark_below"]) & (rng.random(z.shape) < c["dark_hole_share"])
    hole |= rgb.min(axis=2) >= c["saturated_at"]
    out = z.copy()
    near, far = _window_extremes(z, valid)
    jump = valid & (far - near > c["jump_fraction"] * near)
    flying = jump & (rng.random(z.shape) < c["flying_share"])
    mix = rng.random(z.shape)
    out[flying] = near[flying] + mix[flying] * (far[flying] - near[flying])
    noisy = fb / np.maximum(fb / np.where(valid, out, 1.0)
                            + c["disparity_noise_px"] * rng.standard_normal(z.shape), 1e-6)
    out = np.where(valid, noisy, 0.0)
    out[hole | (out < c["min_depth_m"]) | (out > c["max_depth_m"])] = 0.0
    return (np.rint(out * 1000.0) / 1000.0).astype(np.float32)


def _stereo_shadow(disparity: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """[H, W] bool: pixels the second imager (to the right) does not see. A pixel at
    column u lands at u - d in that imager; a nearer surface to its right that lands at
    or left of it (u' - d' < u - d) hides it there."""
    landing = np.where(valid, np.arange(disparity.shape[1])[None, :] - disparity, np.inf)
    # The smallest landing column among the pixels to the right of each pixel.
    right_min = np.minimum.accumulate(landing[:, ::-1], axis=1)[:, ::-1]
    right_min = np.concatenate([right_min[:, 1:], np.full((len(landing), 1), np.inf)], axis=1)
    return right_min < landing - 0.5


def _window_extremes(z: np.ndarray, valid: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The nearest and farthest valid depth in each pixel's 3x3 window."""
    import cv2

    kernel = np.ones((3, 3), np.uint8)
    big = np.where(valid, z, np.inf).astype(np.float32)
    near = cv2.erode(big, kernel, borderType=cv2.BORDER_REPLICATE).astype(np.float64)
    far = cv2.dilate(np.where(valid, z, 0.0).astype(np.float32), kernel,
                     borderType=cv2.BORDER_REPLICATE).astype(np.float64)
    return np.where(np.isfinite(near), near, z), far
