"""``stereo_calibrate``: stereo calibration from chessboard / ChArUco images (placeholder)."""
from __future__ import annotations

import argparse
import sys
from typing import Sequence


def main(argv: Sequence[str] | None = None) -> int:
    """Parse arguments and report that calibration is not implemented yet (exit code 2)."""
    parser = argparse.ArgumentParser(prog="stereo_calibrate", description=__doc__)
    parser.parse_args(argv)
    print("stereo_calibrate: stereo calibration is not implemented yet", file=sys.stderr)
    return 2
