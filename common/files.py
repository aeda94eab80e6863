"""Reading the files a user names (a studio config, a take, a profile, a preset) with a
bound: only a regular file is read, never more than a limit, and every failure is one
:class:`FileReadError` naming the file and the form expected.

Why: a path on a command line can be anything. A FIFO blocks a plain ``open`` forever,
``/dev/zero`` never ends, a 100 000-deep JSON array overflows the parser's stack, and
bytes that are not UTF-8 raise ``UnicodeDecodeError``, which no caller expects. Each of
these reached a user as a hang or a traceback; here they are refused, in one place.
"""

from __future__ import annotations

import json
import os
import stat
from pathlib import Path

MAX_TEXT_FILE_BYTES = 1 << 20
"""The largest config, profile, table or preset read (1 MiB): the largest real one is a
few kilobytes; anything bigger is not one of them."""

_NOT_A_FILE = {
    stat.S_IFIFO: "a FIFO",
    stat.S_IFCHR: "a character device",
    stat.S_IFBLK: "a block device",
    stat.S_IFSOCK: "a socket",
}


class FileReadError(ValueError):
    """A file that cannot be read as what it should be; the message names the file."""


def read_regular_bytes(path: str | Path, what: str, max_bytes: int) -> bytes:
    """The bytes of ``path`` as it was when opened: a regular file of at most
    ``max_bytes``. ``what`` names the expected file in messages ("take file", "studio
    config"). A FIFO, a device or a socket is refused, never read; the file is opened
    without blocking, so a FIFO with no writer is refused at once."""
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK)
    except FileNotFoundError:
        raise FileReadError(f"{path}: no such {what}") from None
    except IsADirectoryError:
        raise FileReadError(f"{path}: is a directory; expected a {what}") from None
    except PermissionError:
        raise FileReadError(f"{path}: permission denied (cannot read the {what})") from None
    except OSError as error:
        raise FileReadError(f"{path}: cannot read the {what}: {error.strerror}") from None
    try:
        status = os.fstat(fd)
        if stat.S_ISDIR(status.st_mode):
            raise FileReadError(f"{path}: is a directory; expected a {what}")
        if not stat.S_ISREG(status.st_mode):
            kind = _NOT_A_FILE.get(stat.S_IFMT(status.st_mode), "not a regular file")
            raise FileReadError(f"{path}: is {kind}, not a {what}; expected a regular file")
        if status.st_size > max_bytes:
            raise FileReadError(
                f"{path}: {status.st_size} bytes; a {what} may hold at most {max_bytes} bytes"
            )
        parts, remaining = [], status.st_size
        while remaining > 0:  # one read, unless the file is over 1 GiB
            chunk = os.read(fd, min(remaining, 1 << 30))
            if not chunk:
                break
            parts.append(chunk)
            remaining -= len(chunk)
    except OSError as error:
        raise FileReadError(f"{path}: cannot read the {what}: {error.strerror}") from None
    finally:
        os.close(fd)
    return b"".join(parts)


def read_text_file(path: str | Path, what: str, max_bytes: int = MAX_TEXT_FILE_BYTES) -> str:
    """A regular UTF-8 text file of at most ``max_bytes``; bytes that are not UTF-8 are
    named by offset and value."""
    data = read_regular_bytes(path, what, max_bytes)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as error:
        raise FileReadError(
            f"{path}: byte {error.start} (0x{data[error.start]:02x}) is not UTF-8; "
            f"expected a UTF-8 {what}"
        ) from None


def read_json_file(path: str | Path, what: str, max_bytes: int = MAX_TEXT_FILE_BYTES):
    """The JSON value of a regular UTF-8 file of at most ``max_bytes``; a syntax error is
    named by line and column, a value nested too deep for the parser is refused."""
    text = read_text_file(path, what, max_bytes)
    try:
        return json.loads(text)
    except json.JSONDecodeError as error:
        raise FileReadError(
            f"{path}: not JSON (line {error.lineno}, column {error.colno}: {error.msg}); "
            f"expected a JSON {what}"
        ) from None
    except RecursionError:
        raise FileReadError(
            f"{path}: JSON nested too deep to read; expected a JSON {what}"
        ) from None
