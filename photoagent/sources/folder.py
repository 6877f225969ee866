"""A folder of images, with poses from a nerfstudio / instant-ngp transforms.json, a
COLMAP model, or none (reconstruct then estimates them). A photo set without poses may
mix cameras, sizes and orientations: each image keeps its own camera, its focal length
from EXIF where the photo has one. A `positions.json` beside the
images ({"image file name": [x, y, z]}, metres, world frame: the arm's or odometry's
camera positions) makes the estimated poses metric."""

from __future__ import annotations

import json
import logging
from pathlib import Path
from typing import Any

import numpy as np

from photoagent.errors import InputError
from photoagent.geometry import Intrinsics, colmap_to_pose, read_transforms_json
from photoagent.sources import CapturedFrame, CapturedFrames, guessed_intrinsics

log = logging.getLogger(__name__)
IMAGE_SUFFIXES = {".jpg", ".jpeg", ".png", ".bmp", ".tif", ".tiff"}


def read_folder(folder: Path, conf: dict[str, Any]) -> CapturedFrames:
    """Load the images, undistort them to a pinhole, and shrink them so the longer side is
    at most `max_image_side`. Missing or unreadable images are listed in `skipped`; fewer
    than `min_views` readable ones is an error."""
    if not folder.is_dir():
        raise InputError(f"{folder}: capture source folder not found")
    transforms = folder / "transforms.json"
    colmap = next((p for p in (folder / "sparse" / "0", folder / "sparse") if
                   (p / "cameras.bin").exists() or (p / "cameras.txt").exists()), None)
    distortion = np.zeros(4)
    if transforms.exists():
        try:
            data = json.loads(transforms.read_text())
            intrinsics, posed = read_transforms_json(data)
        except (json.JSONDecodeError, KeyError, ValueError, TypeError) as e:
            raise InputError(f"{transforms}: {type(e).__name__}: {e}") from None
        distortion = np.array([data.get(k, 0.0) for k in ("k1", "k2", "p1", "p2")], float)
        entries = [(folder / path, T) for path, T in posed]
        source = "transforms.json"
    elif colmap is not None:
        intrinsics, entries = _read_colmap(colmap, folder)
        source = f"COLMAP model {colmap.relative_to(folder)}"
    else:
        images = sorted(p for p in folder.rglob("*") if p.suffix.lower() in IMAGE_SUFFIXES)
        intrinsics, entries, source = None, [(p, None) for p in images], "images only"
    captured = _load_images(folder, entries, intrinsics, distortion, conf, source)
    positions = folder / "positions.json"
    if positions.exists():
        _attach_positions(captured, positions)
    return captured


def _attach_positions(captured: CapturedFrames, path: Path) -> None:
    try:
        data = json.loads(path.read_text())
        by_name = {str(k): np.array(v, dtype=float).reshape(3) for k, v in data.items()}
    except (json.JSONDecodeError, AttributeError, ValueError, TypeError) as e:
        raise InputError(f"{path}: expected {{\"image file name\": [x, y, z]}} ({e})") from None
    for frame in captured.frames:
        frame.position = by_name.get(frame.name, by_name.get(Path(frame.name).name))


def _read_colmap(model_dir: Path, folder: Path) -> tuple[Intrinsics, list]:
    import pycolmap

    rec = pycolmap.Reconstruction(str(model_dir))
    cameras = list(rec.cameras.values())
    if len(cameras) != 1:
        raise InputError(f"{model_dir}: expected one shared camera, found {len(cameras)}")
    cam = cameras[0]
    if cam.model.name not in ("SIMPLE_PINHOLE", "PINHOLE"):
        raise InputError(f"{model_dir}: camera model {cam.model.name} has distortion; "
                         "undistort first (colmap image_undistorter)")
    K = cam.calibration_matrix()
    intrinsics = Intrinsics(cam.width, cam.height, K[0, 0], K[1, 1], K[0, 2], K[1, 2])
    image_dir = folder / "images" if (folder / "images").is_dir() else folder
    entries = []
    for image in sorted(rec.images.values(), key=lambda im: im.name):
        pose = image.cam_from_world() if callable(image.cam_from_world) else image.cam_from_world
        entries.append((image_dir / image.name,
                        colmap_to_pose(pose.rotation.matrix(), pose.translation)))
    return intrinsics, entries


def undistorted_intrinsics(K: Intrinsics, distortion: np.ndarray) -> Intrinsics:
    """The pinhole camera of the same size whose every pixel undistorts from inside the
    distorted image (OpenCV's optimal new camera matrix at alpha 0): no black margins,
    which a world model would otherwise learn as part of the scene."""
    import cv2

    new, _ = cv2.getOptimalNewCameraMatrix(K.K, distortion, (K.width, K.height), 0)
    return Intrinsics(K.width, K.height, float(new[0, 0]), float(new[1, 1]),
                      float(new[0, 2]), float(new[1, 2]))


MIN_SIDE = 32  # px: a smaller image is no view to build a world model from (an icon)


def _damage(path: Path) -> str | None:
    """What is wrong with a JPEG or PNG whose data stop short or are corrupt (OpenCV
    decodes what it can and fills the rest grey, saying so only in a warning), or None."""
    from PIL import Image

    if path.suffix.lower() not in (".jpg", ".jpeg", ".png"):
        return None
    try:
        with Image.open(path) as image:
            image.load()
    except (OSError, SyntaxError, ValueError) as e:
        return str(e) or type(e).__name__
    return None


def _load_images(folder, entries, intrinsics, distortion, conf, source) -> CapturedFrames:
    """Posed views share the one camera their poses were calibrated with, so an image of
    another size is skipped; a photo set without poses may mix cameras, sizes and
    orientations, and each image keeps its own camera (from EXIF where it has one)."""
    import cv2

    frames, skipped = [], []
    max_side = conf["max_image_side"]
    distorted = None
    for path, T in entries:
        if not path.exists():
            skipped.append({"file": str(path), "reason": "missing"})
            log.warning("%s: listed but missing; skipped", path)
            continue
        # IMREAD_COLOR applies the EXIF orientation: a portrait photo comes out upright.
        bgr = cv2.imread(str(path), cv2.IMREAD_COLOR)
        if bgr is None:
            skipped.append({"file": str(path), "reason": "unreadable"})
            log.warning("%s: unreadable; skipped", path)
            continue
        damage = _damage(path)
        if damage and not conf["allow_damaged"]:
            raise InputError(f"{path}: a damaged image ({damage}): replace or remove it, or "
                             "set capture.allow_damaged to take it as decoded")
        if damage:
            log.warning("%s: damaged (%s); taken as decoded (capture.allow_damaged)", path,
                        damage)
        h, w = bgr.shape[:2]
        if min(h, w) < MIN_SIDE:
            skipped.append({"file": str(path), "reason": f"{w}x{h}: smaller than {MIN_SIDE} "
                                                         "px on a side"})
            log.warning("%s: %dx%d, too small; skipped", path, w, h)
            continue
        name = str(path.relative_to(folder))
        if intrinsics is None:  # a photo set: this image's own camera
            focal_35mm, model = _exif_camera(path)
            own = guessed_intrinsics(w, h, focal_35mm)
            frame = CapturedFrame(bgr[..., ::-1].copy(), None, None, name,
                                  intrinsics=own, camera=f"{model or 'unknown camera'} "
                                  f"{w}x{h}" + (f" f35={focal_35mm:g}" if focal_35mm else ""))
            frames.append(_shrunk(frame, own, max_side))
            continue
        if (w, h) != (intrinsics.width, intrinsics.height):
            skipped.append({"file": str(path), "reason": f"size {w}x{h} differs from the "
                            f"calibrated {intrinsics.width}x{intrinsics.height}"})
            continue
        if np.any(distortion):
            if distorted is None:
                distorted, intrinsics = intrinsics, undistorted_intrinsics(intrinsics,
                                                                            distortion)
            bgr = cv2.undistort(bgr, distorted.K, distortion, None, intrinsics.K)
        frames.append(_shrunk(CapturedFrame(bgr[..., ::-1].copy(), None, T, name),
                              intrinsics, max_side))
    if len(frames) < conf["min_views"]:
        listed = "; ".join(f"{s['file']} ({s['reason']})" for s in skipped[:10])
        raise InputError(f"{folder}: {len(frames)} readable images, need at least "
                         f"{conf['min_views']}" + (f"; skipped: {listed}" if listed else ""))
    if intrinsics is None:
        first = frames[0].intrinsics
        if all(f.intrinsics == first for f in frames):  # one camera after all
            for f in frames:
                f.intrinsics = None
        shared = first
    else:
        shared = frames[0].intrinsics
        for f in frames:
            f.intrinsics = None
    cameras = len({f.camera for f in frames}) if frames[0].camera else 1
    log.info("%s: %d views from %s, %d camera%s", folder, len(frames), source, cameras,
             "s" if cameras > 1 else "")
    return CapturedFrames(shared, frames, metric=False, skipped=skipped,
                          calibrated=source != "images only")


def _shrunk(frame: CapturedFrame, K: Intrinsics, max_side: int) -> CapturedFrame:
    """The frame with its longer side at most `max_side`, and its camera (`intrinsics`)
    scaled with it."""
    import cv2

    shrunk = K.within(max_side)
    if shrunk.size != K.size:
        frame.rgb = cv2.resize(frame.rgb, shrunk.size, interpolation=cv2.INTER_AREA)
    frame.intrinsics = shrunk
    return frame


def _exif_camera(path: Path) -> tuple[float | None, str | None]:
    """The 35 mm equivalent focal length (mm) and the camera's make and model from a
    photo's EXIF, None where it has none (PNGs, stripped internet photos)."""
    from PIL import Image, UnidentifiedImageError

    try:
        with Image.open(path) as image:
            exif = image.getexif()
    except (OSError, UnidentifiedImageError):
        return None, None
    focal = exif.get_ifd(0x8769).get(0xA405)  # Exif IFD: FocalLengthIn35mmFilm
    model = " ".join(str(exif[tag]).strip() for tag in (0x010F, 0x0110) if exif.get(tag))
    return (float(focal) if focal else None), (model or None)
