"""Benchmark of the PyBullet simulator: physics step, rendering, real-time factor, lockstep throughput.

Prints the figures and writes them as JSON (default results/simulator.json). The real-time factor is
simulated seconds per wall second with two cameras rendered at 30 Hz and physics at 240 Hz, in-process;
lockstep throughput is the same through the ROS graph: the driver node in lockstep mode and an
answering node that replies to every frame (images crossing processes over DDS). Each with the pair
rendered by one process and with the right camera rendered by a second one (``parallel_render``). For
TinyRenderer also one image with the table's top painted (the default) and drawn by TinyRenderer, alternately.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import os
import tempfile
import time
from pathlib import Path

import numpy as np

from ibvs_common.ros_env import ros_environment
from ibvs_core.files import write_atomically
from scara_driver_sim.rendering import opengl_view_matrix
from scara_driver_sim.scenario import CameraSpec, Scenario
from scara_driver_sim.world import SimWorld, egl_available

SIZES = {"640x480": CameraSpec(), "320x240": CameraSpec(width=320, height=240, fx=311.0, fy=311.0, cx=160.0,
                                                        cy=120.5)}


def in_process(renderer: str, camera: CameraSpec, sim_seconds: float, parallel: bool) -> dict[str, float]:
    """Physics step and render times, and the real-time factor, without ROS."""
    world = SimWorld(dataclasses.replace(Scenario(), camera=camera), renderer=renderer, parallel_render=parallel)
    try:
        command = np.array([0.05, -0.05, 0.0, 0.1])
        steps = np.empty(240)
        for i in range(steps.size):
            start = time.perf_counter()
            world.step(command)
            steps[i] = time.perf_counter() - start
        renders = np.empty(10)
        for i in range(renders.size):
            start = time.perf_counter()
            world.render()
            renders[i] = time.perf_counter() - start
        table = {}
        if renderer == "tiny":
            view = opengl_view_matrix(world.camera_poses()[0])
            times = np.empty((10, 2))
            for i in range(times.shape[0]):
                for k, drawn in enumerate((False, True)):
                    start = time.perf_counter()
                    world.render_view(view, table_by_renderer=drawn)
                    times[i, k] = time.perf_counter() - start
            table = {"render_one_table_painted_ms": float(np.median(times[:, 0]) * 1e3),
                     "render_one_table_drawn_ms": float(np.median(times[:, 1]) * 1e3)}
        frames = int(sim_seconds * camera.fps)
        start = time.perf_counter()
        for _ in range(frames):
            world.render()
            for _ in range(int(240 / camera.fps)):
                world.step(command)
        wall = time.perf_counter() - start
    finally:
        world.close()
    return {"physics_step_us": float(np.median(steps) * 1e6), "render_pair_ms": float(np.median(renders) * 1e3),
            "real_time_factor": frames / camera.fps / wall, **table}


def lockstep_throughput(renderer: str, camera: CameraSpec, wall_seconds: float, parallel: bool) -> dict[str, float]:
    """Sim seconds per wall second of the driver node in lockstep, answered by a node in this process."""
    import rclpy
    from rclpy.qos import qos_profile_sensor_data
    from sensor_msgs.msg import Image, JointState

    from ibvs_common.processes import ManagedProcess, find_executable

    with tempfile.TemporaryDirectory() as tmp:
        scenario = Path(tmp) / "scenario.yaml"
        fields = dataclasses.asdict(camera)
        fields["distortion"] = list(fields["distortion"])
        scenario.write_text(json.dumps({"name": "bench", "camera": fields}))
        env = ros_environment(log_dir=tmp)
        os.environ.update(env)
        driver = ManagedProcess("driver", [find_executable("scara_driver_sim", "scara_driver_node"), "--ros-args",
                                           "-p", f"scenario_file:={scenario}", "-p", f"renderer:={renderer}",
                                           "-p", "time_mode:=lockstep", "-p",
                                           f"parallel_render:={str(parallel).lower()}"], env)
        rclpy.init()
        node = rclpy.create_node("lockstep_bench")
        frames: list[float] = []
        publisher = node.create_publisher(JointState, "/scara/joint_velocity_cmd", 10)

        def answer(image: Image) -> None:
            frames.append(image.header.stamp.sec + image.header.stamp.nanosec * 1e-9)
            msg = JointState(name=["shoulder_joint", "elbow_joint", "quill_joint", "wrist_joint"],
                             velocity=[0.05, -0.05, 0.0, 0.1])
            msg.header.stamp = image.header.stamp
            publisher.publish(msg)

        node.create_subscription(Image, "/stereo/left/image_raw", answer, qos_profile_sensor_data)
        try:
            deadline = time.monotonic() + 60.0
            while not frames and time.monotonic() < deadline:
                rclpy.spin_once(node, timeout_sec=0.05)
            start_wall, start_sim = time.monotonic(), frames[-1]
            while time.monotonic() - start_wall < wall_seconds:
                rclpy.spin_once(node, timeout_sec=0.05)
            throughput = (frames[-1] - start_sim) / (time.monotonic() - start_wall)
        finally:
            node.destroy_node()
            rclpy.try_shutdown()
            driver.stop()
    return {"lockstep_sim_s_per_wall_s": throughput}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", type=Path, default=Path("results/simulator.json"))
    parser.add_argument("--sim-seconds", type=float, default=2.0)
    parser.add_argument("--lockstep-seconds", type=float, default=8.0)
    args = parser.parse_args()
    renderers = ["tiny"] + (["egl"] if egl_available() else [])
    report: dict[str, dict] = {}
    print("renderer  size     pair rendered by  physics step  render (pair)  real-time factor  lockstep sim s / wall s"
          "  one image: table painted / drawn")
    for renderer in renderers:
        for size, camera in SIZES.items():
            for parallel in (False, True):
                figures = in_process(renderer, camera, args.sim_seconds, parallel)
                figures |= lockstep_throughput(renderer, camera, args.lockstep_seconds, parallel)
                report[f"{renderer}_{size}{'_parallel' if parallel else ''}"] = figures
                print(f"{renderer:8s}  {size:7s}  {'two processes' if parallel else 'one process':16s}  "
                      f"{figures['physics_step_us']:9.0f} us  {figures['render_pair_ms']:10.1f} ms"
                      f"  {figures['real_time_factor']:16.2f}  {figures['lockstep_sim_s_per_wall_s']:23.2f}"
                      + (f"  {figures['render_one_table_painted_ms']:.1f} / {figures['render_one_table_drawn_ms']:.1f} ms"
                         if "render_one_table_painted_ms" in figures else ""), flush=True)
    write_atomically(args.json, json.dumps(report, indent=2))
    print(f"written {args.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
