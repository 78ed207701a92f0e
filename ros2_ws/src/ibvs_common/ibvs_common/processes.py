"""Starting, watching and stopping the product's ROS processes (used by the launcher and the tests), and the
machine-wide file lock that serializes what two of them must not do at once."""
from __future__ import annotations

import fcntl
import os
import shutil
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import TextIO

from ibvs_common.scheduling import Scheduling, SchedulingError


@contextmanager
def machine_lock(path: Path, timeout_s: float) -> Iterator[bool]:
    """Hold an exclusive lock on the file ``path`` (created if missing) for the ``with`` block; yields whether it
    was acquired: after ``timeout_s``, or when the file cannot be opened, the caller goes on without it. The
    kernel releases the lock of a process that dies."""
    try:
        handle = open(path, "a")
    except OSError:
        yield False
        return
    with handle:
        deadline = time.monotonic() + timeout_s
        while True:
            try:
                fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
                break
            except BlockingIOError:
                if time.monotonic() >= deadline:
                    yield False
                    return
                time.sleep(0.01)
        try:
            yield True
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)


def find_executable(package: str, executable: str) -> str:
    """Path of a node executable: ``<prefix>/lib/<package>/<executable>`` of a colcon install on
    ``AMENT_PREFIX_PATH`` (as ``ros2 run`` finds it), else the console script next to this Python."""
    for prefix in filter(None, os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep)):
        candidate = Path(prefix) / "lib" / package / executable
        if candidate.is_file() and os.access(candidate, os.X_OK):
            return str(candidate)
    candidate = Path(sys.executable).parent / executable
    if candidate.is_file():
        return str(candidate)
    found = shutil.which(executable)
    if found is None:
        raise FileNotFoundError(f"executable {executable!r} of package {package!r} not found "
                                f"(run the README's set-up, or colcon build)")
    return found


class ManagedProcess:
    """One child process in its own process group, its output streamed line by line with a prefix, on the
    cores and with the priority of ``scheduling`` (raises :class:`SchedulingError`, the child stopped, when
    they cannot be set)."""

    def __init__(self, name: str, command: Sequence[str], env: Mapping[str, str],
                 output: TextIO | None = None, on_line: Callable[[str], None] | None = None,
                 scheduling: Scheduling | None = None) -> None:
        self.name = name
        self.command = list(command)
        self.lines: list[str] = []
        self._output = output
        self._on_line = on_line
        self._process = subprocess.Popen(self.command, env=dict(env), stdout=subprocess.PIPE,
                                         stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, text=True,
                                         bufsize=1, start_new_session=True)
        if scheduling is not None and not scheduling.is_default:
            try:
                scheduling.apply(self._process.pid)
            except SchedulingError:
                self._process.kill()
                self._process.wait()
                raise
        self._reader = threading.Thread(target=self._pump, name=f"log-{name}", daemon=True)
        self._reader.start()

    @property
    def pid(self) -> int:
        """Process id of the child."""
        return self._process.pid

    def _pump(self) -> None:
        assert self._process.stdout is not None
        for line in self._process.stdout:
            line = line.rstrip("\n")
            self.lines.append(line)
            if self._output is not None:
                print(f"[{self.name}] {line}", file=self._output, flush=True)
            if self._on_line is not None:
                self._on_line(line)

    def poll(self) -> int | None:
        """Exit code, or None while running."""
        return self._process.poll()

    def wait(self, timeout: float | None = None) -> int:
        """Wait for the exit code (raises ``subprocess.TimeoutExpired``)."""
        code = self._process.wait(timeout)
        self._reader.join(timeout=2.0)
        return code

    def stop(self, timeout: float = 10.0) -> int:
        """SIGINT (the nodes' clean shutdown), then SIGTERM, then SIGKILL; returns the exit code."""
        for signum, grace in ((signal.SIGINT, timeout), (signal.SIGTERM, 3.0), (signal.SIGKILL, 3.0)):
            if self.poll() is not None:
                break
            try:
                os.killpg(self._process.pid, signum)
            except ProcessLookupError:
                break
            try:
                return self.wait(grace)
            except subprocess.TimeoutExpired:
                continue
        return self.wait()
