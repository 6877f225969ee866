"""Measure a reference photo's composition ("like the reference", scenario (f)): where its
dominant subject sits, how large it is, and the tilt of its horizon when one is visible.

The dominant subject is the largest region that stands out from the photo's border
colours (the border is mostly background in a composed photo): a Lab colour distance to
the nearest of the border's main colours (k-means), Otsu's threshold, a morphological
clean-up, the largest connected component. The horizon is the length-weighted median
angle of long, nearly horizontal line segments (Canny + probabilistic Hough).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from photoagent.errors import InputError
from photoagent.reasoning.offline import Composition

_WORK_SIDE = 320  # measured at this longer side
_MAX_HORIZON_TILT_DEG = 20.0
_BORDER_COLOURS = 3  # background colours read from the border (sky, ground, wall)


def measure(rgb: np.ndarray) -> Composition:
    """The composition of an RGB image [H, W, 3] uint8."""
    import cv2

    h, w = rgb.shape[:2]
    scale = _WORK_SIDE / max(h, w)
    small = cv2.resize(rgb, (max(1, round(w * scale)), max(1, round(h * scale))),
                       interpolation=cv2.INTER_AREA)
    lab = cv2.cvtColor(small, cv2.COLOR_RGB2LAB).astype(np.float32)
    border = np.concatenate([lab[0], lab[-1], lab[:, 0], lab[:, -1]])
    criteria = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 20, 1.0)
    cv2.setRNGSeed(0)
    _, _, colours = cv2.kmeans(border, _BORDER_COLOURS, None, criteria, 3, cv2.KMEANS_PP_CENTERS)
    distance = np.min(np.linalg.norm(lab[:, :, None] - colours[None, None], axis=3), axis=2)
    distance = cv2.GaussianBlur(distance, (5, 5), 0)
    scaled = np.clip(distance * (255.0 / max(float(distance.max()), 1e-6)), 0, 255)
    _, mask = cv2.threshold(scaled.astype(np.uint8), 0, 255, cv2.THRESH_BINARY + cv2.THRESH_OTSU)
    kernel = np.ones((5, 5), np.uint8)
    mask = cv2.morphologyEx(cv2.morphologyEx(mask, cv2.MORPH_OPEN, kernel), cv2.MORPH_CLOSE,
                            kernel)
    count, labels, stats, centroids = cv2.connectedComponentsWithStats(mask)
    if count < 2:
        raise InputError("the reference photo has no subject that stands out from its border")
    biggest = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    x, y, bw, bh = (int(v) for v in stats[biggest, :4])
    sh, sw = small.shape[:2]
    center = (float(centroids[biggest][0] / sw), float(centroids[biggest][1] / sh))
    fill = max(bw / sw, bh / sh)
    return Composition(center_uv=(round(center[0], 4), round(center[1], 4)),
                       fill=round(float(fill), 4), horizon_tilt_deg=_horizon_tilt(small))


def _horizon_tilt(rgb: np.ndarray) -> float | None:
    """Degrees the horizon rises to the right (counter-clockwise), None when none is seen."""
    import cv2

    gray = cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY)
    edges = cv2.Canny(gray, 60, 160)
    width = rgb.shape[1]
    lines = cv2.HoughLinesP(edges, 1, math.pi / 360, threshold=60,
                            minLineLength=int(0.4 * width), maxLineGap=8)
    if lines is None:
        return None
    angles, lengths = [], []
    for x0, y0, x1, y1 in lines[:, 0]:
        angle = math.degrees(math.atan2(-(y1 - y0), x1 - x0))
        angle = (angle + 90) % 180 - 90
        if abs(angle) <= _MAX_HORIZON_TILT_DEG:
            angles.append(angle)
            lengths.append(math.hypot(x1 - x0, y1 - y0))
    if not angles:
        return None
    order = np.argsort(angles)
    cumulative = np.cumsum(np.array(lengths)[order])
    median = np.array(angles)[order][np.searchsorted(cumulative, cumulative[-1] / 2)]
    return round(float(median), 2)


def measure_file(path: Path) -> Composition:
    from photoagent.images import read_rgb

    if not path.exists():
        raise InputError(f"{path}: reference photo not found")
    try:
        rgb = read_rgb(path)
    except Exception as e:  # noqa: BLE001 - any decoder failure means the same to the user
        raise InputError(f"{path}: not a readable image ({e})") from None
    return measure(rgb)
