"""A webcam through OpenCV (`--source opencv:N`): RGB only, no poses, no calibration
(a 60 deg horizontal field of view is assumed and recorded)."""

from __future__ import annotations

import time
from typing import Any

from photoagent.errors import InputError
from photoagent.sources import CapturedFrame, CapturedFrames, guessed_intrinsics


def capture_webcam(index: int, config: dict[str, Any]) -> CapturedFrames:
    import cv2

    conf = config["capture"]
    device = cv2.VideoCapture(index)
    if not device.isOpened():
        raise InputError(f"source 'opencv:{index}': cannot open camera {index}")
    try:
        device.set(cv2.CAP_PROP_FRAME_WIDTH, config["camera"]["width"])
        device.set(cv2.CAP_PROP_FRAME_HEIGHT, config["camera"]["height"])
        frames = []
        for k in range(conf["views"]):
            ok, bgr = device.read()
            if not ok:
                raise InputError(f"source 'opencv:{index}': camera {index} gave no frame {k}")
            frames.append(CapturedFrame(bgr[..., ::-1].copy(), None, None, f"webcam frame {k}"))
            time.sleep(conf["interval_s"])
    finally:
        device.release()
    h, w = frames[0].rgb.shape[:2]
    return CapturedFrames(guessed_intrinsics(w, h), frames, metric=False, calibrated=False)
