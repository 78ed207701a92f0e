"""``scara_firmware_sim``: the reference firmware's AVR build, run in simavr on a pseudo-terminal.

Builds ``firmware/`` (``make sim``: the ATmega2560 ELF and the simavr harness) when needed, then runs the
harness: the real binary's UART0 on a pty linked at ``--link``, its steppers modelled from the STEP/DIR
pins, the limit switches and the vacuum sensor driven from that model, paced to the wall clock. It takes
the options of ``scara_firmware_emulator`` (``--start``, ``--seed``, ``--corrupt-rate``, ``--drop-rate``,
``--unplug-after/--unplug-for``, ``--stall-after/--stall-for``), so the driver's tests run against either.
The firmware folder is found next to this source tree, or at ``$IBVS_FIRMWARE_DIR``.
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
from collections.abc import Sequence
from pathlib import Path

from ibvs_common.processes import machine_lock
from ibvs_core.errors import IbvsInputError
from scara_driver_sim.firmware_emulator import add_firmware_options

BUILD_LOCK_PATH = Path(tempfile.gettempdir()) / f"ibvs_firmware_build.{os.getuid()}.lock"
BUILD_LOCK_TIMEOUT_S = 300.0


class FirmwareBuildError(IbvsInputError):
    """The firmware folder is missing, or its AVR build or harness does not build (toolchain missing?)."""


def firmware_dir() -> Path:
    """``$IBVS_FIRMWARE_DIR``, else the ``firmware/`` folder above this package's source."""
    if os.environ.get("IBVS_FIRMWARE_DIR"):
        return Path(os.environ["IBVS_FIRMWARE_DIR"])
    for parent in Path(__file__).resolve().parents:
        if (parent / "firmware" / "Makefile").is_file():
            return parent / "firmware"
    raise FirmwareBuildError("firmware/ not found: set IBVS_FIRMWARE_DIR to the repository's firmware folder")


def make(folder: Path, *arguments: str) -> subprocess.CompletedProcess:
    """``make`` in ``folder`` under the machine-wide build lock: two processes (a test run's workers, two
    simulated controllers) building the same objects at once would corrupt them."""
    with machine_lock(BUILD_LOCK_PATH, BUILD_LOCK_TIMEOUT_S):
        return subprocess.run(["make", "-C", str(folder), *arguments], capture_output=True, text=True)


def build(folder: Path) -> tuple[Path, Path]:
    """``make sim`` in ``folder``; returns the ELF and the harness."""
    result = make(folder, "-s", "sim")
    if result.returncode != 0:
        raise FirmwareBuildError(f"make sim in {folder} failed (apt-get install gcc-avr avr-libc simavr "
                                 f"libsimavr-dev libelf-dev):\n{result.stdout}{result.stderr}")
    return folder / "build" / "scara_firmware.elf", folder / "build" / "scara_firmware_sim"


def build_parser() -> argparse.ArgumentParser:
    """The emulator's link, start and fault options, for the simulated AVR."""
    return add_firmware_options(argparse.ArgumentParser(prog="scara_firmware_sim", description=__doc__.splitlines()[0]))


def main(argv: Sequence[str] | None = None) -> int:
    """Build if needed, then run the harness in this process (it handles SIGINT/SIGTERM)."""
    args = build_parser().parse_args(argv)
    try:
        elf, harness = build(firmware_dir())
    except FirmwareBuildError as exc:
        print(f"scara_firmware_sim: {exc}", file=sys.stderr)
        return 2
    Path(args.link).parent.mkdir(parents=True, exist_ok=True)
    command = [str(harness), "--elf", str(elf), "--link", args.link, "--start", *(str(v) for v in args.start),
               "--seed", str(args.seed), "--corrupt-rate", str(args.corrupt_rate), "--drop-rate", str(args.drop_rate),
               "--unplug-after", str(args.unplug_after), "--unplug-for", str(args.unplug_for),
               "--stall-after", str(args.stall_after), "--stall-for", str(args.stall_for)]
    sys.stdout.flush()
    os.execv(command[0], command)
    return 0


if __name__ == "__main__":
    sys.exit(main())
