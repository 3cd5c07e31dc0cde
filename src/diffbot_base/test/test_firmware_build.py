"""The firmware builds offline from one command (make -C firmware) with Debian's AVR toolchain,
and its protocol constants agree with diffbot_base.protocol. No skipping: a missing toolchain
(gcc-avr, avr-libc, arduino-core-avr, make; scripts/packages.d/hardware.txt) fails the test."""
import pathlib
import re
import shutil
import subprocess
import tempfile

from diffbot_base import protocol as p

FIRMWARE = pathlib.Path(__file__).resolve().parents[3] / "firmware"
HEADER = FIRMWARE / "diffbot_firmware" / "rosserial_protocol.h"


def defines():
    out = {}
    for m in re.finditer(r"^#define\s+RS_(\w+)\s+(\S+)", HEADER.read_text(), re.M):
        value = m.group(2)
        out[m.group(1)] = value.strip('"') if value.startswith('"') else int(value, 0)
    return out


def test_protocol_constants_match_the_python_side():
    d = defines()
    expected = {
        "SYNC_FLAG": p.SYNC_FLAG, "PROTOCOL_VERSION": p.PROTOCOL_VERSION,
        "HEADER_SIZE": p.HEADER_SIZE, "FRAME_OVERHEAD": p.FRAME_OVERHEAD,
        "ID_PUBLISHER": p.ID_PUBLISHER, "ID_SUBSCRIBER": p.ID_SUBSCRIBER,
        "ID_SERVICE_SERVER": p.ID_SERVICE_SERVER, "ID_SERVICE_CLIENT": p.ID_SERVICE_CLIENT,
        "ID_PARAMETER_REQUEST": p.ID_PARAMETER_REQUEST, "ID_LOG": p.ID_LOG,
        "ID_TIME": p.ID_TIME, "ID_TX_STOP": p.ID_TX_STOP, "FIRST_USER_ID": p.FIRST_USER_ID,
        "LOG_DEBUG": p.LOG_DEBUG, "LOG_INFO": p.LOG_INFO, "LOG_WARN": p.LOG_WARN,
        "LOG_ERROR": p.LOG_ERROR, "LOG_FATAL": p.LOG_FATAL,
        "MAX_SUBSCRIBERS": p.MEGA_MAX_SUBSCRIBERS, "MAX_PUBLISHERS": p.MEGA_MAX_PUBLISHERS,
        "INPUT_SIZE": p.MEGA_INPUT_SIZE, "OUTPUT_SIZE": p.MEGA_OUTPUT_SIZE,
        "FRAME_TIMEOUT_MS": round(p.DEVICE_FRAME_TIMEOUT * 1000),
        "SYNC_INTERVAL_MS": round(p.DEVICE_SYNC_INTERVAL * 1000),
        "SYNC_TIMEOUT_MS": round(p.DEVICE_SYNC_TIMEOUT * 1000),
    }
    for name, value in expected.items():
        assert d.get(name) == value, f"RS_{name} in {HEADER.name} is {d.get(name)!r}, Python {value!r}"
    # the md5s the firmware announces are genpy's
    from geometry_msgs.msg import Twist, Vector3Stamped
    assert d["MD5_TWIST"] == Twist._md5sum
    assert d["MD5_VECTOR3_STAMPED"] == Vector3Stamped._md5sum


def test_firmware_builds_offline():
    for tool in ("make", "avr-g++", "avr-gcc", "avr-objcopy", "avr-size", "gcc"):
        assert shutil.which(tool), f"{tool} missing: install scripts/packages.d/hardware.txt"
    with tempfile.TemporaryDirectory() as build:
        result = subprocess.run(["make", "-C", str(FIRMWARE), f"BUILD={build}", "all", "sim"],
                                capture_output=True, text=True, timeout=600)
        assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
        elf = pathlib.Path(build) / "diffbot_firmware.elf"
        hexfile = pathlib.Path(build) / "diffbot_firmware.hex"
        assert elf.stat().st_size > 0 and hexfile.read_text().startswith(":")
        flash = int(re.search(r"Program:\s+(\d+) bytes", result.stdout).group(1))
        ram = int(re.search(r"Data:\s+(\d+) bytes", result.stdout).group(1))
        assert 2000 < flash < 256 * 1024 and ram < 8 * 1024      # fits the ATmega2560
        symbols = subprocess.run(["avr-nm", "-C", str(elf)], capture_output=True, text=True).stdout
        # the encoder interrupts INT4 (pin 19) and INT5 (pin 18), and USART0 RX, are handled
        for vector in (5, 6, 25):
            assert re.search(rf" T __vector_{vector}$", symbols, re.M), f"__vector_{vector} missing"
        assert (pathlib.Path(build) / "simavr_uart_pty").exists()
