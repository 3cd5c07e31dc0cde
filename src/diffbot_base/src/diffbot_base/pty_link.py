"""A pseudo-terminal that plays a USB serial device: the device side holds the master, the host
opens the slave through a symlink (like /dev/ttyACM0). No ROS.

:meth:`PtyDevice.unplug` closes the pair and removes the symlink (the host's reads fail, as when
the USB cable is pulled); :meth:`PtyDevice.plug` makes a new pair and symlink.
"""
from __future__ import annotations

import errno
import os
import select
import time
import tty
from typing import Optional


class PtyDevice:
    def __init__(self, link_path: str) -> None:
        self.link_path = link_path
        self.master: Optional[int] = None
        self.slave: Optional[int] = None
        self.slave_name: Optional[str] = None

    @property
    def plugged(self) -> bool:
        return self.master is not None

    def plug(self) -> str:
        """Create the pty and the symlink; return the slave device name."""
        if self.master is not None:
            return self.slave_name
        master, slave = os.openpty()
        tty.setraw(slave)            # no echo, no line discipline: bytes pass unchanged
        tty.setraw(master)
        os.set_blocking(master, False)
        self.master, self.slave = master, slave
        self.slave_name = os.ttyname(slave)
        tmp = f"{self.link_path}.tmp{os.getpid()}"
        if os.path.lexists(tmp):
            os.unlink(tmp)
        directory = os.path.dirname(self.link_path)
        if directory:
            os.makedirs(directory, exist_ok=True)
        os.symlink(self.slave_name, tmp)
        os.replace(tmp, self.link_path)   # atomic: the host never sees a half-made link
        return self.slave_name

    def unplug(self) -> None:
        """Remove the symlink and close both ends (the host sees the device vanish)."""
        try:
            if os.path.islink(self.link_path):
                os.unlink(self.link_path)
        except OSError:
            pass
        for fd in (self.master, self.slave):
            if fd is not None:
                try:
                    os.close(fd)
                except OSError:
                    pass
        self.master = self.slave = self.slave_name = None

    def read(self, timeout: float) -> bytes:
        """Bytes the host wrote (b'' after ``timeout`` s or while unplugged)."""
        fd = self.master          # unplug() may run in another thread
        if fd is None:
            time.sleep(timeout)
            return b""
        try:
            ready, _, _ = select.select([fd], [], [], timeout)
            if not ready:
                return b""
            return os.read(fd, 4096)
        except (BlockingIOError, InterruptedError, ValueError):
            return b""
        except OSError as err:
            if err.errno in (errno.EIO, errno.EBADF):
                time.sleep(timeout)
                return b""
            raise

    def write(self, data: bytes) -> int:
        """Write what the device sends; bytes that do not fit the pty buffer are dropped
        (a UART does not wait for a host that does not read)."""
        fd = self.master
        if fd is None or not data:
            return 0
        done = 0
        while done < len(data):
            try:
                n = os.write(fd, data[done:])
            except (BlockingIOError, InterruptedError, ValueError):
                break
            except OSError as err:
                if err.errno in (errno.EIO, errno.EBADF):
                    break
                raise
            if n <= 0:
                break
            done += n
        return done

    def close(self) -> None:
        self.unplug()
