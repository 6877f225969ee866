"""Capture sources other than the simulated world: a folder of images, a RealSense, a
webcam. Each returns the same `CapturedFrames` the capture stage writes out."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from photoagent.geometry import Intrinsics


@dataclass
class CapturedFrame:
    rgb: np.ndarray  # [H, W, 3] uint8
    depth_m: np.ndarray | None  # [H, W] float32 metres, 0 or inf where invalid
    T_world_cam: np.ndarray | None  # [4, 4]; None when the source has no poses
    name: str  # where it came from (a file name, a device frame number)
    # The camera centre [3] in the world when it is known without the orientation (the
    # arm's forward kinematics, odometry): reconstruct aligns its SfM model to these.
    position: np.ndarray | None = None
    # This frame's own camera where a photo set mixes cameras (None: the set's), and the
    # group of frames that share one physical camera (SfM fits one camera per group).
    intrinsics: Intrinsics | None = None
    camera: str | None = None


@dataclass
class CapturedFrames:
    intrinsics: Intrinsics  # the first frame's camera (every frame's, unless its own)
    frames: list[CapturedFrame]
    metric: bool  # poses and depth in metres (False: up to an unknown scale, or no poses)
    skipped: list[dict[str, Any]] = field(default_factory=list)  # what was left out, and why
    calibrated: bool = True  # False: the intrinsics are a guess (reconstruct refines them)


def guessed_intrinsics(width: int, height: int, focal_35mm: float | None = None) -> Intrinsics:
    """For an uncalibrated camera, centred: the focal length from its 35 mm equivalent
    (EXIF FocalLengthIn35mmFilm, which is defined on the diagonal of a 36 x 24 mm frame),
    else a 60 deg field of view across the longer side (portrait or landscape alike)."""
    if focal_35mm:
        f = focal_35mm * float(np.hypot(width, height)) / float(np.hypot(36.0, 24.0))
    else:
        f = 0.5 * max(width, height) / np.tan(np.radians(30))
    return Intrinsics(width, height, f, f, width / 2, height / 2)


def parse_source(text: str) -> tuple[str, str | None]:
    """`folder:DIR`, `folder DIR`, `realsense`, `opencv:N` or `sim` to (kind, argument)."""
    for sep in (":", " "):
        if sep in text:
            kind, arg = text.split(sep, 1)
            return kind.strip(), arg.strip()
    return text.strip(), None


SOURCE_KINDS = ("sim", "folder", "realsense", "opencv")


def check_source(text: str) -> None:
    """Refuse (InputError) a capture source that names no kind this project reads, a
    folder that is not one, or a webcam that is not a number, before anything runs."""
    from pathlib import Path

    from photoagent.errors import InputError

    kind, arg = parse_source(text)
    if kind not in SOURCE_KINDS:
        raise InputError(f"--source {text!r}: expected sim, folder:DIR, realsense or opencv:N")
    if kind == "folder" and (not arg or not Path(arg).expanduser().is_dir()):
        raise InputError(f"--source {text!r}: expected folder:DIR with DIR a directory of "
                         "images")
    if kind == "opencv" and arg is not None and not arg.isdigit():
        raise InputError(f"--source {text!r}: expected opencv:N, N the camera's number")


def grab_photo(spec: str, config: dict[str, Any]) -> np.ndarray:
    """One RGB frame [H, W, 3] uint8 from a live camera: `realsense` or `opencv:N`."""
    from photoagent.errors import InputError

    one = {**config, "capture": {**config["capture"], "views": 1, "interval_s": 0.0}}
    kind, arg = parse_source(spec)
    if kind == "realsense":
        from photoagent.sources.realsense import capture_realsense

        return capture_realsense(one).frames[0].rgb
    if kind == "opencv" and arg is not None and arg.isdigit():
        from photoagent.sources.webcam import capture_webcam

        return capture_webcam(int(arg), one).frames[0].rgb
    raise InputError(f"config execute.camera: expected realsense or opencv:N, got {spec!r}")
