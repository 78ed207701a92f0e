"""Target models on rendered simulator images, against the simulator's ground truth."""

import cv2
import numpy as np
import pytest

from feature_tracker.matching import MatchingSettings, match_and_triangulate
from feature_tracker.preprocessing import sharpen, wavelet_denoise
from feature_tracker.targets import BlobTarget, TargetConfigError, make_target
from scara_description.transforms import invert_transform
from scara_driver_sim.scenario import Scenario
from scara_driver_sim.world import SimWorld


def rendered(part, yaw=0.4, position=(0.268, 0.223)):
    world = SimWorld(Scenario(part=part, part_start=(*position, yaw)), renderer="tiny")
    try:
        left, right = world.render()
        poses = world.camera_poses()
        truth = []
        for pose in poses:
            inverse = invert_transform(pose)
            truth.append(world.camera.project(world.part_feature_points() @ inverse[:3, :3].T + inverse[:3, 3]))
        depth = (world.part_feature_points() @ invert_transform(poses[0])[:3, :3].T + invert_transform(poses[0])[:3, 3])
        return ([cv2.cvtColor(i, cv2.COLOR_RGB2GRAY) for i in (left, right)], truth, depth, world.camera,
                world.rig.baseline)
    finally:
        world.close()


@pytest.mark.parametrize("part, tolerance", [("aruco", 0.8), ("round_part", 0.25)])
@pytest.mark.parametrize("yaw", [0.4, 2.5, -1.9])
def test_features_are_found_in_model_order_at_their_true_pixels(part, tolerance, yaw):
    images, truth, points, camera, baseline = rendered(part, yaw)
    target = make_target(part)
    for grey, expected in zip(images, truth):
        found = target.detect(grey)
        assert found.shape == (len(target.feature_names), 2)
        assert np.abs(found - expected).max() < tolerance, found - expected
    features, reasons = match_and_triangulate(target.detect(images[0]), target.detect(images[1]), camera, baseline,
                                              MatchingSettings())
    assert features.valid.all() and not reasons
    np.testing.assert_allclose(features.points, points, atol=2e-3)


@pytest.mark.parametrize("part", ["aruco", "round_part"])
def test_partly_occluded_or_absent_target_gives_no_guess(part):
    images, truth, *_ = rendered(part)
    target = make_target(part)
    occluded = images[0].copy()
    u, v = truth[0][1]
    cv2.rectangle(occluded, (int(u) - 12, int(v) - 12), (int(u) + 12, int(v) + 12), 140, -1)
    assert np.isnan(target.detect(occluded)).all()
    assert np.isnan(target.detect(np.full_like(images[0], 140))).all()


def test_blob_centroid_and_bad_configuration():
    image = np.full((120, 160, 3), 200, np.uint8)
    cv2.circle(image, (97, 41), 9, (0, 0, 230), -1)
    centroid = BlobTarget().detect(image[:, :, 1], image)
    np.testing.assert_allclose(centroid[0], [97, 41], atol=0.1)
    blank = np.full((50, 50, 3), 200, np.uint8)
    assert np.isnan(BlobTarget().detect(blank[:, :, 0], blank)).all()
    with pytest.raises(TargetConfigError, match="colour"):
        BlobTarget().detect(blank[:, :, 0])
    with pytest.raises(TargetConfigError):
        BlobTarget(hsv_low=(50, 0, 0), hsv_high=(10, 255, 255))
    with pytest.raises(TargetConfigError):
        make_target("aruco", dictionary="DICT_NOPE")
    with pytest.raises(TargetConfigError):
        make_target("hexagon")


def test_preprocessing_denoises_and_sharpens():
    rng = np.random.default_rng(0)
    clean = np.full((240, 320), 120, np.uint8)
    clean[:, 160:] = 200
    noisy = np.clip(clean + rng.normal(0, 8, clean.shape), 0, 255).astype(np.uint8)
    denoised = wavelet_denoise(noisy)
    assert denoised.shape == noisy.shape and denoised.dtype == np.uint8
    flat = (slice(20, 220), slice(20, 140))
    assert denoised[flat].std() < 0.6 * noisy[flat].std()
    edge = cv2.GaussianBlur(clean, (0, 0), 2.0)
    assert np.abs(np.diff(sharpen(edge, 1.0).astype(float), axis=1)).max() > np.abs(np.diff(edge.astype(float),
                                                                                           axis=1)).max()
