"""``stereo_calibrate``: calibrate a stereo pair from chessboard or ChArUco views.

Input: a folder of image pairs (``left*``/``right*``) or live capture from two USB cameras. Output, in
``--out``: ``left.yaml`` and ``right.yaml`` (ROS camera_info format), ``extrinsics.yaml`` (R, T of the
right camera) and ``calibration_report.yaml`` (RMS reprojection errors, baseline, epipolar error after
rectification, calibration id). All files are written atomically.
"""
from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence
from pathlib import Path

import cv2
import yaml

from ibvs_core.files import write_atomically
from stereo_camera.calibration_io import CalibrationError, save_camera_info_yaml, save_extrinsics_yaml
from stereo_camera.rectification import StereoRectifier
from stereo_camera.sources import FileStereoSource, SourceError, UsbSettings, UsbStereoSource
from stereo_camera.stereo_calibration import Board, calibrate_stereo


def _pairs_from_folder(folder: Path) -> list:
    source = FileStereoSource(folder, loop=False)
    pairs = []
    while True:
        try:
            pairs.append(source.read()[:2])
        except SourceError:
            return pairs


def _pairs_from_cameras(args: argparse.Namespace, board: Board) -> list:
    source = UsbStereoSource(UsbSettings(left_device=args.left_device, right_device=args.right_device,
                                         side_by_side=args.side_by_side, width=args.width, height=args.height))
    pairs = []
    try:
        last = 0.0
        while len(pairs) < args.count:
            left, right, stamp = source.read()
            if stamp - last < args.interval:
                continue
            grey = [cv2.cvtColor(i, cv2.COLOR_BGR2GRAY) for i in (left, right)]
            if board.detect(grey[0]) is not None and board.detect(grey[1]) is not None:
                pairs.append((left, right))
                last = stamp
                print(f"captured pair {len(pairs)}/{args.count}", flush=True)
    finally:
        source.close()
    return pairs


def main(argv: Sequence[str] | None = None) -> int:
    """Command-line entry point; exit code 0 on success, 1 when calibration fails (reason on stderr)."""
    parser = argparse.ArgumentParser(prog="stereo_calibrate", description=__doc__.splitlines()[0])
    source = parser.add_mutually_exclusive_group(required=True)
    source.add_argument("--images", type=Path, help="folder of left*/right* image pairs")
    source.add_argument("--live", action="store_true", help="capture from two USB cameras")
    parser.add_argument("--out", type=Path, required=True, help="output folder")
    parser.add_argument("--board", choices=("chessboard", "charuco"), default="chessboard")
    parser.add_argument("--cols", type=int, default=9, help="inner corners across (chessboard) or squares (charuco)")
    parser.add_argument("--rows", type=int, default=6, help="inner corners down (chessboard) or squares (charuco)")
    parser.add_argument("--square", type=float, default=0.025, help="square size (m)")
    parser.add_argument("--marker", type=float, default=0.018, help="ChArUco marker size (m)")
    parser.add_argument("--dictionary", default="DICT_4X4_50", help="ChArUco dictionary")
    parser.add_argument("--left-device", default="/dev/video0")
    parser.add_argument("--right-device", default="/dev/video2")
    parser.add_argument("--side-by-side", action="store_true")
    parser.add_argument("--width", type=int, default=640)
    parser.add_argument("--height", type=int, default=480)
    parser.add_argument("--count", type=int, default=20, help="pairs to capture live")
    parser.add_argument("--interval", type=float, default=1.0, help="seconds between captured pairs")
    args = parser.parse_args(argv)
    board = Board(args.board, args.cols, args.rows, args.square, args.marker, args.dictionary)
    try:
        pairs = _pairs_from_folder(args.images) if args.images else _pairs_from_cameras(args, board)
        started = time.perf_counter()
        result = calibrate_stereo(pairs, board)
    except (CalibrationError, SourceError) as exc:
        print(f"stereo_calibrate: {exc}", file=sys.stderr)
        return 1
    report = result.report() | {
        "pairs_given": len(pairs), "rectified_pair_id": StereoRectifier(result.left, result.right, result.extrinsics).pair_id,
        "board": {"kind": board.kind, "cols": board.cols, "rows": board.rows, "square_m": board.square},
        "seconds": time.perf_counter() - started}
    save_camera_info_yaml(result.left, args.out / "left.yaml")
    save_camera_info_yaml(result.right, args.out / "right.yaml")
    save_extrinsics_yaml(result.extrinsics, result.left.width, result.left.height, args.out / "extrinsics.yaml")
    write_atomically(args.out / "calibration_report.yaml", yaml.safe_dump(report, sort_keys=False))
    print(yaml.safe_dump(report, sort_keys=False), end="")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
