"""Capture stamps of the sources: the driver's timestamp where there is one, else the grab time less the latency."""
import time
from pathlib import Path

import pytest

from stereo_camera.sources import FileStereoSource, capture_time

SAMPLES = Path(__file__).parent / "data" / "opencv_stereo_pairs"


def test_a_driver_timestamp_is_moved_from_the_monotonic_to_the_wall_clock():
    assert capture_time(driver_msec=99_950.0, monotonic_now=100.0, wall_now=5000.0, capture_latency=0.2) \
        == pytest.approx(5000.0 - 0.05)


@pytest.mark.parametrize("driver_msec", [0.0, -1.0, 100_500.0])
def test_without_a_usable_driver_timestamp_the_grab_time_less_the_latency_stands_in(driver_msec):
    assert capture_time(driver_msec, monotonic_now=100.0, wall_now=5000.0, capture_latency=0.03) \
        == pytest.approx(4999.97)


def test_the_files_source_stamps_a_pair_when_it_reads_it():
    source = FileStereoSource(SAMPLES, loop=False)
    before = time.time()
    left, right, captured = source.read()
    assert before <= captured <= time.time()
    assert left.shape == right.shape
