"""Faces with OpenCV's Haar cascades (frontal and profile; opencv-python-headless < 5
ships them) and a head-yaw estimate, and the facing direction of a subject in the world
from its faces across views.

Head yaw is in the camera's terms: 0 faces the camera, positive turns the face toward the
image's right (+x), +-90 deg is a profile.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cache

import numpy as np

PROFILE_YAW_DEG = 75.0  # what a profile-cascade hit means
# OpenCV's profile cascade finds faces turned toward the image's left; mirrored images
# give the ones turned right.
PROFILE_CASCADE_SIGN = -1.0


@dataclass(frozen=True)
class Face:
    box_px: tuple[int, int, int, int]  # x0, y0, x1, y1
    yaw_deg: float  # head yaw, camera terms (module docstring)
    kind: str  # frontal or profile


@cache
def _cascade(name: str):
    import cv2

    cascade = cv2.CascadeClassifier(cv2.data.haarcascades + name)
    if cascade.empty():
        raise RuntimeError(f"OpenCV's {name} is missing from cv2.data.haarcascades")
    return cascade


def detect_faces(rgb: np.ndarray, min_size_px: int = 24) -> list[Face]:
    """Faces in an RGB image [H, W, 3] uint8, frontal first; a profile overlapping a
    frontal face is dropped."""
    import cv2

    gray = cv2.equalizeHist(cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY))
    size = (min_size_px, min_size_px)
    faces = [Face((x, y, x + w, y + h), _frontal_yaw(gray[y:y + h, x:x + w]), "frontal")
             for x, y, w, h in _cascade("haarcascade_frontalface_default.xml")
             .detectMultiScale(gray, 1.1, 5, minSize=size)]
    width = gray.shape[1]
    for mirrored in (False, True):
        image = gray[:, ::-1] if mirrored else gray
        sign = PROFILE_CASCADE_SIGN * (-1.0 if mirrored else 1.0)
        for x, y, w, h in _cascade("haarcascade_profileface.xml").detectMultiScale(
                image, 1.1, 5, minSize=size):
            box = (width - x - w, y, width - x, y + h) if mirrored else (x, y, x + w, y + h)
            if all(_iou(box, f.box_px) < 0.3 for f in faces):
                faces.append(Face(box, sign * PROFILE_YAW_DEG, "profile"))
    return faces


def _frontal_yaw(face_gray: np.ndarray) -> float:
    """A frontal face's yaw from where its eyes sit: turning the head moves the eyes'
    midpoint toward the side it turns to, by about sin(yaw) of the half face width."""
    h, w = face_gray.shape
    eyes = _cascade("haarcascade_eye.xml").detectMultiScale(face_gray[: h // 2], 1.1, 4)
    if len(eyes) < 2:
        return 0.0
    two = sorted(eyes, key=lambda e: -e[2] * e[3])[:2]
    middle = np.mean([x + ew / 2 for x, _, ew, _ in two])
    offset = float(np.clip((middle - w / 2) / (w / 4), -1.0, 1.0))
    return math.degrees(math.asin(offset)) * 0.5  # eyes cover half the face: damped


def facing_yaw_world(head_yaw_deg: float, T_world_cam: np.ndarray) -> float:
    """The world yaw (radians, about z) the face points along, from a head yaw seen by
    the camera `T_world_cam`: 0 means toward the camera."""
    yaw = math.radians(head_yaw_deg)
    direction_cam = np.array([math.sin(yaw), 0.0, -math.cos(yaw)])
    direction = T_world_cam[:3, :3] @ direction_cam
    return math.atan2(direction[1], direction[0])


def mean_yaw(yaws: list[float]) -> float:
    """The circular mean of angles in radians."""
    return math.atan2(sum(math.sin(a) for a in yaws), sum(math.cos(a) for a in yaws))


def _iou(a: tuple[int, ...], b: tuple[int, ...]) -> float:
    ix = max(0, min(a[2], b[2]) - max(a[0], b[0]))
    iy = max(0, min(a[3], b[3]) - max(a[1], b[1]))
    inter = ix * iy
    union = (a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - inter
    return inter / union if union else 0.0
