"""A depth view registered to the world model (photoagent/world/registration.py), on
teddy_lab's captured depth (the D435 model's noise, holes and edges)."""

from __future__ import annotations

import math

import numpy as np
from scipy.spatial.transform import Rotation

from photoagent.artifacts import CaptureArtifact
from photoagent.config import load_config
from photoagent.geometry import Intrinsics, se3
from photoagent.images import read_depth
from photoagent.rundir import load_artifact
from photoagent.world.registration import lifted_depth, model_cloud, near_view, register_view

CONF = load_config()["execute"]["registration"]


def _views(run):
    capture = load_artifact(run, CaptureArtifact)
    K = Intrinsics.from_json(capture.intrinsics.model_dump())
    return [(read_depth(run / f.depth, capture.intrinsics.size), np.array(f.T_world_cam))
            for f in capture.frames], K


def test_a_view_off_its_belief_is_placed_where_the_model_says(scenes):
    views, K = _views(scenes["teddy_lab"])
    (depth, T_view), others = views[0], views[1:]
    model = model_cloud(lifted_depth(others, K), CONF["voxel_m"])
    # The belief 2 cm and 1 degree off where the view was taken.
    error = se3(Rotation.from_rotvec(np.radians([0.6, -0.5, 0.6])).as_matrix(),
                [0.012, -0.01, 0.012])
    found = register_view(depth, K, error @ T_view, model, CONF)
    assert found.accepted and found.fitness > 0.8, found.reason
    assert np.linalg.norm(found.T_world_cam[:3, 3] - T_view[:3, 3]) < 0.003
    turned = Rotation.from_matrix(found.T_world_cam[:3, :3] @ T_view[:3, :3].T).magnitude()
    assert math.degrees(turned) < 0.3


def test_a_view_of_something_else_is_not_believed(scenes):
    views, K = _views(scenes["teddy_lab"])
    depth, T_view = views[0]
    elsewhere = model_cloud(lifted_depth(views[1:], K) + np.array([3.0, 0.0, 0.0]),
                            CONF["voxel_m"])
    found = register_view(depth, K, T_view, elsewhere, CONF)
    assert not found.accepted and "overlap" in found.reason


def test_a_view_without_depth_is_not_registered(scenes):
    views, K = _views(scenes["teddy_lab"])
    found = register_view(np.zeros_like(views[0][0]), K, views[0][1],
                          model_cloud(lifted_depth(views[1:], K), CONF["voxel_m"]), CONF)
    assert not found.accepted and "depth pixels" in found.reason


def test_the_model_is_cut_to_where_a_view_near_the_target_can_pair_and_may_be_empty(scenes):
    """Execute builds the model only where a view near T* can meet it: registering
    there gives the whole model's answer; where the capture saw nothing near T*, the
    view is not registered (and nothing fails)."""
    views, K = _views(scenes["teddy_lab"])
    (depth, T_view), others = views[0], views[1:]
    points = lifted_depth(others, K)
    near = near_view(points, T_view, K, CONF)
    assert 0 < near.sum() < len(points)
    error = se3(Rotation.from_rotvec(np.radians([0.6, -0.5, 0.6])).as_matrix(),
                [0.012, -0.01, 0.012])
    whole = register_view(depth, K, error @ T_view, model_cloud(points, CONF["voxel_m"]), CONF)
    cut = register_view(depth, K, error @ T_view, model_cloud(points[near], CONF["voxel_m"]),
                        CONF)
    assert cut.accepted and whole.accepted
    assert np.linalg.norm(cut.T_world_cam[:3, 3] - whole.T_world_cam[:3, 3]) < 0.001
    away = T_view.copy()
    away[:3, 3] += 50.0 * away[:3, 2]  # 50 m on along its axis: nothing of the model near
    empty = model_cloud(points[near_view(points, away, K, CONF)], CONF["voxel_m"])
    found = register_view(depth, K, away, empty, CONF)
    assert not found.accepted and "no points" in found.reason
