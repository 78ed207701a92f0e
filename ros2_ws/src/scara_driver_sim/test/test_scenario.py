"""Scenario files and the part's paths."""
from pathlib import Path

import numpy as np
import pytest

from scara_driver_sim.scenario import PartTrajectory, ScenarioError, load_scenario

SCENARIOS = sorted((Path(__file__).resolve().parents[1] / "config" / "scenarios").glob("*.yaml"))


@pytest.mark.parametrize("path", SCENARIOS, ids=lambda p: p.stem)
def test_shipped_scenarios_load(path):
    scenario = load_scenario(path)
    trajectory = PartTrajectory(scenario)
    poses = np.array([trajectory.pose(t) for t in np.arange(0.0, 10.0, 0.05)])
    assert np.all(np.isfinite(poses))
    steps = np.linalg.norm(np.diff(poses[:, :2], axis=0), axis=1)
    speeds = steps[steps < scenario.path.length / 2] / 0.05  # a conveyor's wrap brings a new part
    assert speeds.max() <= scenario.path.speed * 1.6 + 1e-9


def test_paths_have_their_speed_and_shape():
    base = load_scenario(next(p for p in SCENARIOS if p.stem == "static_aruco"))
    for path_type in ("linear", "circular", "figure_eight", "conveyor"):
        scenario = load_scenario(next(p for p in SCENARIOS if p.stem == path_type))
        trajectory = PartTrajectory(scenario)
        t = np.arange(0.0, 2.0, 0.01)
        poses = np.array([trajectory.pose(x) for x in t])
        mean_speed = np.linalg.norm(np.diff(poses[:, :2], axis=0), axis=1).sum() / 2.0
        assert mean_speed == pytest.approx(scenario.path.speed, rel=0.05), path_type
    assert PartTrajectory(base).pose(5.0) == base.part_start


def test_random_walk_is_seeded_and_bounded():
    scenario = load_scenario(next(p for p in SCENARIOS if p.stem == "random_walk"))
    first = [PartTrajectory(scenario).pose(t) for t in (1.0, 5.0, 20.0)]
    assert first == [PartTrajectory(scenario).pose(t) for t in (1.0, 5.0, 20.0)]
    xmin, ymin, xmax, ymax = scenario.path.bounds
    poses = np.array([PartTrajectory(scenario).pose(t)[:2] for t in np.arange(0, 30, 0.5)])
    assert poses[:, 0].min() >= xmin and poses[:, 0].max() <= xmax
    assert poses[:, 1].min() >= ymin and poses[:, 1].max() <= ymax


@pytest.mark.parametrize("text, field", [
    ("path: {type: spiral}", "path.type"),
    ("part: box", "part must be"),
    ("camera: {fx: -1}", "focal"),
    ("robot_start: [0, 0]", "robot_start"),
    ("speed: 3", "unknown field"),
    ("path: {speed: .nan}", "path.speed"),
    ("camera: [1, 2]", "camera"),
    ("{{{", "not valid YAML"),
])
def test_malformed_scenarios_name_the_bad_field(tmp_path, text, field):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(ScenarioError, match=field) as error:
        load_scenario(path)
    assert str(path) in str(error.value)
