"""The detections drawn on the reference view (detect's overlay.png): each object's box
and label, its 3D centre reprojected (a ring), the faces found in that view, and the
object's facing as an arrow."""

from __future__ import annotations

import math
from typing import Any

import cv2
import numpy as np

from photoagent.geometry import Intrinsics, project
from photoagent.perception.detect import Object3D

_PALETTE = [(230, 25, 75), (60, 180, 75), (0, 130, 200), (245, 130, 48), (145, 30, 180),
            (70, 240, 240), (240, 50, 230), (210, 245, 60), (250, 190, 190), (0, 128, 128)]
_MIN_WIDTH = 640  # smaller views are enlarged to this width, so the labels stay legible


def draw_overlay(rgb: np.ndarray, records: list[dict[str, Any]], objects: list[Object3D],
                 reference: int, T_world_cam: np.ndarray, K: Intrinsics) -> np.ndarray:
    """The reference view with its detections drawn on, [H', W', 3] uint8: `rgb` [H, W, 3]
    uint8 at the intrinsics `K`, enlarged to at least 640 pixels wide. `records` are
    detections.json's `objects` (boxes and centres normalised in the reference view), one
    for each of `objects` in order; only those in the reference view are drawn.
    `reference` is the reference view's frame index (the faces found in it are drawn) and
    `T_world_cam` [4, 4] its pose, which projects the facing arrows (world frame)."""
    image = np.ascontiguousarray(rgb).copy()
    h, w = image.shape[:2]
    scale = max(1.0, _MIN_WIDTH / w)
    image = cv2.resize(image, (round(w * scale), round(h * scale)))
    h, w = image.shape[:2]
    for n, (record, obj) in enumerate(zip(records, objects, strict=True)):
        if not record["in_reference_view"]:
            continue
        color = _PALETTE[n % len(_PALETTE)]
        x0, y0, x1, y1 = (np.array(record["bbox_xyxy"]) * [w, h, w, h]).astype(int)
        cv2.rectangle(image, (x0, y0), (x1, y1), color, 3 if record["likely_subject"] else 1)
        unsure = "" if record.get("confident", True) else "?"
        text = f"{record['id']}{unsure} ({record['label_source']})"
        cv2.putText(image, text, (x0 + 2, max(14, y0 - 4)), cv2.FONT_HERSHEY_SIMPLEX, 0.45,
                    (0, 0, 0), 3, cv2.LINE_AA)
        cv2.putText(image, text, (x0 + 2, max(14, y0 - 4)), cv2.FONT_HERSHEY_SIMPLEX, 0.45,
                    color, 1, cv2.LINE_AA)
        cu, cv_ = (np.array(record["center_uv"]) * [w, h]).astype(int)
        cv2.circle(image, (cu, cv_), 6, color, 2)
        if obj.facing_yaw is not None:
            tip = obj.box.center + 0.25 * np.array([math.cos(obj.facing_yaw),
                                                    math.sin(obj.facing_yaw), 0.0])
            uv, z = project(tip, T_world_cam, K)
            if z[0] > 0:
                tu, tv = (uv[0] * scale).astype(int)
                cv2.arrowedLine(image, (cu, cv_), (int(tu), int(tv)), color, 2, tipLength=0.25)
        for view, face in obj.faces:
            if view == reference:
                fx0, fy0, fx1, fy1 = (np.array(face.box_px) * scale).astype(int)
                cv2.rectangle(image, (fx0, fy0), (fx1, fy1), (255, 255, 255), 2)
    return image
