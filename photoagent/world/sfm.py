"""Initial points for RGB views: pycolmap SIFT features and exhaustive matching, then
triangulation with the poses held fixed (COLMAP's point triangulator) when the views have
poses, or incremental SfM when they have none."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from photoagent.errors import InputError
from photoagent.geometry import Intrinsics, colmap_to_pose, matrix_to_quat_wxyz, pose_to_colmap


@dataclass
class Triangulated:
    points: np.ndarray  # [N, 3] world
    colors: np.ndarray  # [N, 3] in [0, 1]
    registered: int  # images with at least one triangulated observation
    reprojection_error_px: float


# With the poses known, each view is matched only with the views most like it: exhaustive
# matching costs the square of the views (the fox's 49: 1176 pairs, 39 s of a 3 min budget).
KNOWN_POSE_NEIGHBOURS = 10


def triangulate_known_poses(
    image_dir: Path, names: list[str], poses: list[np.ndarray], K: Intrinsics, work: Path,
    max_image_size: int = 1024,
) -> Triangulated:
    """Triangulate SIFT matches of `names` (files in `image_dir`) seen from `poses`
    (T_world_cam) with the shared pinhole `K`. `work` holds COLMAP's database and models."""
    import pycolmap

    database = _features_and_matches(image_dir, names, [K] * len(names), ["shared"] * len(names),
                                     work, max_image_size,
                                     overlapping_pairs(names, poses, KNOWN_POSE_NEIGHBOURS))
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


@dataclass
class Estimated(Triangulated):
    poses: dict[str, np.ndarray]  # image name -> T_world_cam, for the registered views
    cameras: dict[str, Intrinsics]  # image name -> its camera, as given or as refined
    frame: str  # "aligned" (Sim(3) onto the given camera locations) or "normalised"
    alignment_rms_m: float | None  # camera-centre residual after the alignment


def structure_from_motion(image_dir: Path, names: list[str], cameras: list[Intrinsics],
                          groups: list[str], work: Path, min_registered: int,
                          refine_intrinsics: bool,
                          locations: dict[str, np.ndarray] | None = None,
                          max_image_size: int = 1024,
                          progress: Callable[[], None] | None = None) -> Estimated:
    """Incremental SfM over `names` (files in `image_dir`), image i seen by `cameras[i]`;
    images with the same `groups[i]` share one camera (one physical camera at one image
    size), so bundle adjustment fits one calibration per group. With camera `locations`
    (image name -> [3] world position, from the arm or odometry) for at least 3 registered
    views, the model is moved by the Sim(3) that best maps its camera centres onto them, so
    it is metric and in the world frame. Otherwise it is put in a normalised frame (the
    scale convention, as the views alone give no metric scale): z along the cameras' mean
    up direction, the origin at the points' median, and a median camera distance of 1. The
    focal lengths stay fixed unless `refine_intrinsics` (guessed calibrations). `progress`
    is called once per registered image."""
    import pycolmap

    database = _features_and_matches(image_dir, names, cameras, groups, work, max_image_size)
    options = pycolmap.IncrementalPipelineOptions()
    options.ba_refine_focal_length = refine_intrinsics
    options.ba_refine_principal_point = False
    options.ba_refine_extra_params = False
    (work / "sfm").mkdir(exist_ok=True)
    callbacks = {} if progress is None else {"next_image_callback": progress}
    models = pycolmap.incremental_mapping(database, image_dir, work / "sfm", options=options,
                                          **callbacks)
    if not models:
        raise InputError(f"{image_dir}: SfM registered no images (too little overlap or "
                         "texture)")
    best = max(models.values(), key=lambda r: r.num_reg_images())
    if best.num_reg_images() < min_registered:
        raise InputError(f"{image_dir}: SfM registered {best.num_reg_images()} of {len(names)} "
                         f"images, need at least {min_registered}")
    poses, fitted = {}, {}
    given = dict(zip(names, cameras, strict=True))
    for image in best.images.values():
        if image.has_pose:
            pose = image.cam_from_world()
            poses[image.name] = colmap_to_pose(pose.rotation.matrix(), pose.translation)
            fitted[image.name] = _intrinsics_of(best.cameras[image.camera_id], given[image.name])
    points3d = list(best.points3D.values())
    points = np.array([p.xyz for p in points3d], dtype=np.float64)
    located = [name for name in poses if locations and name in locations]
    if len(located) >= 3:
        S = _aligning_similarity([poses[n][:3, 3] for n in located],
                                 [locations[n] for n in located], image_dir)
        frame = "aligned"
    else:
        S = _normalising_similarity(points, list(poses.values()))
        frame = "normalised"
    scale = np.cbrt(np.linalg.det(S[:3, :3]))
    aligned = {name: _apply_similarity(S, scale, T) for name, T in poses.items()}
    residual = (float(np.sqrt(np.mean([np.sum((aligned[n][:3, 3] - locations[n]) ** 2)
                                       for n in located]))) if frame == "aligned" else None)
    return Estimated(
        points=(points @ S[:3, :3].T + S[:3, 3]).astype(np.float32),
        colors=np.array([p.color for p in points3d], dtype=np.float32) / 255.0,
        registered=len(poses),
        reprojection_error_px=float(best.compute_mean_reprojection_error()),
        poses=aligned,
        cameras=fitted,
        frame=frame,
        alignment_rms_m=residual,
    )


def _intrinsics_of(camera, K: Intrinsics) -> Intrinsics:
    """A COLMAP camera as our Intrinsics, of the size `K` gives."""
    M = camera.calibration_matrix()
    return Intrinsics(K.width, K.height, float(M[0, 0]), float(M[1, 1]), float(M[0, 2]),
                      float(M[1, 2]))


def _aligning_similarity(centres: list[np.ndarray], locations: list[np.ndarray],
                         image_dir: Path) -> np.ndarray:
    """The Sim(3) [4, 4] (scale times rotation, translation) taking SfM camera centres to
    the given world locations, by COLMAP's closed-form estimate."""
    import pycolmap

    sim3 = pycolmap.estimate_sim3d(np.asarray(centres, float), np.asarray(locations, float))
    if sim3 is None:
        raise InputError(f"{image_dir}: the SfM cameras cannot be aligned to the given "
                         "camera locations (are the locations collinear?)")
    S = np.eye(4)
    S[:3] = sim3.matrix()
    return S


def _normalising_similarity(points: np.ndarray, poses: list[np.ndarray]) -> np.ndarray:
    up = np.mean([-T[:3, 1] for T in poses], axis=0)
    up /= np.linalg.norm(up)
    axis = np.cross(up, [0.0, 0.0, 1.0])
    sin, cos = np.linalg.norm(axis), float(np.dot(up, [0.0, 0.0, 1.0]))
    if sin < 1e-9:
        R = np.eye(3) if cos > 0 else np.diag([1.0, -1.0, -1.0])
    else:
        k = axis / sin
        Kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
        R = np.eye(3) + sin * Kx + (1 - cos) * Kx @ Kx
    center = np.median(points, axis=0)
    distance = np.median([np.linalg.norm(T[:3, 3] - center) for T in poses])
    s = 1.0 / max(distance, 1e-9)
    S = np.eye(4)
    S[:3, :3] = s * R
    S[:3, 3] = -s * R @ center
    return S


def _apply_similarity(S: np.ndarray, scale: float, T: np.ndarray) -> np.ndarray:
    """A camera pose moved by the similarity S (rotation stays orthonormal)."""
    out = np.eye(4)
    out[:3, :3] = (S[:3, :3] / scale) @ T[:3, :3]
    out[:3, 3] = S[:3, :3] @ T[:3, 3] + S[:3, 3]
    return out


def overlapping_pairs(names: list[str], poses: list[np.ndarray], neighbours: int
                      ) -> list[tuple[str, str]]:
    """The image pairs likely to overlap: each of `names` with the `neighbours` others
    nearest by the angle between their optical axes (radians) plus the distance between
    their cameras (in median camera distances); `poses` are T_world_cam [4, 4]."""
    centres = np.stack([T[:3, 3] for T in poses])
    axes = np.stack([T[:3, 2] for T in poses])
    distance = np.linalg.norm(centres[:, None] - centres[None], axis=2)
    scale = float(np.median(distance[np.triu_indices(len(names), 1)])) or 1.0
    cost = np.arccos(np.clip(axes @ axes.T, -1.0, 1.0)) + distance / scale
    np.fill_diagonal(cost, np.inf)
    pairs = {tuple(sorted((i, int(j)))) for i in range(len(names))
             for j in np.argsort(cost[i])[:neighbours]}
    return [(names[i], names[j]) for i, j in sorted(pairs)]


def _features_and_matches(image_dir: Path, names: list[str], cameras: list[Intrinsics],
                          groups: list[str], work: Path, max_image_size: int,
                          pairs: list[tuple[str, str]] | None = None) -> Path:
    """A COLMAP database with SIFT features of `names`, one PINHOLE camera per group of
    `groups` (image i's calibration `cameras[i]`), and matches of the image `pairs`
    (None: every pair)."""
    import pycolmap

    work.mkdir(parents=True, exist_ok=True)
    database = work / "database.db"
    database.unlink(missing_ok=True)
    extraction = pycolmap.FeatureExtractionOptions()
    extraction.max_image_size = max_image_size
    members: dict[str, list[int]] = {}
    for i, group in enumerate(groups):
        members.setdefault(group, []).append(i)
    for indices in members.values():  # each call makes one camera for its images
        K = cameras[indices[0]]
        reader = pycolmap.ImageReaderOptions()
        reader.camera_model = "PINHOLE"
        reader.camera_params = f"{K.fx},{K.fy},{K.cx},{K.cy}"
        pycolmap.extract_features(database, image_dir, image_names=[names[i] for i in indices],
                                  camera_mode=pycolmap.CameraMode.SINGLE,
                                  reader_options=reader, extraction_options=extraction)
    if pairs is None:
        pycolmap.match_exhaustive(database)
    else:
        listed = work / "pairs.txt"
        listed.write_text("".join(f"{a} {b}\n" for a, b in pairs))
        pycolmap.match_image_pairs(database, pairing_options=pycolmap.ImportedPairingOptions(
            match_list_path=str(listed)))
    return database
