"""The lab tools' message rendering and plot series: CameraInfo arrays, byte fields, gaps and stamps."""
import math

import numpy as np
import yaml
from diagnostic_msgs.msg import DiagnosticStatus
from sensor_msgs.msg import CameraInfo

from ibvs_tools.bag_tool import plot_series
from ibvs_tools.inspect_cli import to_readable


def test_a_camera_info_renders_as_yaml_with_plain_floats():
    info = CameraInfo(width=640, height=480, k=[518.84123456789, 0.0, 320.0, 0.0, 518.8, 240.0, 0.0, 0.0, 1.0],
                      p=np.arange(12, dtype=float).tolist(), d=[0.1, -0.2, 0.0, 0.0, 0.0])
    text = yaml.safe_dump(to_readable(info), sort_keys=False)
    loaded = yaml.safe_load(text)
    assert loaded["k"][0] == 518.841235 and loaded["width"] == 640 and loaded["d"][:2] == [0.1, -0.2]


def test_a_byte_field_is_its_number():
    readable = to_readable(DiagnosticStatus(level=DiagnosticStatus.ERROR, name="x", message="m"))
    assert readable["level"] == 2
    assert "level: 2" in yaml.safe_dump(readable)


def stamped_rows(times, key="error_norm_px"):
    return [{"log_time_s": 1000.0 + 3.0 * k, "header.stamp.sec": int(t), "header.stamp.nanosec": int(round((t % 1) * 1e9)),
             key: float(k)} for k, t in enumerate(times)]


def test_the_plot_uses_header_stamps_and_breaks_the_line_at_a_silent_gap():
    times = [10.0 + k / 30 for k in range(30)] + [20.0 + k / 30 for k in range(30)]
    xs, ys = plot_series(stamped_rows(times), ["error_norm_px"])["error_norm_px"]
    assert xs[1] == np.float64(1 / 30) or math.isclose(xs[1], 1 / 30, abs_tol=1e-6), "stamps, not log times (3 s apart)"
    gaps = [k for k, y in enumerate(ys) if math.isnan(y)]
    assert len(gaps) == 1 and len(ys) == 61
    assert math.isclose(xs[gaps[0] + 1], 10.0, abs_tol=1e-6)


def test_rows_without_a_stamp_fall_back_to_log_time_and_unknown_keys_are_left_out():
    rows = [{"log_time_s": 5.0 + k, "value": k} for k in range(5)]
    series = plot_series(rows, ["value", "absent"])
    assert list(series) == ["value"] and series["value"][0] == [0.0, 1.0, 2.0, 3.0, 4.0]
