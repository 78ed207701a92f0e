"""The PyBullet world: SCARA with suction tool, table, moving part, fixture and the flange stereo rig.

No rclpy here; the driver node owns one :class:`SimWorld` and calls :meth:`step` and :meth:`render`.
"""
from __future__ import annotations

import math
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ibvs_core.errors import IbvsInputError
from scara_description.camera import PinholeCamera
from scara_description.kinematics import ScaraKinematics
from scara_description.transforms import homogeneous, quaternion_from_matrix, rot_z
from scara_description.urdf import scara_urdf
from scara_driver_sim.render_worker import RenderWorker, SceneState
from scara_driver_sim.rendering import (
    LensDistortion,
    add_noise,
    camera_pose_from_view,
    opengl_projection_matrix,
    opengl_view_matrix,
    sees_only_rectangle,
)
from scara_driver_sim.scenario import PartTrajectory, Scenario

RENDERERS = ("tiny", "egl")
PLATE_SIZE = 0.05
PLATE_HEIGHT = 0.004
MARK_HEIGHT = 0.0001
MARKER_CELLS = 6
MARKER_CELL = 0.006
DISC_RADIUS = 0.03
DISC_HEIGHT = 0.006
HOLE_RING_RADIUS = 0.02
HOLE_RADII = (0.0045, 0.003, 0.003, 0.003)
CENTRE_HOLE_RADIUS = 0.005
SUCTION_REACH = 0.012
ARUCO_DICTIONARY = "DICT_4X4_50"
ARUCO_ID = 0
FIXTURE_MARKER_ID = 1


CYLINDER_SEGMENTS = 128
TABLE_CENTRE = (0.2, 0.1, -0.01)
TABLE_HALF_EXTENTS = (0.6, 0.6, 0.01)
TABLE_RGBA = (0.55, 0.55, 0.52, 1.0)
TABLE_TOP_MARGIN = 0.005
"""How far inside the table top's edge a view's footprint must stay for the table's colour to be painted."""
TABLE_PARKED = (0.2, 0.1, -100.0)


def write_cylinder_obj(path: Path, radius: float, length: float, segments: int = CYLINDER_SEGMENTS) -> Path:
    """An exact cylinder (axis z, centred on the origin) as a Wavefront OBJ mesh with flat-shading normals.

    PyBullet draws a ``GEOM_CYLINDER`` visual from the convex hull of the shape *with its 1 mm collision
    margin*, so a rendered cylinder is ~0.8 mm wider and taller than asked (a 3 mm hole rendered 3.7-3.8 mm
    wide); boxes keep their size. Both renderers read OBJ files (EGL does not take in-memory vertices)."""
    angles = 2.0 * np.pi * np.arange(segments) / segments
    ring = [(radius * math.cos(a), radius * math.sin(a)) for a in angles]
    half = length / 2.0
    lines = [f"v 0 0 {half:.9g}", f"v 0 0 {-half:.9g}"]
    lines += [f"v {x:.9g} {y:.9g} {half:.9g}" for x, y in ring] + [f"v {x:.9g} {y:.9g} {-half:.9g}" for x, y in ring]
    lines += ["vn 0 0 1", "vn 0 0 -1"] + [f"vn {math.cos(a):.9g} {math.sin(a):.9g} 0" for a in angles]
    for k in range(segments):
        n = (k + 1) % segments
        top_k, top_n, bottom_k, bottom_n = 3 + k, 3 + n, 3 + segments + k, 3 + segments + n
        side_k, side_n = 3 + k, 3 + n
        lines += [f"f 1//1 {top_k}//1 {top_n}//1", f"f 2//2 {bottom_n}//2 {bottom_k}//2",
                  f"f {top_k}//{side_k} {bottom_k}//{side_k} {bottom_n}//{side_n}",
                  f"f {top_k}//{side_k} {bottom_n}//{side_n} {top_n}//{side_n}"]
    path.write_text("\n".join(lines) + "\n")
    return path


def supersampled(camera: PinholeCamera, factor: int) -> PinholeCamera:
    """The camera whose image, averaged over ``factor`` x ``factor`` pixel blocks, is ``camera``'s: each block
    is centred on the pixel it makes (pixel centres at integers, OpenCV's convention)."""
    if factor == 1:
        return camera
    shift = (factor - 1) / 2.0
    return PinholeCamera(factor * camera.fx, factor * camera.fy, factor * camera.cx + shift, factor * camera.cy + shift,
                         factor * camera.width, factor * camera.height)


def egl_available(timeout: float = 60.0) -> bool:
    """True when PyBullet's EGL renderer works here (probed in a subprocess: a missing EGL kills the process)."""
    probe = ("import pkgutil, pybullet as p; p.connect(p.DIRECT); "
             "assert p.loadPlugin(pkgutil.get_loader('eglRenderer').get_filename(), '_eglRendererPlugin') >= 0; "
             "p.getCameraImage(8, 8, renderer=p.ER_BULLET_HARDWARE_OPENGL)")
    try:
        return subprocess.run([sys.executable, "-c", probe], capture_output=True, timeout=timeout).returncode == 0
    except (OSError, subprocess.TimeoutExpired):
        return False


def aruco_bits(marker_id: int = ARUCO_ID) -> np.ndarray:
    """6x6 cell pattern (1 = black) of a marker, border included, row 0 at the marker's top."""
    import cv2

    dictionary = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, ARUCO_DICTIONARY))
    image = cv2.aruco.generateImageMarker(dictionary, marker_id, MARKER_CELLS)
    return (image < 128).astype(int)


@dataclass(frozen=True)
class PartFeatures:
    """Ground-truth feature points of the part in its own frame (z up, on its top face)."""

    points: np.ndarray
    names: tuple[str, ...]


def part_features(part: str) -> PartFeatures:
    """Marker corners (ArUco order: top-left, top-right, bottom-right, bottom-left) or hole centres.

    The marker's top edge points along the part's +y axis, its left edge at -x. The round part's holes:
    centre first, then the big (orientation) hole on +x, then the others counter-clockwise.
    """
    if part == "aruco":
        half, top = MARKER_CELLS * MARKER_CELL / 2.0, PLATE_HEIGHT + MARK_HEIGHT
        points = np.array([[-half, half, top], [half, half, top], [half, -half, top], [-half, -half, top]])
        return PartFeatures(points, ("corner_0", "corner_1", "corner_2", "corner_3"))
    top = DISC_HEIGHT + MARK_HEIGHT
    holes = [[0.0, 0.0, top]] + [[HOLE_RING_RADIUS * math.cos(k * math.pi / 2), HOLE_RING_RADIUS *
                                  math.sin(k * math.pi / 2), top] for k in range(4)]
    return PartFeatures(np.array(holes), ("centre", "hole_0", "hole_1", "hole_2", "hole_3"))


def fixture_marker_pose(scenario: Scenario) -> np.ndarray:
    """World pose (4x4) of the fixture's marker plate (frame at the centre of its base, z up)."""
    x, y, yaw = scenario.fixture
    offset = rot_z(yaw) @ np.array([*scenario.fixture_marker, 0.0])
    return homogeneous(rot_z(yaw), np.array([x, y, 0.0]) + offset)


class SimWorld:
    """One PyBullet DIRECT client holding the scene of a scenario."""

    def __init__(self, scenario: Scenario, renderer: str = "tiny", physics_rate: float = 240.0,
                 kinematics: ScaraKinematics | None = None, parallel_render: bool = False) -> None:
        """``parallel_render``: with TinyRenderer, the right camera is rendered by a second process
        (:mod:`render_worker`) while this one renders the left; the images are the same. EGL (Mesa's llvmpipe
        here) already renders with every core, and keeps to one process."""
        import pybullet

        self._pb = pybullet
        self.scenario = scenario
        self.kinematics = kinematics or ScaraKinematics()
        spec = scenario.camera
        self.rig = spec.rig()
        self.camera = self.rig.camera
        self._render_camera = supersampled(self.camera, spec.supersampling)
        self.renderer = renderer
        if self.renderer not in RENDERERS:
            raise IbvsInputError(f"renderer must be one of {RENDERERS}, got {renderer!r}")
        self.physics_period = 1.0 / physics_rate
        self.client = pybullet.connect(pybullet.DIRECT)
        if self.renderer == "egl":
            import pkgutil

            pybullet.loadPlugin(pkgutil.get_loader("eglRenderer").get_filename(), "_eglRendererPlugin",
                                physicsClientId=self.client)
        pybullet.setGravity(0.0, 0.0, -9.81, physicsClientId=self.client)
        pybullet.setTimeStep(self.physics_period, physicsClientId=self.client)
        pybullet.setPhysicsEngineParameter(deterministicOverlappingPairs=1, physicsClientId=self.client)
        self._build_table()
        self._build_robot()
        self.part_id, self._part_centre_height = self._build_part(scenario.part)
        self._build_fixture()
        self._trajectory = PartTrajectory(scenario, self.physics_period)
        self._projection = opengl_projection_matrix(self._render_camera, self.renderer)
        self._distortion = LensDistortion(self.camera, spec.distortion)
        self._grasp: int | None = None
        self._released = False
        self.time = 0.0
        self.reset()
        self._render_worker: RenderWorker | None = None
        if parallel_render and self.renderer == "tiny":
            try:
                self._render_worker = RenderWorker(scenario, self.renderer, self.kinematics)
            except RuntimeError:
                self.close()
                raise

    def _call(self, name: str, *args, **kwargs):
        return getattr(self._pb, name)(*args, physicsClientId=self.client, **kwargs)

    def _box(self, half_extents, rgba, mass=0.0, position=(0, 0, 0), collide=True, visible=True) -> int:
        """A box body; ``visible=False``: its visual shape is a speck far below (a body without one is drawn
        from its collision shape)."""
        visual = self._call("createVisualShape", self._pb.GEOM_BOX, halfExtents=half_extents, rgbaColor=rgba) \
            if visible else self._call("createVisualShape", self._pb.GEOM_BOX, halfExtents=[1e-4] * 3,
                                       rgbaColor=rgba, visualFramePosition=TABLE_PARKED)
        collision = self._call("createCollisionShape", self._pb.GEOM_BOX, halfExtents=half_extents) if collide else -1
        return self._call("createMultiBody", baseMass=mass, baseCollisionShapeIndex=collision,
                          baseVisualShapeIndex=visual, basePosition=position)

    def _build_table(self) -> None:
        """The table: a box for the physics, and one to be seen. TinyRenderer spends three quarters of a frame
        shading the table's top, which it lights evenly (one colour from every view); so when every pixel's
        ray meets the top (nothing lies under it), the seen box is moved out of the way while the camera
        renders, and the top's colour, taken from TinyRenderer at the start, put on the pixels left empty:
        the same image (tests/test_world.py compares them), 4x sooner."""
        self._box(TABLE_HALF_EXTENTS, TABLE_RGBA, position=TABLE_CENTRE, visible=False)
        self._table_visual = self._box(TABLE_HALF_EXTENTS, TABLE_RGBA, position=TABLE_CENTRE, collide=False)
        self._table_in_place = True
        size = self._render_camera
        self._table_top = np.broadcast_to(self._rendered_table_top_colour(), (size.height, size.width, 3)).copy() \
            if self.renderer == "tiny" else None

    def _rendered_table_top_colour(self) -> np.ndarray:
        """TinyRenderer's colour of the table's top (RGB), from a small image of it looking down (built first:
        nothing else is in the scene yet)."""
        x, y, z = TABLE_CENTRE
        view = self._call("computeViewMatrix", cameraEyePosition=[x, y, 0.3], cameraTargetPosition=[x, y, z],
                          cameraUpVector=[1.0, 0.0, 0.0])
        projection = self._call("computeProjectionMatrixFOV", fov=20.0, aspect=1.0, nearVal=0.05, farVal=3.0)
        _, _, rgba, _, _ = self._call("getCameraImage", 8, 8, view, projection, renderer=self._pb.ER_TINY_RENDERER,
                                      flags=self._pb.ER_NO_SEGMENTATION_MASK, shadow=0)
        return np.asarray(rgba, dtype=np.uint8).reshape(8, 8, 4)[4, 4, :3].copy()

    def _place_table_visual(self, in_place: bool) -> None:
        if in_place != self._table_in_place:
            self._call("resetBasePositionAndOrientation", self._table_visual,
                       TABLE_CENTRE if in_place else TABLE_PARKED, [0, 0, 0, 1])
            self._table_in_place = in_place

    def _build_robot(self) -> None:
        self._urdf_dir = tempfile.TemporaryDirectory(prefix="scara_urdf_")
        urdf = Path(self._urdf_dir.name) / "scara.urdf"
        urdf.write_text(scara_urdf(self.kinematics, self.rig))
        self.robot_id = self._call("loadURDF", str(urdf), useFixedBase=True,
                                   flags=self._pb.URDF_USE_INERTIA_FROM_FILE)
        joints = {self._call("getJointInfo", self.robot_id, i)[1].decode(): i
                  for i in range(self._call("getNumJoints", self.robot_id))}
        links = {self._call("getJointInfo", self.robot_id, i)[12].decode(): i
                 for i in range(self._call("getNumJoints", self.robot_id))}
        self.joint_indices = [joints[name] for name in self.kinematics.joint_names]
        self.flange_link = links["flange"]
        self.tool_tip_link = links["tool_tip"]
        for index in self.joint_indices:
            self._call("changeDynamics", self.robot_id, index, linearDamping=0.0, angularDamping=0.0,
                       jointDamping=0.0)

    def _cylinder_mesh(self, radius: float, length: float) -> Path:
        path = Path(self._urdf_dir.name) / f"cylinder_{radius * 1e6:.0f}_{length * 1e6:.0f}.obj"
        return path if path.exists() else write_cylinder_obj(path, radius, length)

    def _mark_shape(self, kind: str, size: float, position: tuple[float, float, float]):
        if kind == "box":
            visual = self._call("createVisualShape", self._pb.GEOM_BOX,
                                halfExtents=[size / 2, size / 2, MARK_HEIGHT / 2], rgbaColor=[0.03, 0.03, 0.03, 1])
        else:
            visual = self._call("createVisualShape", self._pb.GEOM_MESH, rgbaColor=[0.03, 0.03, 0.03, 1],
                                fileName=str(self._cylinder_mesh(size, MARK_HEIGHT)))
        return visual, position

    def _build_part(self, part: str, marker_id: int = ARUCO_ID, mass: float = 0.05) -> tuple[int, float]:
        """A part (or the fixture's marker plate) at the origin; returns its body id and half height."""
        if part == "aruco":
            base_visual = self._call("createVisualShape", self._pb.GEOM_BOX,
                                     halfExtents=[PLATE_SIZE / 2, PLATE_SIZE / 2, PLATE_HEIGHT / 2],
                                     rgbaColor=[0.96, 0.96, 0.96, 1])
            base_collision = self._call("createCollisionShape", self._pb.GEOM_BOX,
                                        halfExtents=[PLATE_SIZE / 2, PLATE_SIZE / 2, PLATE_HEIGHT / 2])
            base_height = PLATE_HEIGHT
            marks = []
            bits = aruco_bits(marker_id)
            for row in range(MARKER_CELLS):
                for col in range(MARKER_CELLS):
                    if bits[row, col]:
                        x = (col - MARKER_CELLS / 2 + 0.5) * MARKER_CELL
                        y = (MARKER_CELLS / 2 - 0.5 - row) * MARKER_CELL
                        marks.append(self._mark_shape("box", MARKER_CELL, (x, y, PLATE_HEIGHT / 2 + MARK_HEIGHT / 2)))
        else:
            base_visual = self._call("createVisualShape", self._pb.GEOM_MESH, rgbaColor=[0.8, 0.8, 0.78, 1],
                                     fileName=str(self._cylinder_mesh(DISC_RADIUS, DISC_HEIGHT)))
            base_collision = self._call("createCollisionShape", self._pb.GEOM_CYLINDER, radius=DISC_RADIUS,
                                        height=DISC_HEIGHT)
            base_height = DISC_HEIGHT
            features = part_features("round_part").points
            radii = (CENTRE_HOLE_RADIUS,) + HOLE_RADII
            marks = [self._mark_shape("disc", r, (x, y, DISC_HEIGHT / 2 + MARK_HEIGHT / 2))
                     for r, (x, y, _) in zip(radii, features)]
        count = len(marks)
        body = self._call("createMultiBody", baseMass=mass, baseCollisionShapeIndex=base_collision,
                          baseVisualShapeIndex=base_visual, basePosition=(0, 0, base_height / 2),
                          linkMasses=[1e-4] * count, linkCollisionShapeIndices=[-1] * count,
                          linkVisualShapeIndices=[m[0] for m in marks], linkPositions=[m[1] for m in marks],
                          linkOrientations=[[0, 0, 0, 1]] * count, linkInertialFramePositions=[[0, 0, 0]] * count,
                          linkInertialFrameOrientations=[[0, 0, 0, 1]] * count, linkParentIndices=[0] * count,
                          linkJointTypes=[self._pb.JOINT_FIXED] * count, linkJointAxis=[[0, 0, 1]] * count)
        return body, base_height / 2

    def _build_fixture(self) -> None:
        marker, _ = self._build_part("aruco", FIXTURE_MARKER_ID, mass=0.0)
        pose = fixture_marker_pose(self.scenario)
        self._call("resetBasePositionAndOrientation", marker, (pose[0, 3], pose[1, 3], PLATE_HEIGHT / 2),
                   quaternion_from_matrix(pose[:3, :3]))
        x, y, yaw = self.scenario.fixture
        rotation = rot_z(yaw)
        half = (PLATE_SIZE / 2 if self.scenario.part == "aruco" else DISC_RADIUS) + 0.006
        for sx, sy, hx, hy in ((1, 0, 0.003, half), (-1, 0, 0.003, half), (0, 1, half, 0.003), (0, -1, half, 0.003)):
            offset = rotation @ np.array([sx * half, sy * half, 0.0])
            body = self._box([hx, hy, 0.004], [0.15, 0.25, 0.6, 1.0], position=(x + offset[0], y + offset[1], 0.004))
            quaternion = self._call("getQuaternionFromEuler", [0.0, 0.0, yaw])
            self._call("resetBasePositionAndOrientation", body, (x + offset[0], y + offset[1], 0.004), quaternion)

    def reset(self) -> None:
        """Robot at the scenario's start joints, at rest; the part back on its path at time 0; suction off."""
        self.set_suction(False)
        self._released = False
        self._put_joints(self.scenario.robot_start)
        self._path_origin = self.time
        self._place_part_on_path()

    def _place_part_on_path(self) -> None:
        x, y, yaw = self._trajectory.pose(self.time - self._path_origin)
        quaternion = self._call("getQuaternionFromEuler", [0.0, 0.0, yaw])
        self._call("resetBasePositionAndOrientation", self.part_id, (x, y, self._part_centre_height), quaternion)
        self._call("resetBaseVelocity", self.part_id, [0, 0, 0], [0, 0, 0])

    def step(self, joint_velocity: np.ndarray) -> None:
        """Command joint velocities (already made safe by the caller) and advance one physics period."""
        self._call("setJointMotorControlArray", self.robot_id, self.joint_indices, self._pb.VELOCITY_CONTROL,
                   targetVelocities=[float(v) for v in joint_velocity], forces=[500.0, 300.0, 800.0, 50.0])
        if self._grasp is None and not self._released:
            self._place_part_on_path()
        self._call("stepSimulation")
        self.time += self.physics_period

    def follow(self, q: np.ndarray, period: float) -> None:
        """Put the robot at joints ``q`` (a real robot's, for the camera twin), the part where its path has it
        now, and advance ``period`` s: the twin has no dynamics of its own, so it steps once a frame."""
        self._put_joints(q)
        self.step(np.zeros(len(self.joint_indices)))
        self.time += period - self.physics_period

    def _put_joints(self, q) -> None:
        """Set the robot's joints to ``q`` (kinematics' order), at rest."""
        for index, value in zip(self.joint_indices, q):
            self._call("resetJointState", self.robot_id, index, float(value), 0.0)

    def joint_state(self) -> tuple[np.ndarray, np.ndarray]:
        """Joint positions and velocities in the kinematics' order."""
        states = self._call("getJointStates", self.robot_id, self.joint_indices)
        return np.array([s[0] for s in states]), np.array([s[1] for s in states])

    def link_pose(self, link: int) -> np.ndarray:
        """World pose (4x4) of a robot link frame (URDF frame, not the inertial frame)."""
        state = self._call("getLinkState", self.robot_id, link, computeForwardKinematics=True)
        rotation = np.array(self._call("getMatrixFromQuaternion", state[5])).reshape(3, 3)
        return homogeneous(rotation, np.array(state[4]))

    def camera_poses(self) -> tuple[np.ndarray, np.ndarray]:
        """World poses of the left and right optical frames."""
        flange = self.link_pose(self.flange_link)
        return flange @ self.rig.flange_to_left, flange @ self.rig.flange_to_right

    def part_pose(self) -> np.ndarray:
        """World pose (4x4) of the part's frame (centre of its base, z up)."""
        position, quaternion = self._call("getBasePositionAndOrientation", self.part_id)
        rotation = np.array(self._call("getMatrixFromQuaternion", quaternion)).reshape(3, 3)
        return homogeneous(rotation, np.array(position) - rotation @ np.array([0, 0, self._part_centre_height]))

    def part_feature_points(self) -> np.ndarray:
        """Ground-truth feature points of the part in the world frame (Nx3)."""
        pose = self.part_pose()
        return part_features(self.scenario.part).points @ pose[:3, :3].T + pose[:3, 3]

    def _paints_table_top(self, view_matrix: list[float]) -> bool:
        """Whether this view's table is painted (TinyRenderer, and every pixel's ray meets the table's top)."""
        if self._table_top is None:
            return False
        x, y, z = TABLE_CENTRE
        half_x, half_y, half_z = TABLE_HALF_EXTENTS
        inset_x, inset_y = half_x - TABLE_TOP_MARGIN, half_y - TABLE_TOP_MARGIN
        return sees_only_rectangle(self._render_camera, camera_pose_from_view(view_matrix), (x - inset_x, x + inset_x),
                                   (y - inset_y, y + inset_y), z + half_z)

    def render_view(self, view_matrix: list[float], table_by_renderer: bool = False) -> np.ndarray:
        """The ideal pinhole RGB image (HxWx3 uint8, no distortion, no noise) of one camera's view matrix; with
        ``camera.supersampling`` k > 1, each pixel the mean of k x k samples over its area, as a sensor's
        pixel integrates the light that falls on it. ``table_by_renderer``: TinyRenderer draws the table's top
        itself even where it could be painted (the slow reference, see :meth:`_build_table`)."""
        import cv2

        renderer = self._pb.ER_BULLET_HARDWARE_OPENGL if self.renderer == "egl" else self._pb.ER_TINY_RENDERER
        size = self._render_camera
        paint = not table_by_renderer and self._paints_table_top(view_matrix)
        self._place_table_visual(not paint)
        _, _, rgba, depth, _ = self._call("getCameraImage", size.width, size.height, view_matrix, self._projection,
                                          renderer=renderer, flags=self._pb.ER_NO_SEGMENTATION_MASK, shadow=0)
        rgb = np.asarray(rgba, dtype=np.uint8).reshape(size.height, size.width, 4)[:, :, :3]
        if paint:
            empty = (np.asarray(depth).reshape(size.height, size.width) >= 1.0).astype(np.uint8)
            rgb = cv2.copyTo(self._table_top, empty, np.ascontiguousarray(rgb))
        if size.width != self.camera.width:
            return cv2.resize(rgb, (self.camera.width, self.camera.height), interpolation=cv2.INTER_AREA)
        return np.ascontiguousarray(rgb)

    def scene_state(self, view_matrix: list[float]) -> SceneState:
        """What moves in the scene now, and a camera's view: for a render worker to show the same."""
        position, orientation = self._call("getBasePositionAndOrientation", self.part_id)
        return SceneState(tuple(float(v) for v in self.joint_state()[0]), tuple(position), tuple(orientation),
                          tuple(view_matrix))

    def show(self, state: SceneState) -> None:
        """Put what moves where ``state`` says (a render worker's scene follows the world's)."""
        self._put_joints(state.joints)
        self._call("resetBasePositionAndOrientation", self.part_id, state.part_position, state.part_orientation)

    def render(self, rng: np.random.Generator | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Left and right RGB images (HxWx3 uint8) through the rig's pinhole cameras."""
        left_view, right_view = (opengl_view_matrix(pose) for pose in self.camera_poses())
        if self._render_worker is not None:
            self._render_worker.start(self.scene_state(right_view))
            raw = [self.render_view(left_view), self._render_worker.result()]
        else:
            raw = [self.render_view(left_view), self.render_view(right_view)]
        images = []
        for rgb in raw:
            image = self._distortion.apply(rgb)
            images.append(add_noise(image, self.scenario.camera.noise_std, rng) if rng is not None else image)
        return images[0], images[1]

    @property
    def suction_on(self) -> bool:
        """True while the suction tool holds the part."""
        return self._grasp is not None

    def set_suction(self, on: bool) -> bool:
        """Switch suction; on grips the part if it is within reach of the tool tip. Returns whether held."""
        if not on:
            if self._grasp is not None:
                self._call("removeConstraint", self._grasp)
                self._grasp = None
                self._released = True
            return False
        if self._grasp is None:
            tip = self.link_pose(self.tool_tip_link)
            part = self.part_pose()
            top = part[:3, 3] + part[:3, 2] * 2.0 * self._part_centre_height
            if np.linalg.norm(tip[:3, 3] - top) <= SUCTION_REACH:
                relative = np.linalg.inv(tip) @ part
                quaternion = quaternion_from_matrix(relative[:3, :3])
                self._grasp = self._call("createConstraint", self.robot_id, self.tool_tip_link, self.part_id, -1,
                                         self._pb.JOINT_FIXED, [0, 0, 0], relative[:3, 3].tolist(),
                                         [0, 0, -self._part_centre_height], quaternion, [0, 0, 0, 1])
        return self._grasp is not None

    def close(self) -> None:
        """Disconnect the PyBullet client (and end the render worker)."""
        if self._render_worker is not None:
            self._render_worker.close()
            self._render_worker = None
        if self._pb.isConnected(self.client):
            self._pb.disconnect(self.client)
        self._urdf_dir.cleanup()

