"""An Intel RealSense (D435i) through pyrealsense2: colour with depth aligned to it.

Poses come from the arm driver once one is connected; captured here without an arm, the
frames have no poses and reconstruct estimates them (and the world is not metric).
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from photoagent.errors import InputError
from photoagent.geometry import Intrinsics
from photoagent.sources import CapturedFrame, CapturedFrames


def capture_realsense(config: dict[str, Any]) -> CapturedFrames:
    try:
        import pyrealsense2 as rs
    except ImportError:
        raise InputError("source 'realsense' needs pyrealsense2: pip install -e '.[realsense]'"
                         ) from None
    camera, conf = config["camera"], config["capture"]
    pipeline = rs.pipeline()
    rs_config = rs.config()
    rs_config.enable_stream(rs.stream.color, camera["width"], camera["height"], rs.format.rgb8, 30)
    rs_config.enable_stream(rs.stream.depth, camera["width"], camera["height"], rs.format.z16, 30)
    try:
        profile = pipeline.start(rs_config)
    except RuntimeError as e:
        raise InputError(f"source 'realsense': no device could be started ({e})") from None
    try:
        depth_scale = profile.get_device().first_depth_sensor().get_depth_scale()
        align = rs.align(rs.stream.color)
        stream = profile.get_stream(rs.stream.color).as_video_stream_profile()
        i = stream.get_intrinsics()
        intrinsics = Intrinsics(i.width, i.height, i.fx, i.fy, i.ppx, i.ppy)
        for _ in range(conf["realsense_warmup_frames"]):  # let auto-exposure settle
            pipeline.wait_for_frames()
        frames = []
        for k in range(conf["views"]):
            aligned = align.process(pipeline.wait_for_frames())
            color, depth = aligned.get_color_frame(), aligned.get_depth_frame()
            rgb = np.asanyarray(color.get_data()).copy()
            depth_m = np.asanyarray(depth.get_data()).astype(np.float32) * depth_scale
            frames.append(CapturedFrame(rgb, depth_m, None, f"realsense frame {k}"))
            time.sleep(conf["interval_s"])
    finally:
        pipeline.stop()
    return CapturedFrames(intrinsics, frames, metric=False)
