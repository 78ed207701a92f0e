"""The right camera rendered in a second process while the world's own process renders the left.

PyBullet holds the interpreter lock while it renders, so the two images of a pair cannot be rendered by two
threads at once; a second process can. It builds the same scene from the same scenario, and for each pair
it is given the poses of what moves (the robot's joints, the part's base) and the right camera's view, and
answers the raw RGB image. Lens distortion and noise are applied by the caller, in the order of a single
process, so images are the same as rendered by one process (tests/test_world.py compares them).

The worker is ``python -m scara_driver_sim.render_worker FD`` (a plain child process: no re-import of the
parent's main module, whatever started it), talking over a socket pair; it ends when the socket closes (the
world closed, or the parent died). A Ctrl-C (or a launcher's SIGINT to the process group) is its parent's to
handle, which closes the socket when it stops: the worker runs in a process group of its own (so a group's
SIGINT does not reach it even during its imports, which broke it with a traceback once) and ignores SIGINT.
A worker that does not report ready within ``READY_TIMEOUT_S``, or does not answer a frame within
``FRAME_TIMEOUT_S``, is killed and the caller gets a ``RuntimeError`` naming it, instead of a driver that
hangs without a word.
"""
from __future__ import annotations

import signal
import socket
import subprocess
import sys
from dataclasses import dataclass
from multiprocessing.connection import Connection

import numpy as np

from scara_description.kinematics import ScaraKinematics
from scara_driver_sim.scenario import Scenario

JOIN_TIMEOUT_S = 5.0
READY_TIMEOUT_S = 120.0
FRAME_TIMEOUT_S = 30.0
WORKER_COMMAND = (sys.executable, "-m", "scara_driver_sim.render_worker")


@dataclass(frozen=True)
class SceneState:
    """What moves in the scene: the robot's joints, the part's base pose, and the camera's view matrix."""

    joints: tuple[float, ...]
    part_position: tuple[float, float, float]
    part_orientation: tuple[float, float, float, float]
    view_matrix: tuple[float, ...]


def serve(connection: Connection) -> None:
    """The worker's loop: build the scene it is sent, then render each state it is sent, until end of file."""
    from scara_driver_sim.world import SimWorld

    scenario, renderer, kinematics = connection.recv()
    world = SimWorld(scenario, renderer=renderer, kinematics=kinematics)
    try:
        connection.send(world.renderer)
        while True:
            try:
                state: SceneState = connection.recv()
            except EOFError:
                return
            world.show(state)
            connection.send_bytes(world.render_view(list(state.view_matrix)).tobytes())
    finally:
        world.close()


class RenderWorker:
    """A second process that renders one camera of the scene (see the module's text)."""

    def __init__(self, scenario: Scenario, renderer: str, kinematics: ScaraKinematics) -> None:
        ours, theirs = socket.socketpair()
        self._process = subprocess.Popen([*WORKER_COMMAND, str(theirs.fileno())], pass_fds=(theirs.fileno(),),
                                         process_group=0)
        theirs.close()
        self._connection = Connection(ours.detach())
        try:
            self._connection.send((scenario, renderer, kinematics))
            self._wait_for_answer(READY_TIMEOUT_S, "report ready")
            self.renderer = self._connection.recv()
        except (EOFError, OSError) as exc:
            self._connection.close()
            raise RuntimeError(f"the render worker ended before it was ready (exit code "
                               f"{self._process.wait(JOIN_TIMEOUT_S)})") from exc
        self._shape = (scenario.camera.height, scenario.camera.width, 3)

    def _wait_for_answer(self, timeout_s: float, what: str) -> None:
        if not self._connection.poll(timeout_s):
            self._connection.close()
            self._process.kill()
            self._process.wait()
            raise RuntimeError(f"the render worker did not {what} within {timeout_s:g} s; it was stopped")

    def start(self, state: SceneState) -> None:
        """Begin rendering the view of ``state``; :meth:`result` returns the image."""
        self._connection.send(state)

    def result(self) -> np.ndarray:
        """The image (HxWx3 uint8) asked for by the last :meth:`start`."""
        image = np.empty(self._shape, dtype=np.uint8)
        self._wait_for_answer(FRAME_TIMEOUT_S, "answer a frame")
        self._connection.recv_bytes_into(memoryview(image).cast("B"))
        return image

    def close(self) -> None:
        """End the worker process."""
        self._connection.close()
        try:
            self._process.wait(JOIN_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            self._process.kill()
            self._process.wait()


if __name__ == "__main__":
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    serve(Connection(int(sys.argv[1])))
