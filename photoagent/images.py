"""Image files of the run directory: RGB PNGs and uint16 millimetre depth PNGs."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from photoagent.errors import InputError


def write_rgb(path: Path, rgb: np.ndarray) -> None:
    import cv2

    if not cv2.imwrite(str(path), np.ascontiguousarray(rgb[..., ::-1])):
        raise OSError(f"{path}: could not write the image")


def read_rgb(path: Path, size: tuple[int, int] | None = None) -> np.ndarray:
    """[H, W, 3] uint8 RGB; with `size` (width, height, from the intrinsics the image is
    recorded with) an image of another size is an error, never stretched to fit."""
    import cv2

    bgr = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if bgr is None:
        raise InputError(f"{path}: not a readable image")
    _check_size(path, bgr, size)
    return bgr[..., ::-1].copy()


def _check_size(path: Path, image: np.ndarray, size: tuple[int, int] | None) -> None:
    if size is not None and (image.shape[1], image.shape[0]) != tuple(size):
        raise InputError(f"{path}: {image.shape[1]}x{image.shape[0]} pixels, but the capture's "
                         f"intrinsics (capture.json field 'intrinsics') are {size[0]}x{size[1]}")


def depth_to_png(depth_m: np.ndarray) -> np.ndarray:
    """Metres to uint16 millimetres; unknown (inf, nan, <= 0) or beyond 65.5 m is 0."""
    mm = np.where(np.isfinite(depth_m) & (depth_m > 0), np.round(depth_m * 1000.0), 0)
    return np.where(mm < 65535, mm, 0).astype(np.uint16)


def write_depth(path: Path, depth_m: np.ndarray) -> None:
    import cv2

    if not cv2.imwrite(str(path), depth_to_png(depth_m)):
        raise OSError(f"{path}: could not write the depth image")


def read_depth(path: Path, size: tuple[int, int] | None = None) -> np.ndarray:
    """uint16 millimetres to metres [H, W] float32; 0 where unknown. `size` as read_rgb's."""
    import cv2

    mm = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if mm is None or mm.dtype != np.uint16 or mm.ndim != 2:
        raise InputError(f"{path}: expected a single-channel uint16 depth PNG in millimetres")
    _check_size(path, mm, size)
    return mm.astype(np.float32) / 1000.0


def crop_box(mask: np.ndarray, pad: float = 0.15) -> tuple[int, int, int, int]:
    """A square box (x0, y0, x1, y1) in pixels around the mask's pixels, padded; it may
    reach past the image, where crops are filled with zeros."""
    ys, xs = np.nonzero(mask)
    cx, cy = (xs.min() + xs.max()) / 2, (ys.min() + ys.max()) / 2
    half = (1 + pad) * max(xs.max() - xs.min(), ys.max() - ys.min(), 8) / 2
    return (int(round(cx - half)), int(round(cy - half)), int(round(cx + half)) + 1,
            int(round(cy + half)) + 1)


def crop(image: np.ndarray, box: tuple[int, int, int, int], size: int) -> np.ndarray:
    """`image` [H, W, ...] inside `box`, zero outside the image, resized to size x size."""
    import cv2

    x0, y0, x1, y1 = box
    h, w = image.shape[:2]
    out = np.zeros((y1 - y0, x1 - x0, *image.shape[2:]), dtype=image.dtype)
    sx0, sy0, sx1, sy1 = max(x0, 0), max(y0, 0), min(x1, w), min(y1, h)
    if sx1 > sx0 and sy1 > sy0:
        out[sy0 - y0:sy1 - y0, sx0 - x0:sx1 - x0] = image[sy0:sy1, sx0:sx1]
    interpolation = cv2.INTER_AREA if out.dtype == np.uint8 else cv2.INTER_NEAREST
    return cv2.resize(out, (size, size), interpolation=interpolation)
