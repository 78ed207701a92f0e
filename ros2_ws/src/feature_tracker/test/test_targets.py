"""Target models on rendered simulator images, against the simulator's ground truth."""

import cv2
import numpy as np
import pytest

from feature_tracker.matching import MatchingSettings, match_and_triangulate
from feature_tracker.preprocessing import DetectionImage, sharpen, wavelet_denoise
from feature_tracker.targets import (
    BlobTarget,
    RoundPartTarget,
    TargetConfigError,
    _percentile_90,
    make_target,
    refine_quad_corners,
)
from ibvs_core.image_encoding import ImageConversionError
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


def blurred_square(corners, rng, supersampling=8, blur_px=0.8, size=(120, 160)):
    """A dark quadrilateral as a camera sees it: each pixel the mean over its area (``supersampling``^2
    samples), then a Gaussian lens blur and 1 grey level of noise. Pixel (0, 0) is centred at (0, 0)."""
    k, (h, w) = supersampling, size
    fine = np.full((h * k, w * k), 230, np.uint8)
    vertices = ((corners + 0.5) * k - 0.5).reshape(-1, 1, 2)
    cv2.fillPoly(fine, [np.round(vertices * 16).astype(np.int32)], 10, shift=4)
    image = cv2.GaussianBlur(fine.reshape(h, k, w, k).mean(axis=(1, 3)), (0, 0), blur_px)
    return np.clip(np.rint(image + rng.normal(0.0, 1.0, image.shape)), 0, 255).astype(np.float32)


def test_marker_corners_are_sub_pixel_on_blurred_area_sampled_edges():
    """On edges that span a few pixels (a real lens and sensor), the edge fit is not quantized to the pixel
    in which the gradient peaks: corners of nearly axis-aligned squares at random sub-pixel positions within
    0.15 px RMS (the gradient-peak estimator it replaced: 0.38 px)."""
    rng = np.random.default_rng(1)
    errors = []
    for _ in range(60):
        angle = np.radians(rng.uniform(-3.0, 3.0))
        rotation = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
        corners = np.array([[-25.0, -25.0], [25.0, -25.0], [25.0, 25.0], [-25.0, 25.0]]) @ rotation.T + \
            np.array([80.0, 60.0]) + rng.uniform(-0.5, 0.5, 2)
        start = corners + rng.normal(0.0, 0.7, corners.shape)
        errors.append(refine_quad_corners(blurred_square(corners, rng), start) - corners)
    errors = np.array(errors)
    assert np.sqrt(np.mean(errors ** 2)) < 0.15 and np.abs(errors).max() < 0.6, np.sqrt(np.mean(errors ** 2))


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


def test_a_detection_image_converts_the_window_asked_for_and_preprocesses_the_whole_image():
    rgb = np.random.default_rng(1).integers(0, 256, (48, 64, 3), dtype=np.uint8)
    window = (10, 5, 40, 30)
    grey = cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY)
    plain = DetectionImage(rgb, "rgb8")
    np.testing.assert_array_equal(plain.grey(window), grey[5:30, 10:40])
    np.testing.assert_array_equal(plain.grey(), grey)
    assert plain.bgr(window) is None and plain.shape == (48, 64)
    np.testing.assert_array_equal(DetectionImage(rgb, "rgb8", colour=True).bgr(window), rgb[5:30, 10:40, ::-1])
    sharpened = DetectionImage(rgb, "rgb8", sharpen_amount=1.0)
    np.testing.assert_array_equal(sharpened.grey(window), sharpen(grey, 1.0)[5:30, 10:40])
    with pytest.raises(ImageConversionError):
        DetectionImage(rgb, "yuv422")


def _blob_stats(mask: np.ndarray) -> np.ndarray:
    count, _, stats, _ = cv2.connectedComponentsWithStats(mask.astype(np.uint8))
    assert count == 2, "one blob"
    return stats[1]


@pytest.mark.parametrize("diameter", [5.0, 6.0, 7.0, 8.0, 9.5, 14.0, 22.0, 40.0])
def test_the_roundness_test_takes_small_discs_as_the_detector_thresholds_them(diameter):
    """Dark discs on a light plate, area-sampled (8x8 per pixel) at 16 sub-pixel offsets, blurred and
    thresholded as the detector does: small ones fill more of their box than pi/4 (up to ~0.9)."""
    target, fine, size = RoundPartTarget(), 8, 64
    for du in np.linspace(0.0, 0.9375, 4):
        for dv in np.linspace(0.0, 0.9375, 4):
            vs, us = (np.mgrid[0:size * fine, 0:size * fine] + 0.5) / fine
            inside = (us - size / 2 - du) ** 2 + (vs - size / 2 - dv) ** 2 <= (diameter / 2) ** 2
            grey = (200.0 - 150.0 * inside.reshape(size, fine, size, fine).mean(axis=(1, 3))).astype(np.uint8)
            dark = cv2.adaptiveThreshold(cv2.GaussianBlur(grey, (3, 3), 0), 255, cv2.ADAPTIVE_THRESH_MEAN_C,
                                         cv2.THRESH_BINARY_INV, target.block_size, target.contrast)
            assert RoundPartTarget._round(_blob_stats(dark > 0)), (diameter, du, dv)


@pytest.mark.parametrize("diameter", [18.8, 21.0, 23.0])
def test_the_roundness_test_takes_point_sampled_discs(diameter):
    """A renderer without supersampling draws each pixel by its centre: the lattice can cut the disc's box
    short by more than a pixel (the round part's centre hole at 640x480, 23 px, filled 0.857 of its box)."""
    target, size = RoundPartTarget(), 64
    for du in np.linspace(0.0, 0.95, 20):
        for dv in np.linspace(0.0, 0.95, 20):
            vs, us = np.mgrid[0:size, 0:size] + 0.5
            inside = (us - size / 2 - du) ** 2 + (vs - size / 2 - dv) ** 2 <= (diameter / 2) ** 2
            grey = np.where(inside, 6, 173).astype(np.uint8)
            dark = cv2.adaptiveThreshold(cv2.GaussianBlur(grey, (3, 3), 0), 255, cv2.ADAPTIVE_THRESH_MEAN_C,
                                         cv2.THRESH_BINARY_INV, target.block_size, target.contrast)
            assert RoundPartTarget._round(_blob_stats(dark > 0)), (diameter, du, dv)


@pytest.mark.parametrize("shape", ["square 11", "square 25", "bar 24x6", "ring segment"])
def test_the_roundness_test_refuses_squares_bars_and_crescents(shape):
    mask = np.zeros((60, 60), bool)
    if shape.startswith("square"):
        side = int(shape.split()[1])
        mask[10:10 + side, 10:10 + side] = True
    elif shape.startswith("bar"):
        mask[20:26, 10:34] = True
    else:
        vs, us = np.mgrid[0:60, 0:60]
        radius = np.hypot(us - 30, vs - 30)
        mask = (radius <= 20) & (radius >= 12) & (us >= 30)
    assert not RoundPartTarget._round(_blob_stats(mask))


@pytest.mark.parametrize("size", [1, 2, 3, 10, 97, 1369])
def test_the_holes_surround_level_is_numpys_90th_percentile(size):
    rng = np.random.default_rng(size)
    for _ in range(50):
        values = rng.integers(0, 256, size).astype(float)
        assert _percentile_90(values) == pytest.approx(np.percentile(values, 90), abs=1e-9)
