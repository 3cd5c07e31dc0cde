"""Host-side pieces of the rosserial link that need no ROS master: the node's config, message
class lookup by type name with the md5 check, and the link's timing rules.

The ROS adapter (:mod:`diffbot_base.ros.serial_node`) use them; pytest tests them.
"""
from __future__ import annotations

import importlib
from dataclasses import dataclass
from typing import Any, Optional, Tuple

from . import protocol
from .params import check_ranges, param_error, ranged


@dataclass(frozen=True)
class SerialNodeConfig:
    """Private parameters of ``serial_node`` (rosserial_python names and defaults)."""

    port: str = "/dev/ttyUSB0"          # serial device; a first command-line argument overrides it
    baud: int = ranged(57600, gt=0)      # [bit/s]
    fix_pyserial_for_test: bool = False  # open with rtscts/dsrdtr (upstream's pty work-around)
    # beyond upstream (defaults keep upstream behaviour or make it safer):
    sync_timeout: float = ranged(protocol.HOST_SYNC_TIMEOUT, gt=0)  # no time request this long: re-request [s]
    reset_delay: float = ranged(2.0, ge=0)        # wait after opening before the second request-topics [s]
    reopen_interval: float = ranged(0.25, gt=0)   # retry period while the port is missing [s]
    service_timeout: float = ranged(5.0, gt=0)    # device service server must answer within this [s]
    # a configured ros_lib device sends at least a time request every 2.5 s: silence longer than
    # this means it rebooted (it then waits, silent, for a topic request) -> request topics [s];
    # 0 disables (then only sync_timeout applies, as upstream)
    silence_timeout: float = ranged(3.0, ge=0)

    def __post_init__(self) -> None:
        check_ranges(self)
        if not self.port:
            raise param_error("port", "a serial device path", self.port)

    @property
    def byte_time(self) -> float:
        """Seconds per byte on the wire (8N1: 10 bits)."""
        return 10.0 / self.baud


class TypeRefused(Exception):
    """A TopicInfo the host cannot serve: unknown type or md5 mismatch (one clear message)."""


def split_type(type_name: str) -> Tuple[str, str]:
    """('pkg', 'Type') of 'pkg/Type', or TypeRefused."""
    parts = type_name.split("/")
    if len(parts) != 2 or not all(p.isidentifier() for p in parts):
        raise TypeRefused(f"'{type_name}' is not a message type name of the form pkg/Type")
    return parts[0], parts[1]


def load_class(type_name: str, kind: str = "msg") -> Any:
    """The genpy class for 'pkg/Type' (``kind`` 'msg' or 'srv'), or TypeRefused."""
    pkg, name = split_type(type_name)
    try:
        module = importlib.import_module(f"{pkg}.{kind}")
        return getattr(module, name)
    except (ImportError, AttributeError) as err:
        raise TypeRefused(f"message type '{type_name}' is not available on this host ({err}); "
                          f"install its Python package") from None


def check_md5(type_name: str, host_md5: str, device_md5: str, what: str) -> None:
    """TypeRefused when the device was built with another definition of the message."""
    if device_md5 != host_md5:
        raise TypeRefused(f"{what}: md5sum mismatch for '{type_name}': device {device_md5}, "
                          f"host {host_md5} (the firmware was built with another message "
                          f"definition; rebuild it)")


def message_class(info: protocol.TopicInfo, what: str) -> Any:
    """Class for a publisher/subscriber TopicInfo, checked by md5."""
    cls = load_class(info.message_type, "msg")
    check_md5(info.message_type, cls._md5sum, info.md5sum, what)
    return cls


def service_classes(info: protocol.TopicInfo, side: str, what: str) -> Tuple[Any, Any, Any]:
    """(service class, request class, response class) for a service TopicInfo.

    ``side`` is 'request' or 'response': which of the two md5s the TopicInfo carries.
    """
    srv = load_class(info.message_type, "srv")
    cls = srv._request_class if side == "request" else srv._response_class
    check_md5(info.message_type, cls._md5sum, info.md5sum, what)
    return srv, srv._request_class, srv._response_class


def receive_limit(buffer_size: Optional[int]) -> int:
    """Largest payload the host may send to a device subscriber that announced ``buffer_size``."""
    if buffer_size is None or buffer_size <= 0:
        return protocol.MAX_PAYLOAD
    return min(buffer_size, protocol.MAX_PAYLOAD)
