"""URDF of the SCARA with its suction tool and stereo rig, generated from the one kinematic model.

The link frames match :class:`ScaraKinematics`: ``flange`` is the kinematics' flange frame (z down), so
``forward(q)`` equals the flange link's pose; the camera optical frames are the rig's. Inertias are
those of solid boxes / cylinders of the given masses (aluminium arms of a lab SCARA).
"""
from __future__ import annotations

import numpy as np

from scara_description.kinematics import ScaraKinematics
from scara_description.stereo_rig import StereoRig

SHOULDER_HEIGHT = 0.36  # arms above the highest flange position (0.30 m), as on a real SCARA
TOOL_LENGTH = 0.15
TOOL_RADIUS = 0.008


def _box_inertia(mass: float, size: tuple[float, float, float]) -> str:
    x, y, z = size
    ixx, iyy, izz = (mass / 12.0 * (y * y + z * z), mass / 12.0 * (x * x + z * z), mass / 12.0 * (x * x + y * y))
    return (f'<inertial><origin xyz="0 0 0"/><mass value="{mass}"/>'
            f'<inertia ixx="{ixx:.6g}" ixy="0" ixz="0" iyy="{iyy:.6g}" iyz="0" izz="{izz:.6g}"/></inertial>')


def _link(name: str, mass: float, size: tuple[float, float, float], offset: tuple[float, float, float],
          rgba: str) -> str:
    ox, oy, oz = offset
    box = f'<geometry><box size="{size[0]} {size[1]} {size[2]}"/></geometry>'
    inertial = _box_inertia(mass, size).replace('<origin xyz="0 0 0"/>', f'<origin xyz="{ox} {oy} {oz}"/>')
    return (f'<link name="{name}">{inertial}'
            f'<visual><origin xyz="{ox} {oy} {oz}"/>{box}<material name="{name}_m"><color rgba="{rgba}"/>'
            f'</material></visual><collision><origin xyz="{ox} {oy} {oz}"/>{box}</collision></link>')


def _rpy(rotation: np.ndarray) -> str:
    pitch = np.arcsin(-np.clip(rotation[2, 0], -1.0, 1.0))
    roll = np.arctan2(rotation[2, 1], rotation[2, 2])
    yaw = np.arctan2(rotation[1, 0], rotation[0, 0])
    return f"{roll:.12g} {pitch:.12g} {yaw:.12g}"


def _fixed(name: str, parent: str, transform: np.ndarray) -> str:
    xyz = " ".join(f"{v:.12g}" for v in transform[:3, 3])
    inertial = '<inertial><mass value="0.001"/><inertia ixx="1e-8" ixy="0" ixz="0" iyy="1e-8" iyz="0" izz="1e-8"/></inertial>'
    return (f'<link name="{name}">{inertial}</link><joint name="{name}_joint" type="fixed"><parent link="{parent}"/>'
            f'<child link="{name}"/><origin xyz="{xyz}" rpy="{_rpy(transform[:3, :3])}"/></joint>')


def scara_urdf(kinematics: ScaraKinematics | None = None, rig: StereoRig | None = None) -> str:
    """The robot's URDF text: base column, two arms, quill, flange, suction tool, stereo optical frames."""
    kin = kinematics or ScaraKinematics()
    rig = rig or StereoRig()
    a1, a2 = kin.link1_length, kin.link2_length
    names = kin.joint_names
    lim = {name: (lo, hi, v) for name, lo, hi, v in zip(names, kin.lower, kin.upper, kin.velocity_limits)}

    def joint(name: str, kind: str, parent: str, child: str, xyz: str, axis: str, rpy: str = "0 0 0") -> str:
        lo, hi, vel = lim[name]
        return (f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
                f'<origin xyz="{xyz}" rpy="{rpy}"/><axis xyz="{axis}"/>'
                f'<limit lower="{lo:.12g}" upper="{hi:.12g}" velocity="{vel:.12g}" effort="200"/>'
                f'<dynamics damping="0.0" friction="0.0"/></joint>')

    tool_tip = np.eye(4)
    tool_tip[2, 3] = TOOL_LENGTH
    parts = [
        '<?xml version="1.0"?>', '<robot name="scara">',
        _link("base_link", 8.0, (0.12, 0.12, SHOULDER_HEIGHT), (0.0, 0.0, SHOULDER_HEIGHT / 2), "0.3 0.3 0.35 1"),
        _link("link1", 3.0, (a1, 0.08, 0.05), (a1 / 2, 0.0, 0.0), "0.85 0.85 0.9 1"),
        _link("link2", 2.0, (a2, 0.07, 0.05), (a2 / 2, 0.0, 0.0), "0.85 0.85 0.9 1"),
        _link("quill_link", 0.5, (0.025, 0.025, 0.25), (0.0, 0.0, 0.125), "0.6 0.6 0.6 1"),
        '<link name="flange"><inertial><mass value="0.3"/>'
        '<inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial>'
        f'<visual><origin xyz="0 0 {TOOL_LENGTH / 2}"/><geometry><cylinder radius="{TOOL_RADIUS}" '
        f'length="{TOOL_LENGTH}"/></geometry><material name="tool_m"><color rgba="0.2 0.2 0.2 1"/></material>'
        '</visual></link>',
        joint(names[0], "revolute", "base_link", "link1", f"0 0 {SHOULDER_HEIGHT}", "0 0 1"),
        joint(names[1], "revolute", "link1", "link2", f"{a1} 0 0", "0 0 1"),
        joint(names[2], "prismatic", "link2", "quill_link", f"{a2} 0 {kin.flange_height - SHOULDER_HEIGHT}",
              "0 0 -1"),
        joint(names[3], "revolute", "quill_link", "flange", "0 0 0", "0 0 -1", rpy=f"{np.pi:.12g} 0 0"),
        _fixed("tool_tip", "flange", tool_tip),
        _fixed("left_camera_optical_frame", "flange", rig.flange_to_left),
        _fixed("right_camera_optical_frame", "flange", rig.flange_to_right),
        "</robot>",
    ]
    return "\n".join(parts)
