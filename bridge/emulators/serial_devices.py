"""FASTRAK, Flock of Birds, 5DT glove, ADC board and serial FreeD on a pty.

Each emulator parses the commands a host sends, answers the ones that have answers, and
streams records built by the same encoders the tests check byte for byte. Poses come
from the motion in studio frame and are put into the transmitter frame with the same
:class:`~bridge.placement.Placement` a reader uses to take them out again.
"""

from __future__ import annotations

import contextlib

from ...common.body import BODY_POINTS
from ...common.rotation_floats import euler_deg_from_quat
from ..devices import adc, fastrak, flock, freed, glove5dt, liberty
from .base import SerialEmulator

INCH_M = 0.0254
MAX_PENDING = 256  # bytes of an unfinished host command kept (the longest real one is ~40)


class FastrakEmulator(SerialEmulator):
    """One FASTRAK unit: up to 4 stations (``points``: the body points of stations 1..)."""

    device = "fastrak"
    default_rate_hz = 120.0  # records per second, shared by the active stations

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        if not 1 <= len(self.points) <= fastrak.MAX_STATIONS:
            raise ValueError(f"a FASTRAK carries 1..4 stations; got {len(self.points)} points")
        self._pending = b""

    def power_on(self) -> None:
        super().power_on()
        self.binary = False
        self.units = "in"
        self.output_lists = {s: fastrak.OutputList() for s in range(1, 5)}
        self.active = [s for s in range(1, len(self.points) + 1)]

    def cycle_rate_hz(self) -> float:
        return self.rate_hz / max(1, len(self.active))

    def on_host_bytes(self, data: bytes) -> None:
        commands, pending = fastrak.parse_command_stream(self._pending + data)
        self._pending = pending[-MAX_PENDING:]  # an unterminated command cannot grow forever
        for letter, argument in commands:
            if letter == "F":
                self.binary = False
            elif letter == "f":
                self.binary = True
            elif letter == "U":
                self.units = "in"
            elif letter == "u":
                self.units = "cm"
            elif letter == "C":
                self.streaming = True
            elif letter == "c":
                self.streaming = False
            elif letter == "P":
                self.reply(self.cycle(self.poll_index()))
            elif letter in ("^Y", "W"):
                self.power_on()
            elif letter == "O":
                self._set_output_list(argument)
            elif letter == "l":
                self._set_station(argument)
            elif letter == "E":
                self.reply(fastrak.ERROR_RECORD)
            elif letter == "S":
                # Status record: "2", station, "S", then configuration flags (layout
                # *unconfirmed*; hosts here only check that it arrives).
                self.reply(f"21S{'b' if self.binary else 'a'}{self.units}\r\n".encode())

    def _set_output_list(self, argument: str) -> None:
        station_text, _, items = argument.partition(",")
        try:
            station = int(station_text)
            if not 1 <= station <= fastrak.MAX_STATIONS:
                raise ValueError(station)
            self.output_lists[station] = fastrak.OutputList.parse(items)
        except (ValueError, fastrak.FastrakError):
            self.reply(fastrak.ERROR_RECORD)

    def _set_station(self, argument: str) -> None:
        try:
            station_text, state = argument.split(",")
            station = int(station_text)
            if not 1 <= station <= fastrak.MAX_STATIONS or state.strip() not in ("0", "1"):
                raise ValueError(argument)
        except ValueError:
            self.reply(fastrak.ERROR_RECORD)
            return
        if station > len(self.points):
            return  # no sensor plugged into that socket
        if state.strip() == "1" and station not in self.active:
            self.active = sorted([*self.active, station])
        elif state.strip() == "0" and station in self.active:
            self.active.remove(station)

    def cycle(self, k: int) -> bytes:
        positions, orientations, _valid, _ = self.pose_source().at(k)
        scale = 1.0 / (INCH_M if self.units == "in" else 0.01)
        parts = []
        for station in self.active:
            point = self.points[station - 1]
            position, orientation = self.placement.to_device(
                tuple(positions[point]), tuple(orientations[point])
            )
            parts.append(
                fastrak.encode_record(
                    station,
                    self.output_lists[station],
                    binary=self.binary,
                    position=tuple(v * scale for v in position),
                    euler_deg=euler_deg_from_quat(orientation),
                    quaternion=orientation,
                )
            )
        return b"".join(parts)


# Bytes that follow 'P' for each parameter (parameter number -> value bytes). Others are
# taken as one word (*unconfirmed*).
FLOCK_PARAM_BYTES = {
    flock.PARAM_POSITION_SCALING: 2,
    flock.PARAM_GROUP_MODE: 1,
    flock.PARAM_AUTO_CONFIG: 1,
}


class FlockEmulator(SerialEmulator):
    """A flock of ``len(points)`` birds on one host port (bird 1 is the master)."""

    device = "flock"
    default_rate_hz = 100.0  # cycles per second (*unconfirmed* default)

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        if not 1 <= len(self.points) <= flock.MAX_BIRDS:
            raise ValueError(f"a flock has 1..14 birds; got {len(self.points)} points")
        self._pending = bytearray()

    def power_on(self) -> None:
        super().power_on()
        self.modes = {a: flock.DATA_MODES["position_angles"] for a in self.addresses}
        self.scales = {a: 36 for a in self.addresses}
        self.group = False
        self.configured = 1  # birds running after auto-configuration

    @property
    def addresses(self) -> list[int]:
        return list(range(1, len(self.points) + 1))

    def on_host_bytes(self, data: bytes) -> None:
        buffer = self._pending
        buffer += data
        index = 0
        while index < len(buffer):
            target = None
            start = index
            if buffer[index] & 0xF0 == flock.ADDRESS_PREFIX and buffer[index] != 0xF0:
                target = buffer[index] - flock.ADDRESS_PREFIX
                index += 1
                if index >= len(buffer):
                    index = start
                    break
            command = bytes((buffer[index],))
            needed = self._argument_bytes(command, buffer, index)
            if needed is None or index + 1 + needed > len(buffer):
                index = start
                break
            argument = bytes(buffer[index + 1 : index + 1 + needed])
            self._command(target, command, argument)
            index += 1 + needed
        del buffer[:index]
        del buffer[:-MAX_PENDING]

    def _argument_bytes(self, command: bytes, buffer: bytearray, index: int) -> int | None:
        if command == flock.CMD_HEMISPHERE:
            return 2
        if command == flock.CMD_EXAMINE_VALUE:
            return 1
        if command == flock.CMD_CHANGE_VALUE:
            if index + 1 >= len(buffer):
                return None
            return 1 + FLOCK_PARAM_BYTES.get(buffer[index + 1], 2)
        return 0

    def _command(self, target: int | None, command: bytes, argument: bytes) -> None:
        bird = target or 1
        if command in flock.MODES_BY_COMMAND:
            if bird in self.modes:
                self.modes[bird] = flock.MODES_BY_COMMAND[command]
        elif command == flock.CMD_STREAM:
            self.streaming = True
        elif command == flock.CMD_POINT:
            self.streaming = False
            self.reply(self.cycle(self.poll_index()))
        elif command == flock.CMD_CHANGE_VALUE:
            parameter, value = argument[0], argument[1:]
            if parameter == flock.PARAM_POSITION_SCALING and bird in self.scales:
                self.scales[bird] = 72 if value[0] == 1 else 36
            elif parameter == flock.PARAM_GROUP_MODE:
                self.group = value[0] == 1
            elif parameter == flock.PARAM_AUTO_CONFIG and 1 <= value[0] <= len(self.points):
                self.configured = value[0]
        elif command == flock.CMD_EXAMINE_VALUE:
            parameter = argument[0]
            if parameter == flock.PARAM_POSITION_SCALING:
                self.reply(bytes((1 if self.scales.get(bird) == 72 else 0, 0)))
            elif parameter == flock.PARAM_GROUP_MODE:
                self.reply(bytes((1 if self.group else 0,)))
            else:
                self.reply(b"\0\0")
        # Hemisphere and anything else: accepted silently, as the birds do.

    def cycle(self, k: int) -> bytes:
        positions, orientations, _valid, _ = self.pose_source().at(k)
        birds = self.addresses[: self.configured] if self.group else [1]
        parts = []
        for address in birds:
            point = self.points[address - 1]
            position, orientation = self.placement.to_device(
                tuple(positions[point]), tuple(orientations[point])
            )
            parts.append(
                flock.encode_record(
                    self.modes[address],
                    position_in=tuple(v / INCH_M for v in position),
                    euler_deg=euler_deg_from_quat(orientation),
                    quaternion=orientation,
                    scale_in=self.scales[address],
                    address=address if self.group else None,
                )
            )
        return b"".join(parts)


# The seed's nine channels: thumb/index/middle/ring+pinky per hand, then the mouth. A
# five-finger glove reads the ring+pinky channel twice.
GLOVE_CHANNELS = {"hand.L": (0, 1, 2, 3, 3), "hand.R": (4, 5, 6, 7, 7)}


class Glove5dtEmulator(SerialEmulator):
    """A 5DT Data Glove 5 on one hand (``points``: the hand, as an index of BODY_POINTS)."""

    device = "glove5dt"
    default_rate_hz = 60.0  # *unconfirmed*

    @classmethod
    def cli_options(cls, points: list[int], bones: bool) -> dict:
        # The glove is worn on the first point given (a hand).
        return {"hand": BODY_POINTS[points[0]] if points else "hand.R"}

    def __init__(self, *args, hand: str = "hand.R", frame_length: int = 9, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        if hand not in GLOVE_CHANNELS:
            raise ValueError(f"a glove is worn on hand.L or hand.R; got {hand!r}")
        self.channels = GLOVE_CHANNELS[hand]
        self.frame_length = frame_length

    def on_host_bytes(self, data: bytes) -> None:
        for byte in data:
            letter = chr(byte)
            if letter == "A":
                self.reply(bytes((glove5dt.INIT_REPLY,)))
            elif letter == "G":
                self.reply(glove5dt.info_block())
            elif letter == "C":
                self.streaming = False
                self.reply(self.cycle(self.poll_index()))
            elif letter == "D":
                self.streaming = True

    def cycle(self, k: int) -> bytes:
        _, _, _, strain = self.pose_source().at(k)
        bends = tuple(float(strain[c]) for c in self.channels)
        return glove5dt.encode_frame(bends, frame_length=self.frame_length)


class AdcEmulator(SerialEmulator):
    """An ADC board printing ``channels`` comma-separated values per line, from power-up."""

    device = "adc"
    default_rate_hz = 100.0

    def __init__(self, *args, channels: int = 9, full_scale: float = 1023.0, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.channels = channels
        self.full_scale = full_scale

    def power_on(self) -> None:
        self.streaming = True

    def on_host_bytes(self, data: bytes) -> None:
        pass  # the board only talks

    def cycle(self, k: int) -> bytes:
        _, _, _, strain = self.pose_source().at(k)
        values = [float(v) for v in strain[: self.channels]]
        values += [0.0] * (self.channels - len(values))
        return adc.encode_line(tuple(values), self.full_scale)


class FreedSerialEmulator(SerialEmulator):
    """A camera head streaming D1 on RS-422 (answers D0 polls with one message too)."""

    device = "freed"
    default_rate_hz = 30.0
    camera = True

    def power_on(self) -> None:
        self.streaming = True
        self._pending = b""

    def on_host_bytes(self, data: bytes) -> None:
        buffer = self._pending + data
        while len(buffer) >= freed.D0_LENGTH:
            start = buffer.find(bytes((freed.D0,)))
            if start < 0:
                buffer = b""
                break
            poll = buffer[start : start + freed.D0_LENGTH]
            if len(poll) < freed.D0_LENGTH:
                buffer = buffer[start:]
                break
            if poll[3] == freed.checksum(poll):
                self.reply(self.cycle(self.poll_index()))
            buffer = buffer[start + freed.D0_LENGTH :]
        self._pending = buffer[-MAX_PENDING:]

    def cycle(self, k: int) -> bytes:
        t = k / self.cycle_rate_hz()
        return freed.encode_d1(self.motion.sample([t]).record(0, self.motion.camera_id))


class LibertyEmulator(SerialEmulator):
    """A Polhemus Liberty: up to 16 sensors, binary records after ``F1``, ``C`` streams,
    ``P`` sends one record per sensor (and stops streaming)."""

    device = "liberty"
    default_rate_hz = 240.0  # per sensor: every cycle carries every sensor

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        if not 1 <= len(self.points) <= liberty.MAX_STATIONS:
            raise ValueError(f"a Liberty carries 1..16 sensors; got {len(self.points)} points")
        self._pending = b""

    def power_on(self) -> None:
        super().power_on()
        self.binary = False
        self.items = liberty.DEFAULT_ITEMS
        self.started_ms = 0

    def on_host_bytes(self, data: bytes) -> None:
        buffer = self._pending + data
        *lines, pending = buffer.split(b"\r")
        self._pending = pending[-MAX_PENDING:]
        for line in lines:
            text = line.decode("ascii", "replace").strip()
            if text == "F1":
                self.binary = True
            elif text == "F0":
                self.binary = False
            elif text == "C":
                self.streaming = True
            elif text == "P":
                if self.streaming:
                    self.streaming = False
                else:
                    self.reply(self.cycle(self.poll_index(), command=b"P"))
            elif text.startswith("O*,"):
                # A malformed list is ignored, as the unit ignores a malformed command.
                with contextlib.suppress(ValueError, liberty.LibertyError):
                    self.items = liberty.check_items(tuple(int(i) for i in text[3:].split(",")))

    def cycle(self, k: int, command: bytes = b"C") -> bytes:
        if not self.binary:
            return b""  # ASCII output is not emulated: hosts here always ask for F1
        positions, orientations, _valid, _ = self.pose_source().at(k)
        parts = []
        for station, point in enumerate(self.points, start=1):
            position, orientation = self.placement.to_device(
                tuple(positions[point]), tuple(orientations[point])
            )
            parts.append(
                liberty.encode_record(
                    station,
                    self.items,
                    position_in=tuple(v / INCH_M for v in position),
                    quaternion=orientation,
                    timestamp_ms=int(k * 1000 / self.rate_hz),
                    command=command,
                )
            )
        return b"".join(parts)
