"""The reference firmware (firmware/): the ATmega2560 build fits the chip, and the portable core's C tests pass."""
import re

from scara_driver_sim.firmware_sim import firmware_dir
from scara_driver_sim.firmware_sim import make as make_in


def make(*targets):
    return make_in(firmware_dir(), *targets)


def test_the_avr_build_reports_its_flash_and_ram_use_within_the_atmega2560():
    result = make("all")
    assert result.returncode == 0, result.stdout + result.stderr
    flash = re.search(r"Program:\s+(\d+) bytes", result.stdout)
    ram = re.search(r"Data:\s+(\d+) bytes", result.stdout)
    assert flash and ram, result.stdout
    assert 0 < int(flash.group(1)) < 256 * 1024 - 8 * 1024, "flash minus the bootloader"
    assert 0 < int(ram.group(1)) < 8 * 1024 - 1024, "RAM, with a kilobyte left for the stack"


def test_the_host_built_core_passes_its_tests():
    result = make("test")
    assert result.returncode == 0, result.stdout + result.stderr
    summary = re.search(r"^(\d+) passed, (\d+) failed$", result.stdout, re.M)
    assert summary and int(summary.group(1)) >= 40 and summary.group(2) == "0", result.stdout
