"""A pseudo-terminal whose device end is linked at a path, like a USB serial adapter.

The emulator keeps the master end; a reader opens ``path`` (a symlink to the slave,
e.g. ``/dev/pts/7``) with pyserial exactly as it would open ``/dev/ttyUSB0``.
:meth:`PtyLink.vanish` unplugs it (the link disappears and the reader's reads fail);
:meth:`PtyLink.appear` plugs a fresh one back in at the same path.

The link never replaces anything live: a path that exists (a user's file, a real device
node such as ``/dev/ttyUSB0``, a link another running program made) is refused with
:class:`LinkError`, and only the very link this object made is ever removed. The one
exception is a stale link: a symlink to a pseudo-terminal (``/dev/pts/N``) that no longer
exists is what an emulator killed before it could clean up leaves, nothing can be using
it, and refusing it would make the user clean up after a crash. It is replaced, and
:attr:`PtyLink.replaced_stale` says so (the caller tells the user).
"""

from __future__ import annotations

import contextlib
import errno
import os
import stat
import termios
import tty
from pathlib import Path


class LinkError(FileExistsError):
    """The link's path is taken by something this emulator did not make."""


PTY_DEVICES = "/dev/pts/"


def _stale_pty_link(path: Path, own_pty: str) -> tuple[int, int] | None:
    """(st_dev, st_ino) of ``path`` when it is a symlink to a pty that no longer exists
    (an emulator died and left it), else None. ``own_pty`` is the pty this emulator just
    opened: the kernel reuses a freed pty's number, so a stale link often points at it,
    and a number is reused only once its old holder has closed it."""
    try:
        status = os.lstat(path)
        target = os.readlink(path)
    except OSError:
        return None
    if not stat.S_ISLNK(status.st_mode) or not target.startswith(PTY_DEVICES):
        return None
    if target != own_pty and os.path.exists(target):  # a live pty: another program's
        return None
    return (status.st_dev, status.st_ino)


class PtyLink:
    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.master = -1
        self._slave = -1
        self._made: tuple[int, int] | None = None  # (st_dev, st_ino) of the link we made
        self.replaced_stale: str | None = None  # the dead pty a stale link pointed at
        self.appear()

    def _remove_if_stale(self, own_pty: str) -> bool:
        """Remove a stale pty link at :attr:`path` (see the module's docstring); True when
        one was removed. Checked twice so a link made in between is left alone."""
        stale = _stale_pty_link(self.path, own_pty)
        if stale is None:
            return False
        target = os.readlink(self.path)
        if _stale_pty_link(self.path, own_pty) != stale:
            return False
        with contextlib.suppress(FileNotFoundError):
            self.path.unlink()
        self.replaced_stale = target
        return True

    def appear(self) -> None:
        """Create a pty and link its device end at :attr:`path`."""
        master, slave = os.openpty()
        # Raw: no echo, no CR/LF translation, no signals from ^C or ^Y bytes in the data.
        tty.setraw(slave, termios.TCSANOW)
        os.set_blocking(master, False)
        self.master, self._slave = master, slave
        target = os.ttyname(slave)
        try:
            # symlink() is atomic and never replaces: a reader never sees a half-made
            # link, and whatever is at the path already is left alone. (Two emulators
            # clearing the same stale link race to symlink(); the loser is refused.)
            try:
                os.symlink(target, self.path)
            except FileExistsError:
                if not self._remove_if_stale(target):
                    raise
                os.symlink(target, self.path)
        except FileExistsError:
            os.close(master)
            os.close(slave)
            self.master = self._slave = -1
            raise LinkError(
                f"{self.path} already exists and this emulator did not make it; refusing to "
                "replace it (give --link a path that does not exist, or remove a stale link "
                "yourself)"
            ) from None
        except OSError as error:
            os.close(master)
            os.close(slave)
            self.master = self._slave = -1
            raise LinkError(f"{self.path}: cannot make the link: {error.strerror}") from None
        made = os.lstat(self.path)
        self._made = (made.st_dev, made.st_ino)

    def vanish(self) -> None:
        """Unplug: remove the link and close both ends (the reader sees the port die).
        Only the link this object made is removed; anything since put in its place stays."""
        if self._made is not None:
            with contextlib.suppress(FileNotFoundError):
                now = os.lstat(self.path)
                if stat.S_ISLNK(now.st_mode) and (now.st_dev, now.st_ino) == self._made:
                    self.path.unlink()
            self._made = None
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
