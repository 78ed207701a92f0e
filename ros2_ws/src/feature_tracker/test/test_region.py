"""Search windows around the last features: same features as a whole-image search, whole search when lost."""
import cv2
import numpy as np
import pytest

from feature_tracker.preprocessing import DetectionImage
from feature_tracker.region import RegionOfInterestDetector, RegionSettings
from feature_tracker.targets import TargetConfigError, make_target
from scara_driver_sim.scenario import PathSpec, Scenario
from scara_driver_sim.world import SimWorld


def rendered_sequence(part, frames, speed=0.03, direction=0.6, steps_per_frame=8):
    """Left greyscale images of the part sliding on a line (8 physics steps, 1/30 s, between frames)."""
    path = PathSpec(type="linear", speed=speed, direction=direction, length=0.2)
    world = SimWorld(Scenario(part=part, part_start=(0.262, 0.218, 0.4), path=path), renderer="tiny")
    try:
        images = []
        for _ in range(frames):
            images.append(cv2.cvtColor(world.render()[0], cv2.COLOR_RGB2GRAY))
            for _ in range(steps_per_frame):
                world.step(np.zeros(4))
        return images
    finally:
        world.close()


@pytest.mark.parametrize("part", ["aruco", "round_part"])
def test_window_search_finds_the_features_of_a_whole_search(part):
    images = rendered_sequence(part, 5)
    target = make_target(part)
    detector = RegionOfInterestDetector(make_target(part))
    searches = []
    for image in images:
        found = detector.detect(DetectionImage(image))
        searches.append(detector.last_search)
        np.testing.assert_allclose(found, target.detect(image), atol=0.02)
    assert searches == ["full"] + ["window"] * 4
    u0, v0, u1, v1 = detector.window(images[0].shape)
    assert (u1 - u0) * (v1 - v0) < 0.25 * images[0].size, "the window is a small part of the image"


def test_a_target_that_left_the_window_is_found_by_a_whole_search_in_the_same_frame():
    images = rendered_sequence("aruco", 2, speed=0.3)
    detector = RegionOfInterestDetector(make_target("aruco"), RegionSettings(margin_px=4.0, margin_fraction=0.0))
    detector.detect(DetectionImage(images[0]))
    found = detector.detect(DetectionImage(images[1]))
    assert detector.last_search == "full"
    np.testing.assert_allclose(found, make_target("aruco").detect(images[1]), atol=1e-9)


def test_lost_target_gives_nan_and_the_next_frame_is_searched_whole():
    image = rendered_sequence("aruco", 1)[0]
    detector = RegionOfInterestDetector(make_target("aruco"))
    detector.detect(DetectionImage(image))
    assert detector.window(image.shape) is not None
    assert np.isnan(detector.detect(DetectionImage(np.full_like(image, 140)))).all()
    assert detector.window(image.shape) is None
    assert np.isfinite(detector.detect(DetectionImage(image))).all() and detector.last_search == "full"


def test_scheduled_whole_searches_and_window_clipped_to_the_image():
    image = rendered_sequence("aruco", 1)[0]
    detector = RegionOfInterestDetector(make_target("aruco"), RegionSettings(full_search_every=3))
    kinds = []
    for _ in range(7):
        detector.detect(DetectionImage(image))
        kinds.append(detector.last_search)
    assert kinds == ["full", "window", "window", "full", "window", "window", "full"]
    wide = RegionOfInterestDetector(make_target("aruco"), RegionSettings(margin_px=5000.0))
    wide.detect(DetectionImage(image))
    assert wide.window(image.shape) is None, "a window as large as the image is a whole search"
    with pytest.raises(TargetConfigError):
        RegionSettings(margin_px=-1.0)
