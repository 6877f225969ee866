"""The `learned` detect backend: the geometric clusters, each named and given a facing by
the learned model (photoagent/perception/learned.py) from what every view shows of it.

A cluster is seen in a view at the pixels whose measured depth puts them on its surface:
within `SURFACE_TOLERANCE` of one of its points. That mask is dense (the points are a
sparse voxel sample) and leaves out what hides the cluster, since an occluder's pixels
lie in front of it. Each view's crop is
classified; the views vote with their probabilities weighted by the mask's size, and the
facing is the weighted circular mean of each view's world facing. Clusters given the same
name whose boxes touch are one object that the geometry cut in two (a teddy's head and
body at a depth step).
"""

from __future__ import annotations

import numpy as np

from photoagent.geometry import Intrinsics, backproject, facing_from_relative, project
from photoagent.images import crop, crop_box
from photoagent.perception.detect import Object3D, View
from photoagent.perception.geometric import Cluster
from photoagent.perception.learned import CROP, Classifier, circular_mean
from photoagent.perception.lift import robust_box

SURFACE_TOLERANCE = 0.015  # m: about the clusters' voxel spacing
TOUCHING = 0.02  # m: boxes this close belong to one object when they get the same name


def cluster_mask(cluster: Cluster, view: View, K: Intrinsics) -> np.ndarray:
    """[H, W] bool: the pixels of `view` that show the cluster's surface."""
    from scipy.spatial import cKDTree

    mask = np.zeros((K.height, K.width), bool)
    uv, z = project(cluster.points, view.T_world_cam, K)
    uv = uv[z > 0]
    if not len(uv):
        return mask
    x0, y0 = np.clip(np.floor(uv.min(0)).astype(int) - 2, 0, [K.width, K.height])
    x1, y1 = np.clip(np.ceil(uv.max(0)).astype(int) + 3, 0, [K.width, K.height])
    depth = view.depth[y0:y1, x0:x1]
    v, u = np.nonzero(np.isfinite(depth) & (depth > 0))
    if not len(u):
        return mask
    # pixel centres as photoagent/perception/lift.py's mask_points takes them
    points = backproject(np.stack([u + x0 + 0.5, v + y0 + 0.5], 1), depth[v, u],
                         view.T_world_cam, K)
    distance, _ = cKDTree(cluster.points).query(points, distance_upper_bound=SURFACE_TOLERANCE)
    mask[v[distance < SURFACE_TOLERANCE] + y0, u[distance < SURFACE_TOLERANCE] + x0] = True
    return mask


def from_learned(classifier: Classifier, clusters: list[Cluster], views: dict[int, View],
                 K: Intrinsics, min_pixels: int) -> list[Object3D]:
    """One object per cluster seen by at least `min_pixels` pixels in some view."""
    objects = []
    for cluster in clusters:
        crops, masks, seen_in, weights, truncated = [], [], [], [], []
        for index, view in views.items():
            mask = cluster_mask(cluster, view, K)
            if mask.sum() < min_pixels:
                continue
            box = crop_box(mask)
            crops.append(crop(view.rgb, box, CROP))
            masks.append(crop(mask.astype(np.uint8), box, CROP).astype(bool))
            seen_in.append(index)
            weights.append(float(mask.sum()))
            truncated.append(bool(mask[0].any() or mask[-1].any() or mask[:, 0].any()
                                  or mask[:, -1].any()))
        if not crops:
            continue
        w = np.array(weights) / np.sum(weights)
        prediction = classifier.predict(np.stack(crops), np.stack(masks),
                                        np.repeat(cluster.box.extent[None], len(crops), 0))
        votes = w @ prediction.probabilities
        best = int(np.argmax(votes))
        label = classifier.classes[best]
        facing = None
        if label in classifier.facing_classes:
            yaws = np.array([facing_from_relative(float(r), cluster.box.center,
                                                  views[i].T_world_cam)
                             for r, i in zip(prediction.facing_rel, seen_in, strict=True)])
            facing = circular_mean(yaws, w * prediction.probabilities[:, best])
        objects.append(Object3D(label, float(votes[best]), "learned", cluster.points,
                                cluster.box, seen_in, truncated=all(truncated),
                                facing_yaw=facing))
    return _merge_touching(objects)


def _gap(a: Object3D, b: Object3D) -> float:
    """The largest per-axis gap (m) between two axis-aligned boxes; <= 0 when they meet."""
    lo_a, hi_a = a.box.center - a.box.extent / 2, a.box.center + a.box.extent / 2
    lo_b, hi_b = b.box.center - b.box.extent / 2, b.box.center + b.box.extent / 2
    return float(np.max(np.maximum(lo_b - hi_a, lo_a - hi_b)))


def _merge_touching(objects: list[Object3D]) -> list[Object3D]:
    merged: list[Object3D] = []
    for o in sorted(objects, key=lambda o: -len(o.points)):
        into = next((m for m in merged if m.label == o.label and _gap(m, o) < TOUCHING), None)
        if into is None:
            merged.append(o)
            continue
        floor = float(min(into.box.center[2] - into.box.extent[2] / 2,
                          o.box.center[2] - o.box.extent[2] / 2))
        into.points = np.concatenate([into.points, o.points])
        into.box = robust_box(into.points, floor)
        into.views = sorted(set(into.views) | set(o.views))
        into.truncated = into.truncated and o.truncated
    return merged
