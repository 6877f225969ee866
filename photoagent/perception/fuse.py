"""The `learned` detect backend: objects in 3D found by the segmenter's per-pixel labels
(photoagent/perception/learned.py) fused over the views, each named by the crop
classifier (photoagent/perception/crop_classifier.py).

Every pixel some view labels as an object is lifted with its depth into voxels. Each voxel
then sums the class probabilities of every view that sees it, those whose depth at its
pixel agrees with its distance within `SURFACE_TOLERANCE`: a view that mislabels a surface
is outvoted by the others, and a view where something hides the voxel has no say. The
object voxels are grouped by DBSCAN, whatever kind each won (the pieces of one person stay
one), and the voxels on the support bridge no two objects. Each group is then seen in
each view at the pixels whose depth lies on its voxels (what hides it is left out), those
crops are classified at the camera's full resolution, and the views vote, weighted by
how much of the object each sees; a group they call no object (where the segmenter's
labels spilled onto the support, often an object's shadow) is dropped. Two things that
touch make one group: where its two main kinds lie apart and the classifier, shown each
part alone, names two different things more surely than the whole, it is two. The
facing of a kind with a front is the world yaw likeliest under the mixture of the views'
facing distributions, each turned from its camera's frame into the world's and weighted
by how much of the object the view sees and how sure it is of the kind. A kind the
instruction names but no object won goes to the object likeliest to be one, if it is
plausibly one.

Frames: points and boxes in the world frame (z up); T_world_cam OpenCV (DESIGN.md §3).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from photoagent.geometry import Intrinsics, azimuth_to_camera, backproject, project
from photoagent.images import crop, crop_box
from photoagent.perception.crop_classifier import CROP, Classifier, world_facing
from photoagent.perception.detect import Object3D, View, touches_border
from photoagent.perception.geometric import Discovery, support_below
from photoagent.perception.learned import Segmentation, Segmenter, net_inputs
from photoagent.perception.lift import box_overlap, robust_box
from photoagent.vocabulary import same_object

SURFACE_TOLERANCE = 0.02  # m: a voxel centre lies within this of the surface that made it
MASK_TOLERANCE = 0.015  # m: a pixel's surface point this near a voxel centre shows it
# Object voxels within this many cluster_eps are one group: the views leave gaps in the
# surface (where a limb meets the body, where the segmenter hesitates) wider than the
# depth clusters' reach.
GROUP_REACH = 2.0
BORDER_PX = 2  # an object this close to the image border is cut by it
# A second kind winning this share of a group's voxels may be a second object touching
# the first (`_named_parts`).
SECOND_KIND_SHARE = 0.2
SHARED_BOX = 0.5  # two parts of one group are two things only where they lie apart
NAMED_PLAUSIBLE = 0.15  # the least vote for a kind the instruction names to take its name
CANDIDATES = 3  # the likeliest kinds reported with each object (label_candidates) ...
CANDIDATE_SCORE = 0.05  # ... that the views' votes give at least this


def support_height(discovery: Discovery, views: dict[int, View], K: Intrinsics,
                   focus: np.ndarray) -> float:
    """The world height the objects at `focus` stand on: the highest mostly-filled
    horizontal plane at or below it, else the lowest surface the views see."""
    heights = [p["height"] for p in discovery.planes if p["horizontal"] and p["fill"] >= 0.5
               and p["height"] <= focus[2]]
    if heights:
        return float(max(heights))
    return float(np.quantile(np.concatenate([_lift(v, K, np.ones(v.depth[::2, ::2].shape, bool))
                                             for v in views.values()])[:, 2], 0.02))


def _lift(view: View, K: Intrinsics, keep: np.ndarray) -> np.ndarray:
    """World points [N, 3] of every other pixel of `view` where `keep` [H/2, W/2] holds
    and the depth is known."""
    z = view.depth[::2, ::2].astype(np.float64)
    v, u = np.nonzero(keep & np.isfinite(z) & (z > 0))
    return backproject(np.stack([2 * u + 0.5, 2 * v + 0.5], 1), z[v, u], view.T_world_cam, K)


def _probabilities_at(uv: np.ndarray, K: Intrinsics, segmentation: Segmentation
                      ) -> np.ndarray:
    """[N, C + 1] the segmentation's class probabilities at pixel positions uv [N, 2] of
    the view, interpolated bilinearly between cell centres: an object's edge falls between
    cells, not on a cell's border (a cell spans several camera pixels)."""
    probabilities = segmentation.probabilities
    h, w = probabilities.shape[1:]
    x = np.clip(uv[:, 0] * w / K.width - 0.5, 0, w - 1)
    y = np.clip(uv[:, 1] * h / K.height - 0.5, 0, h - 1)
    x0, y0 = np.minimum(x.astype(int), w - 2), np.minimum(y.astype(int), h - 2)
    fx, fy = x - x0, y - y0
    return ((probabilities[:, y0, x0] * (1 - fx) + probabilities[:, y0, x0 + 1] * fx) * (1 - fy)
            + (probabilities[:, y0 + 1, x0] * (1 - fx)
               + probabilities[:, y0 + 1, x0 + 1] * fx) * fy).T


def _voxel_centres(points: np.ndarray, voxel: float) -> np.ndarray:
    """The mean [M, 3] of the points [N, 3] in each occupied voxel."""
    _, inverse, counts = np.unique(np.floor(points / voxel).astype(np.int64), axis=0,
                                   return_inverse=True, return_counts=True)
    inverse = inverse.reshape(-1)
    sums = np.zeros((len(counts), 3))
    np.add.at(sums, inverse, points)
    return sums / counts[:, None]


def from_segmentation(segmenter: Segmenter, classifier: Classifier, views: dict[int, View],
                      K: Intrinsics, discovery: Discovery, focus: np.ndarray,
                      conf: dict[str, Any], min_pixels: int, named: list[str]
                      ) -> list[Object3D]:
    """Objects seen by at least `min_pixels` pixels in some view; `conf` is
    detect.discovery in world units (voxel, plane_distance, cluster_eps,
    cluster_min_points, min_cluster_points). `named`: the nouns of the instruction, which
    says these things are there (see `expect_named`)."""
    support = support_height(discovery, views, K, focus)
    segmentations = {i: segmenter.segment(net_inputs(v.rgb, v.depth, v.T_world_cam, K, support))
                     for i, v in views.items()}
    lifted = []
    for i, view in views.items():
        s = segmentations[i]
        rows, cols = np.mgrid[0:view.depth.shape[0]:2, 0:view.depth.shape[1]:2]
        at = _probabilities_at(np.stack([cols.ravel() + 0.5, rows.ravel() + 0.5], 1), K, s)
        lifted.append(_lift(view, K, (at.argmax(1) > 0).reshape(rows.shape)))
    points = np.concatenate(lifted)
    if not len(points):
        return []
    points = _voxel_centres(points, conf["voxel"])
    votes = np.zeros((len(points), len(segmenter.classes) + 1))
    for i, view in views.items():
        uv, z = project(points, view.T_world_cam, K)
        inside = np.flatnonzero((z > 0) & (uv[:, 0] >= 0) & (uv[:, 0] < K.width)
                                & (uv[:, 1] >= 0) & (uv[:, 1] < K.height))
        measured = view.depth[uv[inside, 1].astype(int), uv[inside, 0].astype(int)]
        seen = inside[np.abs(measured - z[inside]) < SURFACE_TOLERANCE]
        votes[seen] += _probabilities_at(uv[seen], K, segmentations[i])
    kind = votes.argmax(1)
    objects, object_votes = [], []
    for group in _groups(points, kind, support, conf):
        for found in _named_parts(classifier, points, group, kind, views, discovery, K,
                                  min_pixels, conf["min_cluster_points"]):
            objects.append(found[0])
            object_votes.append(found[1])
    if objects:
        expect_named(objects, np.stack(object_votes), classifier.classes, named)
    return objects


def expect_named(objects: list[Object3D], votes: np.ndarray, classes: list[str],
                 named: list[str]) -> None:
    """Name after each noun of the instruction that no object has the object the
    classifier found likeliest to be one, when it gave that at least `NAMED_PLAUSIBLE`
    (`votes` [objects, classes]): the person who asks for the banana says a banana is
    there, and the classifier's second thought is then the better guess. A noun no object
    is plausibly is left missing."""
    for noun in named:
        kinds = [c for c, name in enumerate(classes) if same_object(name, noun)]
        if not kinds or any(same_object(o.label, noun) for o in objects):
            continue
        taken = {o.label for o in objects if any(same_object(o.label, n) for n in named)}
        best, kind = max(((i, c) for i in range(len(objects)) for c in kinds
                          if objects[i].label not in taken), key=lambda ic: votes[ic],
                         default=(None, None))
        if best is not None and votes[best, kind] >= NAMED_PLAUSIBLE:
            objects[best].label, objects[best].score = classes[kind], float(votes[best, kind])


def _dbscan(points: np.ndarray, conf: dict[str, Any], eps: float) -> list[np.ndarray]:
    """Indices into `points` of each DBSCAN group of at least min_cluster_points."""
    import open3d as o3d

    if not len(points):  # no object voxel above the support, or none on it
        return []
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points))
    labels = np.asarray(cloud.cluster_dbscan(eps, conf["cluster_min_points"]))
    groups = [np.flatnonzero(labels == g) for g in range(labels.max() + 1)]
    return [g for g in groups if len(g) >= conf["min_cluster_points"]]


def _groups(points: np.ndarray, kind: np.ndarray, support: float, conf: dict[str, Any]
            ) -> list[np.ndarray]:
    """The object voxels (kind > 0) grouped, whatever kind each won: the segmenter's
    labels are least sure on small things and part by part, so they name no object and
    cut none (the crop classifier names the groups).

    The voxels within plane_distance of the support join no two objects: where the
    segmenter's labels spill onto the table around two neighbours, they would bridge them.
    Such a voxel joins an object within cluster_eps, and those with none (a napkin, a
    sheet of paper) are grouped among themselves."""
    from scipy.spatial import cKDTree

    objects = np.flatnonzero(kind > 0)
    low = points[objects, 2] - support < conf["plane_distance"]
    above, band = objects[~low], objects[low]
    groups = [above[g] for g in _dbscan(points[above], conf, GROUP_REACH * conf["cluster_eps"])]
    owner = np.full(len(points), -1)
    for n, g in enumerate(groups):
        owner[g] = n
    if len(above) and len(band):
        reach = conf["cluster_eps"]
        distance, nearest = cKDTree(points[above]).query(points[band], distance_upper_bound=reach)
        joins = distance < reach
        band_owner = owner[above[np.minimum(nearest, len(above) - 1)]]
        for n, g in enumerate(groups):
            groups[n] = np.concatenate([g, band[joins & (band_owner == n)]])
        band = band[~joins | (band_owner < 0)]
    return groups + [band[g] for g in _dbscan(points[band], conf, conf["cluster_eps"])]


def surface_mask(points: np.ndarray, view: View, K: Intrinsics) -> np.ndarray:
    """[H, W] bool: the pixels of `view` whose depth puts them within `MASK_TOLERANCE` of
    one of the object's voxel centres `points` [N, 3] world."""
    from scipy.spatial import cKDTree

    mask = np.zeros((K.height, K.width), bool)
    uv, z = project(points, view.T_world_cam, K)
    uv = uv[z > 0]
    if not len(uv):
        return mask
    x0, y0 = np.clip(np.floor(uv.min(0)).astype(int) - 2, 0, [K.width, K.height])
    x1, y1 = np.clip(np.ceil(uv.max(0)).astype(int) + 3, 0, [K.width, K.height])
    depth = view.depth[y0:y1, x0:x1]
    v, u = np.nonzero(np.isfinite(depth) & (depth > 0))
    if not len(u):
        return mask
    pixels = backproject(np.stack([u + x0 + 0.5, v + y0 + 0.5], 1), depth[v, u],
                         view.T_world_cam, K)
    near = cKDTree(points).query(pixels, distance_upper_bound=MASK_TOLERANCE)[0] < MASK_TOLERANCE
    mask[v[near] + y0, u[near] + x0] = True
    return mask


def _kind_parts(points: np.ndarray, group: np.ndarray, kind: np.ndarray, min_points: int
                ) -> list[np.ndarray] | None:
    """The group `group` (indices into `points` [N, 3]) cut in two by the two kinds its
    voxels won most (`kind` [N]), when the second won at least `SECOND_KIND_SHARE` of
    them; every other voxel goes with the nearer part. None when there is no such second
    kind or a part has fewer than `min_points` voxels."""
    from scipy.spatial import cKDTree

    counts = np.bincount(kind[group])
    counts[0] = 0  # voxels some view left as background
    first, second = np.argsort(-counts)[:2]
    if counts[second] < SECOND_KIND_SHARE * len(group):
        return None
    cores = [group[kind[group] == first], group[kind[group] == second]]
    rest = group[(kind[group] != first) & (kind[group] != second)]
    distance = [cKDTree(points[core]).query(points[rest])[0] for core in cores]
    parts = [np.concatenate([cores[0], rest[distance[0] <= distance[1]]]),
             np.concatenate([cores[1], rest[distance[0] > distance[1]]])]
    return parts if min(len(p) for p in parts) >= min_points else None


def _named_parts(classifier: Classifier, points: np.ndarray, group: np.ndarray,
                 kind: np.ndarray, views: dict[int, View], discovery: Discovery,
                 K: Intrinsics, min_pixels: int, min_points: int
                 ) -> list[tuple[Object3D, np.ndarray]]:
    """The objects of one group: itself, or its two parts by kind (`_kind_parts`) when
    they lie apart (the smaller box at most `SHARED_BOX` inside the other) and the crop
    classifier, shown each part alone, names them two different kinds, each more surely
    than it names the whole. Two things that touch (a teddy beside a book) make one group
    and the segmenter's labels tell them apart; but its labels also flicker across one
    object (half a crate called a truck), and those parts fill the same box."""
    whole = _named(classifier, points[group], views, discovery, K, min_pixels)
    parts = _kind_parts(points, group, kind, min_points)
    if parts is None:
        return [] if whole is None else [whole]
    named = [_named(classifier, points[p], views, discovery, K, min_pixels) for p in parts]
    if (all(n is not None for n in named) and named[0][0].label != named[1][0].label
            and box_overlap(named[0][0].box, named[1][0].box) <= SHARED_BOX
            and min(n[0].score for n in named) > (0.0 if whole is None else whole[0].score)):
        return named
    return [] if whole is None else [whole]


def _named(classifier: Classifier, members: np.ndarray, views: dict[int, View],
           discovery: Discovery, K: Intrinsics, min_pixels: int
           ) -> tuple[Object3D, np.ndarray] | None:
    """The object of voxel centres `members` [N, 3], named by its crops' votes, and the
    votes [classes]; None when no view sees `min_pixels` pixels of it, or when the votes
    say it is no object (a patch of the support the segmenter took for one)."""
    box = robust_box(members, support_below(members, discovery.planes))
    crops, masks, seen_in, weights, truncated = [], [], [], [], []
    for i, view in views.items():
        mask = surface_mask(members, view, K)
        if mask.sum() < min_pixels:
            continue
        window = crop_box(mask)
        crops.append(crop(view.rgb, window, CROP))
        masks.append(crop(mask.astype(np.uint8), window, CROP).astype(bool))
        seen_in.append(i)
        weights.append(float(mask.sum()))
        truncated.append(touches_border(mask, BORDER_PX))
    if not crops:
        return None
    w = np.array(weights) / np.sum(weights)
    prediction = classifier.predict(np.stack(crops), np.stack(masks),
                                    np.repeat(box.extent[None], len(crops), 0))
    votes = w @ prediction.probabilities
    best = int(np.argmax(votes))
    if best == 0:
        return None
    label = classifier.classes[best - 1]
    facing = None
    if label in classifier.facing_classes:
        azimuths = np.array([azimuth_to_camera(box.center, views[i].T_world_cam)
                             for i in seen_in])
        facing = world_facing(prediction.facing, azimuths, w * prediction.probabilities[:, best])
    ranked = np.argsort(-votes[1:])[:CANDIDATES]
    candidates = [(classifier.classes[c], float(votes[1 + c])) for c in ranked
                  if votes[1 + c] >= CANDIDATE_SCORE]
    support = int(np.sum(prediction.probabilities.argmax(1) == best))
    return Object3D(label, float(votes[best]), "learned", members, box, seen_in,
                    truncated=all(truncated), facing_yaw=facing, candidates=candidates,
                    support=support), votes[1:]
