"""A pseudo-terminal whose device end is linked at a path, like a USB serial adapter.

The emulator keeps the master end; a reader opens ``path`` (a symlink to the slave,
e.g. ``/dev/pts/7``) with pyserial exactly as it would open ``/dev/ttyUSB0``.
:meth:`PtyLink.vanish` unplugs it (the link disappears and the reader's reads fail);
:meth:`PtyLink.appear` plugs a fresh one back in at the same path.
"""

from __future__ import annotations

import contextlib
import errno
import os
import termios
import tty
from pathlib import Path


class PtyLink:
    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.master = -1
        self._slave = -1
        self.appear()

    def appear(self) -> None:
        """Create a pty and link its device end at :attr:`path`."""
        master, slave = os.openpty()
        # Raw: no echo, no CR/LF translation, no signals from ^C or ^Y bytes in the data.
        tty.setraw(slave, termios.TCSANOW)
        os.set_blocking(master, False)
        self.master, self._slave = master, slave
        target = os.ttyname(slave)
        temporary = self.path.with_name(self.path.name + ".new")
        with contextlib.suppress(FileNotFoundError):
            temporary.unlink()
        os.symlink(target, temporary)
        # Atomic replace: a reader never sees a half-made link.
        os.replace(temporary, self.path)

    def vanish(self) -> None:
        """Unplug: remove the link and close both ends (the reader sees the port die)."""
        with contextlib.suppress(FileNotFoundError):
            self.path.unlink()
        for fd in (self.master, self._slave):
            if fd >= 0:
                os.close(fd)
        self.master = self._slave = -1

    close = vanish

    @property
    def present(self) -> bool:
        return self.master >= 0

    def read(self, limit: int = 4096) -> bytes:
        """Bytes the host sent (non-blocking; b"" when none)."""
        if self.master < 0:
            return b""
        try:
            return os.read(self.master, limit)
        except BlockingIOError:
            return b""
        except OSError as error:
            if error.errno == errno.EIO:  # no process has the device end open
                return b""
            raise

    def write(self, data: bytes) -> int:
        """Write what fits now; returns the bytes written (the rest is the caller's to drop
        or retry: a real device's UART does not wait for a slow host either)."""
        if self.master < 0 or not data:
            return 0
        try:
            return os.write(self.master, data)
        except BlockingIOError:
            return 0
        except OSError as error:
            if error.errno == errno.EIO:
                return 0
            raise

    def drain_host_input(self) -> None:
        """Drop what is queued towards the host (the device's output buffer on unplug)."""
        if self._slave >= 0:
            termios.tcflush(self._slave, termios.TCIFLUSH)
