"""Calibration files, stereo calibration on OpenCV's sample pairs, rectification of parallel and verged rigs."""
import glob
from pathlib import Path

import cv2
import numpy as np
import pytest
import yaml

from stereo_camera.calibrate import main as calibrate_main
from stereo_camera.calibration_io import (
    CalibrationError,
    CameraCalibration,
    StereoExtrinsics,
    load_camera_info_yaml,
    load_extrinsics_yaml,
    save_camera_info_yaml,
    save_extrinsics_yaml,
)
from stereo_camera.rectification import StereoRectifier
from stereo_camera.stereo_calibration import Board, calibrate_stereo

SAMPLES = Path(__file__).with_name("data") / "opencv_stereo_pairs"
K = np.array([[622.0, 0.0, 320.0], [0.0, 618.0, 241.0], [0.0, 0.0, 1.0]])
C920_DISTORTION = np.array([0.12, -0.26, 0.0, 0.0, 0.10])


def camera(distortion=(0.0, 0.0, 0.0, 0.0, 0.0)):
    distortion = np.array(distortion)
    return CameraCalibration("cam", 640, 480, K, "plumb_bob", distortion, np.eye(3), np.hstack([K, np.zeros((3, 1))]))




def test_calibration_on_opencv_sample_pairs():
    pairs = [(cv2.imread(p, cv2.IMREAD_GRAYSCALE), cv2.imread(p.replace("left", "right"), cv2.IMREAD_GRAYSCALE))
             for p in sorted(glob.glob(str(SAMPLES / "left*.jpg")))]
    assert len(pairs) == 13
    result = calibrate_stereo(pairs, Board(square=1.0))
    assert result.pairs_used == 13
    assert result.stereo_rms_px < 0.6 and result.left_rms_px < 0.6 and result.right_rms_px < 0.6
    assert result.extrinsics.baseline == pytest.approx(3.34, abs=0.1)
    assert result.extrinsics.translation[0] < 0.0
    assert result.epipolar_rms_px < 0.5


def test_calibrate_command_writes_loadable_files(tmp_path):
    assert calibrate_main(["--images", str(SAMPLES), "--square", "0.025", "--out", str(tmp_path)]) == 0
    left, right = load_camera_info_yaml(tmp_path / "left.yaml"), load_camera_info_yaml(tmp_path / "right.yaml")
    extrinsics = load_extrinsics_yaml(tmp_path / "extrinsics.yaml")
    assert extrinsics.baseline == pytest.approx(3.34 * 0.025, rel=0.03)
    report = yaml.safe_load((tmp_path / "calibration_report.yaml").read_text())
    assert report["pairs_used"] == 13 and len(report["rectified_pair_id"]) == 12
    assert StereoRectifier(left, right, extrinsics).baseline == pytest.approx(extrinsics.baseline, rel=1e-6)
    assert not list(tmp_path.glob(".*.tmp"))


def test_calibrate_command_fails_cleanly_without_boards(tmp_path, capsys):
    folder = tmp_path / "blank"
    folder.mkdir()
    for side in ("left", "right"):
        cv2.imwrite(str(folder / f"{side}01.png"), np.full((480, 640), 128, np.uint8))
    assert calibrate_main(["--images", str(folder), "--out", str(tmp_path / "out")]) == 1
    assert "board was found" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_camera_info_yaml_round_trip(tmp_path):
    original = camera(C920_DISTORTION)
    save_camera_info_yaml(original, tmp_path / "c.yaml")
    loaded = load_camera_info_yaml(tmp_path / "c.yaml")
    np.testing.assert_allclose(loaded.camera_matrix, K)
    np.testing.assert_allclose(loaded.distortion, C920_DISTORTION)
    assert (loaded.width, loaded.height, loaded.distortion_model) == (640, 480, "plumb_bob")


@pytest.mark.parametrize("edit, field", [
    (lambda d: d.pop("camera_matrix"), "camera_matrix"),
    (lambda d: d["camera_matrix"].update(data=[1, 2, 3]), "camera_matrix"),
    (lambda d: d["projection_matrix"].update(rows=4), "projection_matrix"),
    (lambda d: d.update(image_width="wide"), "image_width"),
    (lambda d: d.update(distortion_model="fisheye9"), "distortion_model"),
    (lambda d: d["camera_matrix"]["data"].__setitem__(0, float("nan")), "camera_matrix"),
])
def test_malformed_camera_info_names_file_and_field(tmp_path, edit, field):
    path = tmp_path / "c.yaml"
    save_camera_info_yaml(camera(), path)
    data = yaml.safe_load(path.read_text())
    edit(data)
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(CalibrationError, match=field) as error:
        load_camera_info_yaml(path)
    assert str(path) in str(error.value)


def test_missing_and_broken_files(tmp_path):
    with pytest.raises(CalibrationError, match="cannot read"):
        load_camera_info_yaml(tmp_path / "absent.yaml")
    (tmp_path / "bad.yaml").write_text("camera_matrix: [\n")
    with pytest.raises(CalibrationError, match="not valid YAML"):
        load_camera_info_yaml(tmp_path / "bad.yaml")
    save_extrinsics_yaml(StereoExtrinsics(np.diag([1.0, 1.0, 2.0]), np.array([-0.06, 0, 0])), 640, 480,
                         tmp_path / "e.yaml")
    with pytest.raises(CalibrationError, match="rotation"):
        load_extrinsics_yaml(tmp_path / "e.yaml")


def project(points, rotation, centre, distortion):
    """Pixels of world (left-frame) points in a camera at ``centre`` with orientation ``rotation``."""
    in_camera = (points - centre) @ rotation
    pixels, _ = cv2.projectPoints(in_camera, np.zeros(3), np.zeros(3), K, distortion)
    return pixels.reshape(-1, 2)


@pytest.mark.parametrize("verge_deg", [0.0, 8.0, 16.0])
def test_rectification_puts_matches_on_one_row_and_recovers_depth(verge_deg):
    half = np.deg2rad(verge_deg) / 2.0
    def ry(a):
        return np.array([[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]])
    left_rot, right_rot = ry(half), ry(-half)
    right_centre = np.array([0.06, 0.0, 0.0])
    rotation = right_rot.T @ left_rot
    translation = -right_rot.T @ right_centre
    extrinsics = StereoExtrinsics(rotation, translation)
    rectifier = StereoRectifier(camera(C920_DISTORTION), camera(C920_DISTORTION), extrinsics)
    rng = np.random.default_rng(4)
    points = np.column_stack([rng.uniform(-0.03, 0.09, 30), rng.uniform(-0.05, 0.05, 30), rng.uniform(0.15, 0.4, 30)])
    left_px = project(points, left_rot, np.zeros(3), C920_DISTORTION)
    right_px = project(points, right_rot, right_centre, C920_DISTORTION)
    left_rect, right_rect = rectifier.rectify_points("left", left_px), rectifier.rectify_points("right", right_px)
    assert np.abs(left_rect[:, 1] - right_rect[:, 1]).max() < 0.01
    depth_rect = rectifier.fx * rectifier.baseline / (left_rect[:, 0] - right_rect[:, 0])
    true_depth = ((points @ left_rot) @ rectifier.left_rotation.T)[:, 2]
    np.testing.assert_allclose(depth_rect, true_depth, rtol=1e-6)
    assert rectifier.right_projection[0, 3] == pytest.approx(-rectifier.fx * 0.06, rel=1e-6)
    rectified, raw = rectifier.rectified_calibrations(), rectifier.raw_calibrations()
    for side, rotation, projection in ((0, rectifier.left_rotation, rectifier.left_projection),
                                       (1, rectifier.right_rotation, rectifier.right_projection)):
        np.testing.assert_array_equal(rectified[side].rectification, rotation)
        np.testing.assert_array_equal(raw[side].rectification, rotation)
        np.testing.assert_array_equal(raw[side].projection, projection)
        np.testing.assert_array_equal(raw[side].camera_matrix, K)
    assert np.allclose(rectified[0].rectification, np.eye(3)) == (verge_deg == 0.0)


def test_rectified_images_move_pixels_where_the_points_say():
    extrinsics = StereoExtrinsics(np.eye(3), np.array([-0.06, 0.0, 0.0]))
    rectifier = StereoRectifier(camera(C920_DISTORTION), camera(C920_DISTORTION), extrinsics)
    raw = np.zeros((480, 640), np.uint8)
    cv2.circle(raw, (520, 400), 6, 255, -1)
    rect, _ = rectifier.rectify(raw, raw)
    moments = cv2.moments(rect.astype(np.float32))
    found = np.array([moments["m10"] / moments["m00"], moments["m01"] / moments["m00"]])
    expected = rectifier.rectify_points("left", np.array([[520.0, 400.0]]))[0]
    assert np.abs(found - expected).max() < 0.3
    with pytest.raises(CalibrationError):
        rectifier.rectify(np.zeros((240, 320), np.uint8), raw)


def test_an_ideal_parallel_rig_is_passed_through_and_any_other_is_remapped():
    square = np.array([[622.0, 0.0, 320.0], [0.0, 622.0, 241.0], [0.0, 0.0, 1.0]])
    ideal = CameraCalibration("cam", 640, 480, square, "plumb_bob", np.zeros(5), np.eye(3),
                              np.hstack([square, np.zeros((3, 1))]))
    parallel = StereoExtrinsics(np.eye(3), np.array([-0.06, 0.0, 0.0]))
    rectifier = StereoRectifier(ideal, ideal, parallel)
    assert rectifier.identity == (True, True)
    image = np.random.default_rng(1).integers(0, 256, (480, 640), dtype=np.uint8)
    left, right = rectifier.rectify(image, image)
    assert left is image and right is image
    for m1, m2 in rectifier._maps:
        np.testing.assert_array_equal(cv2.remap(image, m1, m2, cv2.INTER_LINEAR), image)
    assert StereoRectifier(camera(C920_DISTORTION), camera(C920_DISTORTION), parallel).identity == (False, False)
    toed_in = StereoExtrinsics(cv2.Rodrigues(np.array([0.0, 0.087, 0.0]))[0], np.array([-0.06, 0.0, 0.0]))
    assert StereoRectifier(ideal, ideal, toed_in).identity == (False, False)


def test_charuco_board_is_detected_with_ids():
    board = Board(kind="charuco", cols=7, rows=5, square=0.03, marker=0.022)
    image = board._charuco_board().generateImage((700, 500), marginSize=20)
    found = board.detect(image)
    assert found is not None and len(found[0]) >= 20
    assert board.object_points(found[0]).shape == (len(found[0]), 3)
