"""Scenarios of the simulator: where the robot starts, which part moves how, what the cameras are.

A scenario is a YAML file (see ``config/scenarios/*.yaml``); a user writes a new one without code. The
part moves on the table plane; its pose at scenario time ``t`` is ``(x, y, yaw)`` in the robot's base
frame (metres, radians). Path types:

- ``static``: stays at ``start``;
- ``linear``: from ``start`` along ``direction`` (rad) at ``speed`` (m/s), back and forth over ``length``;
- ``circular``: on a circle of ``radius`` around ``centre`` at ``speed``, the part turning with the path
  unless ``turn_with_path`` is false (a SCARA's wrist cannot follow many turns);
- ``figure_eight``: a Lissajous 1:2 figure of half-size ``radius`` around ``centre`` at mean ``speed``;
- ``conveyor``: along ``direction`` at ``speed`` from ``start``, restarting after ``length``;
- ``random_walk``: seeded, smooth (an Ornstein-Uhlenbeck velocity of scale ``speed``), kept in ``bounds``.

``phase`` (s) starts the path that far into its course (trials draw it from their seed: parts arrive at
any point of their cycle).

The fixture ``(x, y, yaw)`` has a marker plate beside it (ArUco id 1 of the part's dictionary) at
``fixture_marker`` ``(dx, dy)`` in the fixture's frame: the features the robot servoes on to place.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np

from ibvs_core.errors import IbvsInputError
from ibvs_core.files import read_yaml_mapping
from scara_description.camera import PinholeCamera
from scara_description.stereo_rig import StereoRig

PATH_TYPES = ("static", "linear", "circular", "figure_eight", "conveyor", "random_walk")
PART_TYPES = ("aruco", "round_part")
FIGURE_EIGHT_MEAN_SPEED = 0.97040  # mean |d/dt (sin t, sin(2t)/2)| over a period, per unit radius and rate


class ScenarioError(IbvsInputError):
    """A scenario file or field is malformed (the message names the file and the field)."""


@dataclass(frozen=True)
class PathSpec:
    """How the part moves."""

    type: str = "static"
    speed: float = 0.0
    direction: float = 0.0
    length: float = 0.1
    radius: float = 0.05
    centre: tuple[float, float] = (0.268, 0.223)
    bounds: tuple[float, float, float, float] = (0.22, 0.18, 0.30, 0.26)
    yaw_rate: float = 0.0
    turn_with_path: bool = True
    phase: float = 0.0

    def period(self) -> float | None:
        """Seconds after which a periodic path repeats itself (``None``: static or random walk)."""
        if self.speed <= 0.0:
            return None
        return {"linear": 2.0 * self.length / self.speed, "conveyor": self.length / self.speed,
                "circular": 2.0 * math.pi * self.radius / self.speed,
                "figure_eight": 2.0 * math.pi * self.radius * FIGURE_EIGHT_MEAN_SPEED / self.speed}.get(self.type)


SMALL_CAMERA = {"width": 320, "height": 240, "fx": 311.0, "fy": 311.0, "cx": 160.0, "cy": 120.5}
"""The camera settings of a 320x240 scenario (fast trials and tests): half the C920-like default."""


@dataclass(frozen=True)
class CameraSpec:
    """The simulated stereo rig and its images."""

    width: int = 640
    height: int = 480
    fx: float = 622.0
    fy: float = 622.0
    cx: float = 320.0
    cy: float = 241.0
    baseline: float = 0.06
    verge_angle: float = 0.0
    distortion: tuple[float, float, float, float, float] = (0.0, 0.0, 0.0, 0.0, 0.0)
    noise_std: float = 0.0
    fps: float = 30.0
    supersampling: int = 1

    def rig(self) -> StereoRig:
        """The stereo rig these settings describe, on the flange's default mount."""
        return StereoRig(camera=PinholeCamera(self.fx, self.fy, self.cx, self.cy, self.width, self.height),
                         baseline=self.baseline, verge_angle=self.verge_angle)


@dataclass(frozen=True)
class Scenario:
    """Everything the simulator needs to set up and replay a trial."""

    name: str = "static"
    robot_start: tuple[float, float, float, float] = (0.2, 1.5, 0.05, 0.3)
    part: str = "aruco"
    part_start: tuple[float, float, float] = (0.268, 0.223, 0.4)
    path: PathSpec = field(default_factory=PathSpec)
    camera: CameraSpec = field(default_factory=CameraSpec)
    fixture: tuple[float, float, float] = (0.05, 0.33, 0.0)
    fixture_marker: tuple[float, float] = (0.0, -0.06)
    latency: float = 0.0
    seed: int = 0


def _build(cls: type, data: Any, where: str) -> Any:
    if not isinstance(data, dict):
        raise ScenarioError(f"{where}: expected a mapping, got {type(data).__name__}")
    known = {f.name: f for f in fields(cls)}
    unknown = sorted(set(data) - set(known))
    if unknown:
        raise ScenarioError(f"{where}: unknown field(s) {unknown}; known: {sorted(known)}")
    values = {}
    for name, value in data.items():
        default = getattr(cls(), name)
        if isinstance(default, (PathSpec, CameraSpec)):
            values[name] = _build(type(default), value, f"{where}.{name}")
            continue
        try:
            if isinstance(default, tuple):
                value = tuple(float(v) for v in value)
                if len(value) != len(default):
                    raise ValueError(f"expected {len(default)} numbers")
            elif isinstance(default, bool):
                if not isinstance(value, bool):
                    raise ValueError("expected true or false")
            elif isinstance(default, str):
                value = str(value)
            elif isinstance(default, int):
                value = int(value)
            else:
                value = float(value)
        except (TypeError, ValueError) as exc:
            raise ScenarioError(f"{where}.{name}: bad value {value!r} ({exc})") from exc
        if isinstance(value, float) and not math.isfinite(value) or \
                isinstance(value, tuple) and not all(math.isfinite(v) for v in value):
            raise ScenarioError(f"{where}.{name}: must be finite")
        values[name] = value
    return cls(**values)


def validate(scenario: Scenario, where: str = "scenario") -> Scenario:
    """Check ranges and choices; returns the scenario."""
    checks = [
        (scenario.part in PART_TYPES, f"part must be one of {PART_TYPES}"),
        (scenario.path.type in PATH_TYPES, f"path.type must be one of {PATH_TYPES}"),
        (scenario.path.speed >= 0.0, "path.speed must be >= 0"),
        (scenario.path.phase >= 0.0, "path.phase must be >= 0"),
        (scenario.path.radius > 0.0 and scenario.path.length > 0.0, "path.radius and path.length must be > 0"),
        (scenario.camera.width > 0 and scenario.camera.height > 0, "camera size must be positive"),
        (scenario.camera.fx > 0.0 and scenario.camera.fy > 0.0, "camera focal lengths must be positive"),
        (scenario.camera.baseline > 0.0, "camera.baseline must be > 0"),
        (0.0 <= scenario.camera.verge_angle < math.pi / 2, "camera.verge_angle must be in [0, pi/2)"),
        (scenario.camera.fps > 0.0, "camera.fps must be > 0"),
        (scenario.camera.noise_std >= 0.0, "camera.noise_std must be >= 0"),
        (isinstance(scenario.camera.supersampling, int) and 1 <= scenario.camera.supersampling <= 4,
         "camera.supersampling must be an integer in 1..4"),
        (0.0 <= scenario.latency <= 1.0 / scenario.camera.fps + 1e-9,
         "latency must be in [0, one frame period] (lockstep answers each frame before the next is taken)"),
    ]
    for ok, message in checks:
        if not ok:
            raise ScenarioError(f"{where}: {message}")
    return scenario


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario YAML file."""
    data = read_yaml_mapping(path, ScenarioError, "scenario")
    return validate(_build(Scenario, data, str(path)), str(path))


class PartTrajectory:
    """The part's table pose as a function of scenario time (deterministic given the seed)."""

    def __init__(self, scenario: Scenario, sample_period: float = 1.0 / 240.0) -> None:
        self._scenario = scenario
        self._path = scenario.path
        self._period = sample_period
        self._walk: list[tuple[float, float]] = []
        self._walk_state = (np.array(scenario.part_start[:2]), np.zeros(2), np.random.default_rng(scenario.seed))

    def pose(self, t: float) -> tuple[float, float, float]:
        """``(x, y, yaw)`` at scenario time ``t`` >= 0."""
        x0, y0, yaw0 = self._scenario.part_start
        p = self._path
        t = max(0.0, t) + p.phase
        yaw = yaw0 + p.yaw_rate * t
        if p.type == "static" or p.speed == 0.0:
            return x0, y0, yaw
        ux, uy = math.cos(p.direction), math.sin(p.direction)
        if p.type == "linear":
            travel = (p.speed * t) % (2.0 * p.length)
            s = travel if travel <= p.length else 2.0 * p.length - travel
            return x0 + s * ux, y0 + s * uy, yaw
        if p.type == "conveyor":
            s = (p.speed * t) % p.length
            return x0 + s * ux, y0 + s * uy, yaw
        cx, cy = p.centre
        if p.type == "circular":
            angle = p.speed * t / p.radius
            phase = math.atan2(y0 - cy, x0 - cx)
            turn = angle if p.turn_with_path else 0.0
            return cx + p.radius * math.cos(phase + angle), cy + p.radius * math.sin(phase + angle), yaw + turn
        if p.type == "figure_eight":
            omega = p.speed / (p.radius * FIGURE_EIGHT_MEAN_SPEED)
            return cx + p.radius * math.sin(omega * t), cy + 0.5 * p.radius * math.sin(2.0 * omega * t), yaw
        return (*self._random_walk(t), yaw)

    def _random_walk(self, t: float) -> tuple[float, float]:
        index = int(t / self._period)
        position, velocity, rng = self._walk_state
        xmin, ymin, xmax, ymax = self._path.bounds
        while len(self._walk) <= index:
            velocity = 0.98 * velocity + 0.2 * self._path.speed * rng.normal(size=2)
            speed = np.linalg.norm(velocity)
            if speed > self._path.speed:
                velocity *= self._path.speed / speed
            position = position + velocity * self._period
            for axis, (low, high) in enumerate(((xmin, xmax), (ymin, ymax))):
                if not low <= position[axis] <= high:
                    velocity[axis] = -velocity[axis]
                    position[axis] = min(max(position[axis], low), high)
            self._walk.append((float(position[0]), float(position[1])))
        self._walk_state = (position, velocity, rng)
        return self._walk[index]
