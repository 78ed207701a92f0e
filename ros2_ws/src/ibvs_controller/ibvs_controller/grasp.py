"""Catching the part, moving or not: the tool follows the part's (predicted) pose while the quill descends.

At convergence the servo has put the camera rig over the part; the grasp pose is that flange pose moved by
``grasp_offset`` (flange frame: over the part by the rig's offset, down by the clearance). What is kept is
that goal *relative to the part* (``part^-1 @ flange @ offset``), so that while the part moves on, the goal
moves with it: every frame the part's pose on the table is measured from its features (the predicted
features at the actuation time when the predictor runs) and the camera pose, the goal follows, and the law

    v = v_part + s(d) (goal - flange) / d,   s(d) = K d  (d <= b a / K^2),  sqrt(2 b a d - (b a / K)^2)  beyond

(x, y; the yaw at ``K``; the part's velocity fed forward; ``d`` the planar distance, ``a`` the acceleration the
joint limits allow along it, ``b`` the ``braking`` share: the proportional ``K d`` near the goal, braking into
it at ``b a`` from further off, never a deceleration the arm cannot make) drives the arm while the quill
descends, only as far as the tool is already over the part, at a speed from which it can brake within its
acceleration limit (``min(v_max, K d, sqrt(2 b a d))``, with the quill's ``K`` and ``a``). Each command holds
for a frame, which that bound ignores: a 1 m/s quill at 10 m/s² would go 13 mm past the grasp height with
``K`` = 25 1/s at 30 Hz. So the speed is also capped by the frame-held stop (``frame_held_speed``): the
quill, reaching the command from its last one at its acceleration limit, holding it a frame, then braking,
stops within ``overshoot`` past the grasp height. The lab quill (0.25 m/s, 2 m/s²) meets that cap only in
its last frames (without it, it went 4 mm past while gripping).

The last 7-9 cm of the descent are blind: with the tool over the part, the tool hides the part from both
cameras (the rig looks past it from 6 cm aside). There the part's pose is dead-reckoned from the last
measurement and velocity, or, with the target predictor, predicted by its model (its tracks outlive the view
by ``loss_timeout``). With ``blind_height`` the quill waits that high above the grasp height until the tool is
over the part, so that a fast quill spends only its plunge blind. A part known to be at rest (the place
check's re-pick from the fixture) is not followed: its goal stays where the convergence put it, the joints
averaged over the convergence hold, and nothing is dead-reckoned.

"Over the part" is within ``position_tolerance`` plus the distance the part moves in one frame: a part at
rest is gripped within the tolerance (0.3 mm: a millimetre put its re-pick from the fixture up to 1.2 mm
off), a moving one within what a command held for a frame can resolve (0.97 mm at 2 cm/s and 30 Hz), so
that the tight tolerance does not hold its grip back. The SCARA's
Jacobian is decoupled: the quill alone moves z, and (x, y, yaw) are solved with the other three joints.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ibvs_core.features import StereoFeatures
from scara_description.camera import PinholeCamera
from scara_description.kinematics import JointLimits, ScaraKinematics
from scara_description.transforms import homogeneous, invert_transform, rot_z, wrap_angle, yaw_of

QUILL = 2


@dataclass(frozen=True)
class PartObservation:
    """The part's pose on the table at ``time`` (base frame: x, y, z in m, yaw in rad) and its planar velocity
    ``(vx, vy)`` (m/s)."""

    time: float
    pose: np.ndarray
    velocity: np.ndarray

    def at(self, t: float) -> np.ndarray:
        """The pose dead-reckoned to time ``t`` at constant velocity (and constant yaw)."""
        return self.pose + (t - self.time) * np.array([self.velocity[0], self.velocity[1], 0.0, 0.0])


def part_pose(points_camera: np.ndarray, base_t_camera: np.ndarray) -> np.ndarray:
    """``(x, y, z, yaw)`` of a part from its feature points (N x 3, camera frame, N >= 2): the centroid, and
    the direction from the first feature to the second on the table plane."""
    points = points_camera @ base_t_camera[:3, :3].T + base_t_camera[:3, 3]
    centre = points.mean(axis=0)
    direction = points[1] - points[0]
    return np.array([*centre, np.arctan2(direction[1], direction[0])])


def part_velocity(features: StereoFeatures, velocity_left: np.ndarray, camera: PinholeCamera,
                  base_t_camera: np.ndarray) -> np.ndarray:
    """The planar velocity ``(vx, vy)`` (base frame) of the part's centroid from its features' target-motion
    image velocity (px/s, left image): for a point moving parallel to the image plane (the camera looks down
    at the table) ``dX = du Z / fx`` and ``dY = dv Z / fy``; the centroid moves with the mean of its points."""
    depth = features.points[:, 2]
    camera_velocity = np.column_stack([velocity_left[:, 0] * depth / camera.fx, velocity_left[:, 1] * depth / camera.fy,
                                       np.zeros(len(depth))])
    return (camera_velocity @ base_t_camera[:3, :3].T)[:, :2].mean(axis=0)


def observe_part(t: float, features: StereoFeatures, base_t_camera: np.ndarray, camera: PinholeCamera,
                 velocity_left: np.ndarray | None = None) -> PartObservation | None:
    """The part's observation from a frame's (or the predictor's) features; ``None`` unless all are matched.
    Without ``velocity_left`` (no predictor) the velocity is taken as zero."""
    if len(features.ids) < 2 or not features.valid.all():
        return None
    velocity = np.zeros(2) if velocity_left is None else part_velocity(features, velocity_left, camera, base_t_camera)
    return PartObservation(t, part_pose(features.points, base_t_camera), velocity)


def frame_held_stop_distance(speed: float, current: float, acceleration: float, period: float) -> float:
    """How far a joint moving at ``current`` (>= 0) travels before it stops if ``speed`` (>= 0, within
    ``acceleration * period`` of ``current``) is commanded for ``period``: reached at ``acceleration``, held for
    the rest of the period, then braked at ``acceleration``."""
    ramp = abs(speed - current) / acceleration
    return (current + speed) / 2.0 * ramp + speed * (period - ramp) + speed * speed / (2.0 * acceleration)


def frame_held_speed(distance: float, current: float, limit: float, acceleration: float, period: float) -> float:
    """The largest speed a joint moving at ``current`` (>= 0) may be commanded for ``period`` and still stop
    within ``distance`` (``frame_held_stop_distance``), within ``limit`` and reachable from ``current`` in the
    period (full braking when even that overshoots). Both branches of the stop distance are monotonic in the
    speed: a linear one above ``current``, a quadratic one below."""
    a, t, v0 = acceleration, period, current
    low, high = max(0.0, v0 - a * t), min(limit, v0 + a * t)
    if frame_held_stop_distance(v0, v0, a, t) <= distance:
        return float(max(low, min(high, (distance + v0 * v0 / (2.0 * a)) / (t + v0 / a))))
    b, c = t - v0 / a, v0 * v0 / (2.0 * a) - distance
    discriminant = b * b - 4.0 * c / a
    root = (-b + np.sqrt(discriminant)) * a / 2.0 if discriminant >= 0.0 else low
    return float(min(high, max(low, root)))


def _pose_matrix(pose: np.ndarray) -> np.ndarray:
    return homogeneous(rot_z(pose[3]), pose[:3])


@dataclass(frozen=True)
class GraspSettings:
    """Gains and tolerances of the approach."""

    gain: float = 6.0
    descent_gain: float = 25.0
    braking: float = 0.8
    overshoot: float = 0.0015
    blind_height: float = 0.0
    descend_within: float = 0.04
    position_tolerance: float = 0.0003
    height_tolerance: float = 0.002
    yaw_tolerance: float = 0.006
    yaw_blend: float = 0.0


@dataclass(frozen=True)
class GraspStep:
    """The joint velocity of one approach step and whether the tool has reached the grasp pose."""

    velocity: np.ndarray
    position_error: float
    reached: bool


class GraspApproach:
    """The goal flange pose relative to the part, and the law that follows it (see the module's text)."""

    def __init__(self, kinematics: ScaraKinematics, q: np.ndarray, part: PartObservation,
                 grasp_offset: np.ndarray, settings: GraspSettings | None = None, at_rest: bool = False) -> None:
        """``at_rest``: the part is known not to move (it was just put down): the goal stays where the
        convergence at ``q`` put it, and later measurements and any estimated velocity are ignored."""
        self.kinematics = kinematics
        self.settings = settings or GraspSettings()
        self.limits = JointLimits.from_kinematics(kinematics)
        self.at_rest = at_rest
        goal = kinematics.forward(q) @ homogeneous(np.eye(3), np.asarray(grasp_offset, dtype=float))
        self.part_to_goal = invert_transform(_pose_matrix(part.pose)) @ goal
        self.part = PartObservation(part.time, part.pose, np.zeros(2)) if at_rest else part

    def observe(self, part: PartObservation) -> None:
        """A new measurement of the part (the estimate is dead-reckoned until the next). Position and velocity
        are taken as measured; the yaw, measured from two features (+-1.5 deg at 320x240, biased as the part
        moves to the image's edge), only nudges the estimate by ``yaw_blend``, 0 by default: the goal's yaw is
        then the flange's at convergence, which the servo set from all the features (the static grasp's
        accuracy), and a part that spins is not followed in yaw. No yaw rate is estimated (one estimated from
        those yaws, dead-reckoned while the part is out of view, turned the tool by 4 deg). A part at rest is
        not re-measured: the last frames before the tool hides it are the noisiest (the estimator's velocity
        jumped by ~1 mm/s there, dead-reckoned over the 0.4 s blind descent: 0.5 mm)."""
        if self.at_rest or part.time <= self.part.time:
            return
        pose = part.pose.copy()
        pose[3] = self.part.pose[3] + self.settings.yaw_blend * wrap_angle(part.pose[3] - self.part.pose[3])
        self.part = PartObservation(part.time, pose, part.velocity)

    def goal(self, t: float) -> np.ndarray:
        """The goal flange pose (4x4, base frame) at time ``t``."""
        return _pose_matrix(self.part.at(t)) @ self.part_to_goal

    def closing_speed(self, q: np.ndarray, error: np.ndarray, gain: float) -> float:
        """The speed (m/s) at which the tool closes the planar ``error`` (m, base frame) on top of the part's
        velocity: the proportional ``gain d`` where its deceleration ``gain^2 d`` is within ``A`` (``d <= A /
        gain^2``), and beyond that the speed from which it brakes at ``A`` into that law, ``sqrt(2 A d -
        (A / gain)^2)``; ``A`` is the ``braking`` share of the acceleration the joints' limits allow along the
        error at ``q``. The proportional law alone asks ``gain^2 d``: from the 6 cm between the servo pose and
        the grasp the arm could not brake in time and passed a part at rest by 2.3 mm."""
        distance = float(np.linalg.norm(error))
        per_unit = np.abs(self.kinematics.planar_joint_velocities(q, np.array([*(error / distance), 0.0])))
        moving = per_unit > 0.0
        budget = self.settings.braking * float(np.min(self.limits.acceleration[moving] / per_unit[moving]))
        if distance <= budget / gain ** 2:
            return gain * distance
        return float(np.sqrt(2.0 * budget * distance - (budget / gain) ** 2))

    def step(self, t: float, q: np.ndarray, max_gain: float = float("inf"), period: float = 1.0 / 30.0,
             previous: np.ndarray | None = None) -> GraspStep:
        """The joint velocity at time ``t`` (the actuation time of the command) from joints ``q``, to hold for
        ``period`` after the ``previous`` command (zero by default); both gains at most ``max_gain`` (the loop's
        delay bounds them). Reached within ``position_tolerance`` plus the part's travel in ``period``."""
        s = self.settings
        gain, descent_gain = min(s.gain, max_gain), min(s.descent_gain, max_gain)
        goal = self.goal(t)
        flange = self.kinematics.forward(q)
        planar_error = goal[:2, 3] - flange[:2, 3]
        yaw_error = wrap_angle(yaw_of(goal) - yaw_of(flange))
        distance = float(np.linalg.norm(planar_error))
        tolerance = s.position_tolerance + period * float(np.linalg.norm(self.part.velocity))
        closing = planar_error * (self.closing_speed(q, planar_error, gain) / distance) if distance > 0.0 \
            else np.zeros(2)
        twist = np.array([*(self.part.velocity + closing), gain * yaw_error])
        velocity = self.kinematics.planar_joint_velocities(q, twist)
        allowed = np.clip(1.0 - distance / s.descend_within, 0.0, 1.0)
        travel = allowed * (flange[2, 3] - goal[2, 3])
        if s.blind_height > 0.0 and distance > tolerance:
            travel = min(travel, max(0.0, flange[2, 3] - goal[2, 3] - s.blind_height))
        velocity, _ = self.limits.scale_into_velocity(velocity)
        limit, acceleration = self.limits.velocity[QUILL], self.limits.acceleration[QUILL]
        speed = min(limit, descent_gain * abs(travel), np.sqrt(2.0 * s.braking * acceleration * abs(travel)))
        current = 0.0 if previous is None else max(0.0, float(np.sign(travel) * previous[QUILL]))
        reachable = float(np.clip(speed, max(0.0, current - acceleration * period), current + acceleration * period))
        if frame_held_stop_distance(reachable, current, acceleration, period) > abs(travel) + s.overshoot:
            speed = min(speed, frame_held_speed(abs(travel) + s.overshoot, current, limit, acceleration, period))
        velocity[QUILL] = np.sign(travel) * speed
        height_error = abs(flange[2, 3] - goal[2, 3])
        reached = distance < tolerance and height_error < s.height_tolerance and \
            abs(yaw_error) < s.yaw_tolerance
        return GraspStep(velocity=velocity, position_error=distance, reached=reached)
