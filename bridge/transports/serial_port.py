# URL form: <device>://PATH?baud=N  -- PATH is a serial device (/dev/ttyUSB0, COM3) or an
# emulator's link; the device scheme (fastrak, flock, ...) picks the protocol on top.
"""Serial ports through pyserial, opened as a device's protocol needs them."""

from __future__ import annotations

import os
import select
import time

import serial

from . import TransportError

PARITIES = {"none": serial.PARITY_NONE, "odd": serial.PARITY_ODD, "even": serial.PARITY_EVEN}


def open_serial(
    url_text: str,
    path: str,
    form: str,
    *,
    baud: int,
    parity: str = "none",
    bytesize: int = 8,
    stopbits: int = 1,
    timeout_s: float = 0.05,
) -> serial.Serial:
    """An open port; raises :class:`TransportError` quoting ``form`` when it cannot."""
    if not path:
        raise TransportError(f"{url_text}: no device path (expected {form})")
    try:
        return serial.Serial(
            port=path,
            baudrate=baud,
            bytesize=bytesize,
            parity=PARITIES[parity],
            stopbits=stopbits,
            timeout=timeout_s,
            write_timeout=1.0,
            exclusive=True,  # two bridges on one tracker would each get half the bytes
        )
    except (serial.SerialException, OSError, ValueError) as error:
        raise TransportError(f"{url_text}: cannot open {path}: {error} (expected {form})") from None


def pulse_rts(port: serial.Serial, high_s: float, settle_s: float) -> bool:
    """The Flock's hardware reset: RTS high for ``high_s``, then low, then wait.

    Returns False when the port has no modem lines (a pty or some USB adapters): the
    reset is then skipped and the device is set up by commands alone.
    """
    try:
        port.rts = True
    except (serial.SerialException, OSError):
        return False
    time.sleep(high_s)
    try:
        port.rts = False
    except (serial.SerialException, OSError):
        return False
    time.sleep(settle_s)
    return True


def read_available(port: serial.Serial) -> bytes:
    """What has arrived, waiting up to the port's timeout for the first byte."""
    fd = getattr(port, "fd", None)
    if fd is None:  # not a POSIX port: pyserial's own read
        try:
            data = port.read(max(1, port.in_waiting))
            if data and port.in_waiting:  # the rest of a record that was arriving
                data += port.read(port.in_waiting)
            return data
        except (serial.SerialException, OSError) as error:
            raise TransportError(f"{port.port}: read failed: {error}") from None
    # POSIX: one select and one read per wake-up take everything that has arrived, where
    # pyserial's read(n) loops per call; that halves the bridge's CPU at 120 Hz.
    try:
        ready, _, _ = select.select([fd], [], [], port.timeout)
        if not ready:
            return b""
        data = os.read(fd, 65536)
    except OSError as error:
        raise TransportError(f"{port.port}: read failed: {error}") from None
    if not data:
        # Readable but empty: the device end went away (USB unplugged, emulator gone).
        raise TransportError(f"{port.port}: device disconnected (readable but no data)")
    return data


def write_all(port: serial.Serial, data: bytes) -> None:
    try:
        port.write(data)
        port.flush()
    except (serial.SerialException, OSError) as error:
        raise TransportError(f"{port.port}: write failed: {error}") from None
