"""The ROS environment every process of the product runs with (nodes, launcher, tests, CI).

- ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``: DDS discovery stays on this machine;
- ``ROS_DOMAIN_ID``: given per run (tests and the launcher pick a fresh one, not in use on this machine, so
  parallel runs don't mix); a process that sets up a run's environment holds its domain for its lifetime (a
  shared lock on ``$TMPDIR/ibvs_domain.<uid>.<id>.lock``), so a runner between two trials, with no DDS
  participant, still keeps other runs' picks off its domain;
- ``ROS_LOG_DIR``: inside the work tree or a temporary directory, never ``~/.ros``;
- ``FASTRTPS_DEFAULT_PROFILES_FILE``: the shipped Fast DDS profile (large SHM segment, UDP on 127.0.0.1);
- ``RMW_IMPLEMENTATION=rmw_fastrtps_cpp``.

Run ``python -m ibvs_common.ros_env [--domain-id N] [--log-dir DIR]`` to print ``export`` lines for a shell.
"""
from __future__ import annotations

import argparse
import fcntl
import os
import random
import socket
import tempfile
from collections.abc import Mapping, MutableMapping
from importlib import resources
from pathlib import Path
from typing import TextIO

from ibvs_core.errors import IbvsInputError

LARGEST_DOMAIN_ID = 232
"""The largest ROS_DOMAIN_ID Fast DDS accepts (its UDP port formula)."""

DISCOVERY_RANGE = "LOCALHOST"
RMW_IMPLEMENTATION = "rmw_fastrtps_cpp"
MAX_DOMAIN_ID = 101
DOMAIN_DRAWS = 20
PROBED_PARTICIPANTS = 4
RTPS_PORT_BASE, RTPS_DOMAIN_GAIN, RTPS_PARTICIPANT_GAIN, RTPS_METATRAFFIC_UNICAST_OFFSET = 7400, 250, 2, 10


def fastdds_profile_path() -> Path:
    """Absolute path of the shipped Fast DDS XML profile."""
    return Path(str(resources.files("ibvs_common").joinpath("fastdds_localhost.xml"))).resolve()


def domain_in_use(domain_id: int, participants: int = PROBED_PARTICIPANTS) -> bool:
    """Whether a DDS participant of ``domain_id`` runs on this machine: one of the first participants'
    metatraffic unicast ports (RTPS: 7400 + 250 domain + 10 + 2 participant) is bound."""
    for participant in range(participants):
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
            try:
                probe.bind(("0.0.0.0", RTPS_PORT_BASE + RTPS_DOMAIN_GAIN * domain_id + RTPS_METATRAFFIC_UNICAST_OFFSET
                            + RTPS_PARTICIPANT_GAIN * participant))
            except OSError:
                return True
    return False


_held_domains: dict[int, TextIO] = {}


def domain_lock_path(domain_id: int) -> Path:
    """The file whose lock marks ``domain_id`` as taken by a run of this user on this machine."""
    return Path(tempfile.gettempdir()) / f"ibvs_domain.{os.getuid()}.{domain_id}.lock"


def hold_domain(domain_id: int) -> None:
    """Mark ``domain_id`` as this process's run's until the process ends (a shared lock, which the kernel
    drops at exit; several processes of one run may hold it). Best effort: a file that cannot be opened or
    locked leaves the domain unmarked."""
    if domain_id in _held_domains:
        return
    try:
        handle = open(domain_lock_path(domain_id), "a")
        fcntl.flock(handle, fcntl.LOCK_SH | fcntl.LOCK_NB)
    except OSError:
        return
    _held_domains[domain_id] = handle


def domain_held(domain_id: int) -> bool:
    """Whether a process (this one included) holds ``domain_id`` (:func:`hold_domain`); only holders create
    the lock file, a probe does not."""
    try:
        handle = open(domain_lock_path(domain_id))
    except OSError:
        return False
    with handle:
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            return True
        fcntl.flock(handle, fcntl.LOCK_UN)
        return False


def domain_free(domain_id: int) -> bool:
    """Whether no run on this machine uses ``domain_id``: none holds it and no participant's ports are bound."""
    return not domain_held(domain_id) and not domain_in_use(domain_id)


def pick_domain_id() -> int:
    """A domain id in 1..101 for a new run: random (seeded by the process id and the OS), and not one that
    another run on this machine uses (a participant's ports bound, or held by a run), when a free one is found
    within a few draws."""
    rng = random.Random(os.getpid() ^ int.from_bytes(os.urandom(4), "little"))
    candidates = [rng.randint(1, MAX_DOMAIN_ID) for _ in range(DOMAIN_DRAWS)]
    return next((domain for domain in candidates if domain_free(domain)), candidates[0])


def ros_environment(base: Mapping[str, str] | None = None, domain_id: int | None = None,
                    log_dir: str | os.PathLike | None = None) -> dict[str, str]:
    """A copy of ``base`` (default ``os.environ``) with the product's ROS settings forced.

    Used by the launcher and the tests for the processes they start: discovery is forced to LOCALHOST,
    the domain id is ``domain_id`` (or the one in ``base``, or a fresh one; this process holds it from now
    on, :func:`hold_domain`), the log directory is ``log_dir`` (or the one in ``base``, or a temporary
    directory).
    """
    env = dict(os.environ if base is None else base)
    if domain_id is None:
        domain_id = int(env["ROS_DOMAIN_ID"]) if env.get("ROS_DOMAIN_ID", "").isdigit() else pick_domain_id()
    if not 0 <= domain_id <= LARGEST_DOMAIN_ID:
        raise IbvsInputError(f"ROS_DOMAIN_ID must be in 0..{LARGEST_DOMAIN_ID}, got {domain_id}")
    hold_domain(domain_id)
    profile = str(fastdds_profile_path())
    env.update({
        "ROS_AUTOMATIC_DISCOVERY_RANGE": DISCOVERY_RANGE,
        "ROS_DOMAIN_ID": str(domain_id),
        "ROS_LOG_DIR": str(log_dir or env.get("ROS_LOG_DIR") or Path(tempfile.gettempdir()) / "ibvs_ros_log"),
        "FASTRTPS_DEFAULT_PROFILES_FILE": profile,
        "FASTDDS_DEFAULT_PROFILES_FILE": profile,
        "RMW_IMPLEMENTATION": env.get("RMW_IMPLEMENTATION", RMW_IMPLEMENTATION),
    })
    return env


def apply_ros_environment(environ: MutableMapping[str, str] = os.environ) -> None:
    """Fill in the product's ROS settings that the caller's environment leaves unset (a node's start-up).

    A node started by hand keeps what its user set (e.g. a domain id shared with other machines);
    what is missing gets the product's defaults (LOCALHOST discovery, domain 0, the Fast DDS profile).
    """
    defaults = ros_environment({}, domain_id=int(environ.get("ROS_DOMAIN_ID", "0") or 0),
                               log_dir=environ.get("ROS_LOG_DIR"))
    for key, value in defaults.items():
        environ.setdefault(key, value)


def main(argv: list[str] | None = None) -> int:
    """Print ``export`` lines of the product's ROS environment for a POSIX shell."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--domain-id", type=int, default=None, help="ROS_DOMAIN_ID (default: a fresh one)")
    parser.add_argument("--log-dir", default=None, help="ROS_LOG_DIR")
    args = parser.parse_args(argv)
    env = ros_environment({}, domain_id=args.domain_id, log_dir=args.log_dir)
    for key in sorted(env):
        print(f"export {key}='{env[key]}'")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
