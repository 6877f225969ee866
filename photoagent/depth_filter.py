"""The depth camera pipeline's edge filter: mixed ("flying") pixels out.

A stereo or time-of-flight camera mixes the two surfaces at a depth jump: pixels on an
object's silhouette report a depth between the object and what lies behind it. Lifted into
3D they trail behind every object along the camera's rays, a few per mille of the pixels,
but enough to join a cup to the book behind it and stretch a can's box into a bucket's
(what the classifier reads as its size). The RealSense SDK's own post-processing has such
a filter; capture applies this one to every source's depth before it is written.

In a `window_px` square window a pixel is at a jump when the depths there span more than
a continuous surface could, seen at up to `max_incidence_deg` from its normal, plus
`noise_sigmas` of the stereo noise sigma_z = z^2 * disparity_noise_px / (fx * baseline_m)
(the camera's datasheet). At a jump a pixel stays when it lies on the near side (within
3 sigma_z + `near_tolerance_m` of the window's nearest depth: the object's own edge, which
thin parts need); the mixed and far-side pixels become unknown (0).
"""

from __future__ import annotations

import math
from typing import Any

import cv2
import numpy as np


def drop_mixed_pixels(depth: np.ndarray, fx: float, conf: dict[str, Any]) -> np.ndarray:
    """depth [H, W] metres, 0 unknown, from a camera of focal length `fx` (px): the same
    with the mixed pixels at depth jumps set to 0. `conf`: `capture.depth_filter`."""
    if not conf["enabled"]:
        return depth
    z = np.asarray(depth, np.float32)
    valid = z > 0
    window = np.ones((conf["window_px"], conf["window_px"]), np.uint8)
    near = cv2.erode(np.where(valid, z, np.inf).astype(np.float32), window)
    far = cv2.dilate(z, window)
    sigma = z**2 * conf["disparity_noise_px"] / (fx * conf["baseline_m"])
    slope = (conf["window_px"] - 1) * z / fx * math.tan(math.radians(conf["max_incidence_deg"]))
    at_jump = valid & (far - near > slope + conf["noise_sigmas"] * sigma)
    behind_edge = z - near > 3 * sigma + conf["near_tolerance_m"]
    return np.where(at_jump & behind_edge, 0.0, z).astype(np.float32)
