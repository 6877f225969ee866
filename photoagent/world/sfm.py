"""Initial points for RGB views with known poses: pycolmap SIFT features, exhaustive
matching, and triangulation with the poses held fixed (COLMAP's point triangulator)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from photoagent.errors import InputError
from photoagent.geometry import Intrinsics, matrix_to_quat_wxyz, pose_to_colmap


@dataclass
class Triangulated:
    points: np.ndarray  # [N, 3] world
    colors: np.ndarray  # [N, 3] in [0, 1]
    registered: int  # images with at least one triangulated observation
    reprojection_error_px: float


def triangulate_known_poses(
    image_dir: Path, names: list[str], poses: list[np.ndarray], K: Intrinsics, work: Path,
    max_image_size: int = 1024,
) -> Triangulated:
    """Triangulate SIFT matches of `names` (files in `image_dir`) seen from `poses`
    (T_world_cam) with the shared pinhole `K`. `work` holds COLMAP's database and models."""
    import pycolmap

    work.mkdir(parents=True, exist_ok=True)
    database = work / "database.db"
    database.unlink(missing_ok=True)
    reader = pycolmap.ImageReaderOptions()
    reader.camera_model = "PINHOLE"
    reader.camera_params = f"{K.fx},{K.fy},{K.cx},{K.cy}"
    extraction = pycolmap.FeatureExtractionOptions()
    extraction.max_image_size = max_image_size
    pycolmap.extract_features(database, image_dir, image_names=names,
                              camera_mode=pycolmap.CameraMode.SINGLE, reader_options=reader,
                              extraction_options=extraction)
    pycolmap.match_exhaustive(database)
    # The model with the given poses, under the database's image and camera ids.
    db = pycolmap.Database.open(str(database))
    try:
        images = db.read_all_images()
    finally:
        db.close()
    pose_of = dict(zip(names, poses, strict=True))
    model = work / "posed"
    model.mkdir(exist_ok=True)
    (model / "cameras.txt").write_text(
        f"1 PINHOLE {K.width} {K.height} {K.fx} {K.fy} {K.cx} {K.cy}\n")
    lines = []
    for image in images:
        R, t = pose_to_colmap(pose_of[image.name])
        q = matrix_to_quat_wxyz(R)
        lines += [f"{image.image_id} {q[0]} {q[1]} {q[2]} {q[3]} {t[0]} {t[1]} {t[2]} "
                  f"{image.camera_id} {image.name}", ""]
    (model / "images.txt").write_text("\n".join(lines) + "\n")
    (model / "points3D.txt").write_text("")
    triangulated_dir = work / "triangulated"
    triangulated_dir.mkdir(exist_ok=True)
    reconstruction = pycolmap.triangulate_points(pycolmap.Reconstruction(str(model)), database,
                                                 image_dir, triangulated_dir)
    points3d = list(reconstruction.points3D.values())
    if len(points3d) < 100:
        raise InputError(f"{image_dir}: triangulation with the given poses found only "
                         f"{len(points3d)} points: the views do not overlap, or the poses are "
                         "wrong")
    seen = {e.image_id for p in points3d for e in p.track.elements}
    return Triangulated(
        points=np.array([p.xyz for p in points3d], dtype=np.float32),
        colors=np.array([p.color for p in points3d], dtype=np.float32) / 255.0,
        registered=len(seen),
        reprojection_error_px=float(reconstruction.compute_mean_reprojection_error()),
    )
