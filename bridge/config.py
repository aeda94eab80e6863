"""Studio configuration (TOML): devices by URL, which sensor is which body point, where
each transmitter sits, whose body each device carries, where frames go. Checked completely
before anything starts; every error names the file, the key and the form expected.
Example: ``bridge/studios/*.toml``.

::

    [output]
    address = "127.0.0.1"      # a multicast group (239.x.y.z) reaches several machines
    port = 47474
    rate_hz = 120              # frames/s when the clock device is silent
    stale_after_s = 0.25       # a point not refreshed for this long is "stale"
    clock = "tracker-a"        # the device whose cycles make frames (default: first tracker)
    ttl = 1                    # multicast hops

    [[performer]]              # optional: without any, one performer, id 0, "performer"
    name = "anna"              # ids follow the order: 0, 1, ... (at most 255 performers)

    [[device]]
    name = "tracker-a"
    performer = "anna"         # whose body (default: the first performer); never a camera
    url = "fastrak:///dev/ttyUSB0?baud=115200&format=binary&stations=1,2,3,4"
    points = { 1 = "waist", 2 = "neck", 3 = "head", 4 = "hand.L" }
    transmitter = { position = [0.0, 0.0, 1.0], orientation = [0.0, 1.0, 0.0, 0.0], units = "m" }

    [[device]]
    name = "strain"
    url = "adc:///dev/ttyACM0?channels=9"
    strain = [0, 1, 2, 3, 4, 5, 6, 7, 8]   # device channel -> strain slot (-1: unused)

    [timecode]                 # the studio clock (bridge/studio_clock.py)
    rate = "29.97df"           # one of RATE_FORMS (default: output.rate_hz if one of them, else 30)
    source = "free-run"        # "time-of-day" (default: local time of day) or "free-run"
    start = "01:00:00;00"      # free-run only (and required there); ";" before FF at drop-frame
"""

from __future__ import annotations

import ipaddress
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from ..common import urls, wire
from ..common.body import BODY_POINTS, STRAIN_CHANNEL_COUNT
from ..common.files import FileReadError, read_text_file
from ..common.rotation_floats import quat_from_euler_deg
from ..common.timecode import RATE_FORMS, TIMECODE_FORM, Rate, Timecode, TimecodeError
from . import readers, registry, studio_clock
from .placement import MAX_TRANSMITTER_DISTANCE_M, Placement
from .updates import BodyUpdate, CameraUpdate, PointUpdate

UNITS_M = {"m": 1.0, "cm": 0.01, "mm": 0.001, "in": 0.0254}
STRAIN_SLOTS = STRAIN_CHANNEL_COUNT
DEFAULT_PERFORMER = "performer"  # the one performer of a studio without [[performer]] tables
MAX_PERFORMERS = wire.PERFORMER_MAX + 1  # ids 0..254 (255 is reserved on the wire)
PERFORMER_KEYS = ("name",)


class ConfigError(ValueError):
    """A studio config that cannot be used: ``file: key: problem (expected form)``."""


@dataclass(frozen=True)
class PerformerConfig:
    """One performer of the studio: ``id`` 0..254 (the wire's performer byte, in the
    order of the ``[[performer]]`` tables) and its ``name``."""

    id: int
    name: str


@dataclass
class DeviceConfig:
    name: str
    url: str
    reader: readers.Reader
    # The id of the performer whose body (points, strain) it carries; None for a device
    # of the studio itself (a camera: every performer's frames carry it).
    performer: int | None = 0
    points: dict[str, int] = field(default_factory=dict)  # station/serial -> point index
    placement: Placement = field(default_factory=Placement)
    strain: list[int] = field(default_factory=list)  # device channel -> strain slot
    emulate: dict | None = None  # how `run --emulate` emulates this device (see EMULATE_KEYS)


@dataclass
class StudioConfig:
    source: str
    address: str = "127.0.0.1"
    port: int = wire.DEFAULT_PORT
    rate_hz: float = 120.0
    stale_after_s: float = 0.25
    ttl: int = 1
    clock: str | None = None
    devices: list[DeviceConfig] = field(default_factory=list)
    # In id order; a studio without [[performer]] tables has one, id 0, "performer".
    performers: list[PerformerConfig] = field(
        default_factory=lambda: [PerformerConfig(0, DEFAULT_PERFORMER)]
    )
    raw: dict = field(default_factory=dict)  # as read, for take headers
    lens: dict | None = None  # lens calibration for take headers (the add-on reads it)
    timecode: studio_clock.TimecodeConfig = field(default_factory=studio_clock.TimecodeConfig)

    @property
    def multicast(self) -> bool:
        return ipaddress.ip_address(self.address).is_multicast


def load(path: str | Path) -> StudioConfig:
    path = Path(path)
    try:  # a regular UTF-8 file of at most 1 MiB (a FIFO or /dev/zero is refused)
        text = read_text_file(path, "TOML studio config")
    except FileReadError as error:
        raise ConfigError(str(error)) from None
    return loads(text, str(path))


def loads(text: str, source: str = "<config>") -> StudioConfig:
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise ConfigError(f"{source}: not valid TOML: {error}") from None
    return from_dict(data, source)


def _fail(source: str, key: str, problem: str, expected: str) -> ConfigError:
    return ConfigError(f"{source}: {key}: {problem} (expected {expected})")


def _number(source, table, key, prefix, default, expected, low=None, high=None) -> float:
    value = table.get(key, default)
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise _fail(source, prefix + key, f"{value!r} is not a number", expected)
    if (low is not None and value < low) or (high is not None and value > high):
        raise _fail(source, prefix + key, f"{value} is out of range", expected)
    return float(value)


def from_dict(data: dict, source: str = "<config>") -> StudioConfig:
    known_top = {"output", "performer", "device", "lens", "timecode"}
    for key in data:
        if key not in known_top:
            raise _fail(
                source,
                key,
                "unknown table",
                "[output], [[performer]], [[device]], [lens] and [timecode] tables",
            )
    output = data.get("output", {})
    if not isinstance(output, dict):
        raise _fail(source, "output", "is not a table", "[output] with address, port...")
    for key in output:
        if key not in {"address", "port", "rate_hz", "stale_after_s", "clock", "ttl"}:
            raise _fail(
                source,
                f"output.{key}",
                "unknown key",
                "address, port, rate_hz, stale_after_s, clock, ttl",
            )
    config = StudioConfig(source=source, raw=data)
    address = output.get("address", "127.0.0.1")
    try:
        ipaddress.ip_address(address)
    except (ValueError, TypeError):
        raise _fail(
            source,
            "output.address",
            f"{address!r} is not an IP address",
            'an address such as "127.0.0.1" or a multicast group "239.255.76.67"',
        ) from None
    config.address = address
    # The status datagram goes to port + 1, so the frame port stops one short of 65535.
    config.port = int(
        _number(
            source,
            output,
            "port",
            "output.",
            wire.DEFAULT_PORT,
            "a UDP port 1..65534 (status goes to port + 1)",
            1,
            65534,
        )
    )
    config.rate_hz = _number(
        source, output, "rate_hz", "output.", 120.0, "frames/s 1..1000", 1, 1000
    )
    config.stale_after_s = _number(
        source, output, "stale_after_s", "output.", 0.25, "seconds 0.001..10", 0.001, 10
    )
    config.ttl = int(_number(source, output, "ttl", "output.", 1, "multicast hops 0..255", 0, 255))
    config.performers = _performers(source, data.get("performer"))
    devices = data.get("device", [])
    if not isinstance(devices, list) or not devices:
        raise _fail(source, "device", "no devices", "one or more [[device]] tables with a url")
    names = set()
    for index, table in enumerate(devices):
        device = _device(source, index, table)
        device.performer = _device_performer(source, index, table, device, config.performers)
        if device.name in names:
            raise _fail(
                source,
                f"device[{index}].name",
                f"{device.name!r} is used twice",
                "a unique name per device",
            )
        names.add(device.name)
        config.devices.append(device)
    clock = output.get("clock")
    if clock is not None and clock not in names:
        raise _fail(
            source,
            "output.clock",
            f"{clock!r} is not a device name",
            f"one of {', '.join(sorted(names))}",
        )
    config.clock = clock
    config.lens = _lens(source, data.get("lens"))
    config.timecode = timecode_config(source, data.get("timecode"), config.rate_hz)
    _check_points_unique(config)
    _check_cast(config, data.get("performer") is not None)
    _check_udp_ports(config, source)
    return config


def _performers(source: str, tables) -> list[PerformerConfig]:
    """The ``[[performer]]`` tables (None: absent, one performer ``"performer"``), ids in
    order from 0."""
    expected = '[[performer]] tables, each with name = "anna"'
    if tables is None or tables == []:
        return [PerformerConfig(0, DEFAULT_PERFORMER)]
    if not isinstance(tables, list):
        raise _fail(source, "performer", "is not a list of tables", expected)
    if len(tables) > MAX_PERFORMERS:
        raise _fail(
            source,
            "performer",
            f"{len(tables)} performers",
            f"at most {MAX_PERFORMERS} (ids 0..{MAX_PERFORMERS - 1}: 255 is reserved on the wire)",
        )
    performers: list[PerformerConfig] = []
    taken: set[str] = set()
    for index, table in enumerate(tables):
        key = f"performer[{index}]"
        if not isinstance(table, dict):
            raise _fail(source, key, "is not a table", expected)
        for name in table:
            if name not in PERFORMER_KEYS:
                raise _fail(source, f"{key}.{name}", "unknown key", ", ".join(PERFORMER_KEYS))
        name = table.get("name", f"{DEFAULT_PERFORMER}{index}")
        if not isinstance(name, str) or not name or not name.isprintable():
            raise _fail(
                source, f"{key}.name", f"{name!r} is not a name", 'name = "anna" (printable text)'
            )
        if name in taken:
            raise _fail(
                source, f"{key}.name", f"{name!r} is used twice", "a unique name per performer"
            )
        taken.add(name)
        performers.append(PerformerConfig(index, name))
    return performers


def _device_performer(source, index, table, device, performers) -> int | None:
    """The id of the performer ``device`` (``[[device]]`` ``index``) carries, from its
    ``performer`` key (default: the first performer); None for a camera, which belongs to
    the studio (every performer's frames carry it) and may not name a performer."""
    key = f"device[{index}].performer"
    name = table.get("performer")
    if CameraUpdate in device.reader.yields:
        if name is not None:
            raise _fail(
                source,
                key,
                f"the camera belongs to the studio, not to the performer {name!r}",
                "no performer key on a camera device",
            )
        return None
    if name is None:
        return performers[0].id
    names = [p.name for p in performers]
    if not isinstance(name, str) or name not in names:
        raise _fail(
            source,
            key,
            f"{name!r} is not a performer",
            f"one of {', '.join(repr(n) for n in names)} (the [[performer]] tables' names)",
        )
    return names.index(name)


def _check_cast(config: StudioConfig, declared: bool) -> None:
    """Every declared performer has a body source, and several performers stay in step
    (no ``speed=max`` performance, which runs on its own clock)."""
    several = len(config.performers) > 1
    for performer in config.performers:
        devices = [d for d in config.devices if d.performer == performer.id]
        body = [
            d for d in devices if PointUpdate in d.reader.yields or BodyUpdate in d.reader.yields
        ]
        if declared and not body:
            raise _fail(
                config.source,
                f"performer[{performer.id}]",
                f"{performer.name!r} has no body source",
                f'a [[device]] with performer = "{performer.name}" carrying body points '
                "(a tracker, vmc+udp, sim:// or bvh://)",
            )
        for device in devices if several else ():
            if not device.reader.realtime:
                index = config.devices.index(device)
                raise _fail(
                    config.source,
                    f"device[{index}].url",
                    f"{device.url}: speed=max runs the performance on its own clock, out of "
                    f"step with the other {len(config.performers) - 1} performer(s)",
                    "speed=1 in a studio of several performers",
                )


def _check_udp_ports(config: StudioConfig, source: str) -> None:
    """Two receivers on one UDP port would split its datagrams (one gets nothing), and a
    receiver on the bridge's own frame or status port would read the bridge's output."""
    taken: dict[int, str] = {
        config.port: "output.port (frames)",
        config.port + 1: "output.port + 1 (status)",
    }
    for index, device in enumerate(config.devices):
        if not isinstance(device.reader, readers.UdpReader):
            continue
        port = device.reader.port_number
        if port in taken:
            raise _fail(
                source,
                f"device[{index}].url",
                f"UDP port {port} is already taken by {taken[port]}",
                "a UDP port of its own for every device that listens",
            )
        taken[port] = f"device {device.name!r}"


TIMECODE_KEYS = ("rate", "source", "start")


def timecode_config(source: str, table, rate_hz: float) -> studio_clock.TimecodeConfig:
    """The ``[timecode]`` table (None: absent). Absent keys: the rate of ``rate_hz`` when
    it is one of the ten rates, else 30 (``studio_clock.rate_for_hz``); source
    ``time-of-day``. A bare ``29.97``/``59.94`` takes drop-frame from the start's ``;``."""
    if table is None:
        return studio_clock.TimecodeConfig(studio_clock.rate_for_hz(rate_hz))
    expected = '[timecode] with rate = "25", source = "free-run", start = "10:00:00:00"'
    if not isinstance(table, dict):
        raise _fail(source, "timecode", "is not a table", expected)
    for key in table:
        if key not in TIMECODE_KEYS:
            raise _fail(source, f"timecode.{key}", "unknown key", ", ".join(TIMECODE_KEYS))
    spelling = table.get("rate")
    if isinstance(spelling, int | float) and not isinstance(spelling, bool):
        spelling = str(int(spelling)) if float(spelling).is_integer() else repr(float(spelling))
    elif spelling is None:
        spelling = studio_clock.rate_for_hz(rate_hz)
    try:
        rate = Rate.parse(spelling)
    except TimecodeError:
        raise _fail(
            source, "timecode.rate", f"{table.get('rate')!r} is not a timecode rate", RATE_FORMS
        ) from None
    clock_source = table.get("source", studio_clock.TIME_OF_DAY)
    if clock_source not in studio_clock.SOURCES:
        raise _fail(
            source, "timecode.source", f"{clock_source!r} is unknown", '"time-of-day" or "free-run"'
        )
    start = table.get("start")
    if clock_source == studio_clock.TIME_OF_DAY:
        if start is not None:
            raise _fail(
                source,
                "timecode.start",
                f'{start!r} given with source = "time-of-day" (the time of day is the start)',
                'source = "free-run" with start, or no start',
            )
        return studio_clock.TimecodeConfig(rate, clock_source)
    if start is None:
        raise _fail(
            source,
            "timecode.start",
            'missing: source = "free-run" counts from a start',
            f'start = "{Timecode(0, rate)}" ({TIMECODE_FORM})',
        )
    if not isinstance(start, str):
        raise _fail(source, "timecode.start", f"{start!r} is not text", TIMECODE_FORM)
    try:
        first = Timecode.parse(start, spelling)
    except TimecodeError as error:
        raise ConfigError(f"{source}: timecode.start: {error}") from None
    return studio_clock.TimecodeConfig(first.rate, clock_source, first)


LENS_KEYS = ("zoom_range", "focus_range", "focal_length", "focus_distance", "sensor_width_mm")


def _lens(source: str, table) -> dict | None:
    """The [lens] table, copied into take headers for the add-on (which checks it fully:
    the bridge never imports the add-on)."""
    if table is None:
        return None
    expected = "[lens] with " + ", ".join(LENS_KEYS)
    if not isinstance(table, dict):
        raise _fail(source, "lens", "is not a table", expected)
    for key in table:
        if key not in LENS_KEYS:
            raise _fail(source, f"lens.{key}", "unknown key", expected)
    missing = [key for key in LENS_KEYS if key not in table]
    if missing:
        raise _fail(source, f"lens.{missing[0]}", "missing", expected)
    return table


def _check_points_unique(config: StudioConfig) -> None:
    """Each body point of a performer on one device (two performers each have a head)."""
    owner: dict[tuple[int | None, int], str] = {}
    several = len(config.performers) > 1
    for device in config.devices:
        # Several names may share a point; a performer carries every point.
        carried = device.reader.carried_points(device.points.values())
        for point in carried:
            if (device.performer, point) in owner:
                whose = (
                    f" (performer {config.performers[device.performer].name!r})"
                    if several and device.performer is not None
                    else ""
                )
                raise _fail(
                    config.source,
                    f"device {device.name!r} points",
                    f"{BODY_POINTS[point]} is also carried by "
                    f"{owner[(device.performer, point)]!r}{whose}",
                    "each body point of a performer on one device",
                )
            owner[(device.performer, point)] = device.name


def _device(source: str, index: int, table) -> DeviceConfig:
    prefix = f"device[{index}]."
    if not isinstance(table, dict):
        raise _fail(source, f"device[{index}]", "is not a table", "[[device]] with url = ...")
    for key in table:
        if key not in {"name", "url", "performer", "points", "transmitter", "strain", "emulate"}:
            raise _fail(
                source,
                prefix + key,
                "unknown key",
                "name, url, performer, points, transmitter, strain, emulate",
            )
    url = table.get("url")
    if not isinstance(url, str):
        raise _fail(
            source,
            prefix + "url",
            "missing or not a string",
            'url = "fastrak:///dev/ttyUSB0?baud=115200" or another reader URL',
        )
    try:
        reader = registry.make_reader(url)
    except urls.UrlError as error:
        raise ConfigError(f"{source}: {prefix}url: {error}") from None
    name = table.get("name", f"{reader.scheme}{index}")
    if not isinstance(name, str) or not name:
        raise _fail(source, prefix + "name", f"{name!r} is not a name", 'name = "tracker-a"')
    device = DeviceConfig(name=name, url=url, reader=reader)
    points = table.get("points", {})
    if not isinstance(points, dict):
        raise _fail(
            source,
            prefix + "points",
            "is not a table",
            '{ 1 = "waist", 2 = "neck" } (station or tracker serial = body point)',
        )
    if not points:
        points = dict(reader.default_point_map)
    if reader.stations and not points:  # a tracker: its stations must be mapped
        raise _fail(
            source,
            prefix + "points",
            "missing",
            '{ 1 = "waist", ... } mapping each station to a body point',
        )
    for key, point_name in points.items():
        if point_name not in BODY_POINTS:
            raise _fail(
                source,
                f"{prefix}points.{key}",
                f"{point_name!r} is not a body point",
                f"one of {', '.join(BODY_POINTS)}",
            )
        if reader.stations:
            try:
                station = int(key)
            except ValueError:
                raise _fail(
                    source,
                    f"{prefix}points.{key}",
                    "is not a station number",
                    "station numbers as keys",
                ) from None
            if station not in reader.stations:
                raise _fail(
                    source,
                    f"{prefix}points.{key}",
                    f"station {station} is not read by the url",
                    f"one of {','.join(map(str, reader.stations))}",
                )
        device.points[key] = BODY_POINTS.index(point_name)
    if "transmitter" in table:
        device.placement = _placement(source, prefix + "transmitter.", table["transmitter"])
    strain = table.get("strain")
    if strain is None:
        strain = list(getattr(reader, "default_strain_slots", ()))
    if not isinstance(strain, list) or not all(
        isinstance(s, int) and not isinstance(s, bool) and -1 <= s < STRAIN_SLOTS for s in strain
    ):
        raise _fail(
            source,
            prefix + "strain",
            f"{strain!r} is not a list of slots",
            f"[0, 1, ...]: device channel -> strain slot 0..{STRAIN_SLOTS - 1}, -1 unused",
        )
    device.strain = strain
    if "emulate" in table:
        device.emulate = _emulate(source, prefix + "emulate.", table["emulate"], reader)
    return device


EMULATE_KEYS = {
    "motion": str,
    "points": str,
    "rate": float,
    "noise": float,
    "drop": float,
    "truncate": float,
    "flip": float,
    "vanish": float,
    "vanish_at": float,
    "vanish_every": float,
    "seed": int,
}


def _emulate(source: str, prefix: str, table, reader) -> dict:
    expected = '{ motion = "sim://radio?speed=1", points = "waist,neck", noise = 0.0, ... }'
    if not isinstance(table, dict):
        raise _fail(source, prefix.rstrip("."), "is not a table", expected)
    if reader.spec.emulator is None:
        emulated = sorted(spec.scheme for spec in registry.DEVICES if spec.emulator)
        raise _fail(
            source,
            prefix.rstrip("."),
            f"{reader.scheme}:// has no emulator",
            f"a device of {', '.join(emulated)}",
        )
    for key, value in table.items():
        expected_type = EMULATE_KEYS.get(key)
        if expected_type is None:
            raise _fail(source, prefix + key, "unknown key", ", ".join(EMULATE_KEYS))
        ok = (
            isinstance(value, str)
            if expected_type is str
            else (isinstance(value, int | float) and not isinstance(value, bool))
        )
        if not ok:
            raise _fail(
                source, prefix + key, f"{value!r} has the wrong type", f"a {expected_type.__name__}"
            )
    if "motion" not in table:
        raise _fail(source, prefix + "motion", "missing", 'motion = "sim://clap?speed=1"')
    emulate = dict(table)
    emulate["device"] = reader.spec.emulate_as
    if reader.spec.over_udp:
        emulate["to"] = reader.url.target
    else:
        emulate["link"] = reader.url.target
    return emulate


def _placement(source: str, prefix: str, table) -> Placement:
    expected = '{ position = [x, y, z], orientation = [w, x, y, z] or euler_deg = [az, el, roll], units = "m" }'  # noqa: E501
    if not isinstance(table, dict):
        raise _fail(source, prefix.rstrip("."), "is not a table", expected)
    for key in table:
        if key not in {"position", "orientation", "euler_deg", "units"}:
            raise _fail(source, prefix + key, "unknown key", expected)
    units = table.get("units", "m")
    if units not in UNITS_M:
        raise _fail(source, prefix + "units", f"{units!r} is unknown", "m, cm, mm or in")
    position = table.get("position", [0.0, 0.0, 1.0])
    if not _numbers(position, 3):
        raise _fail(source, prefix + "position", f"{position!r} is not 3 numbers", expected)
    scale = UNITS_M[units]
    position = tuple(float(v) * scale for v in position)
    if not (_numbers(list(position), 3) and math.hypot(*position) <= MAX_TRANSMITTER_DISTANCE_M):
        raise _fail(
            source,
            prefix + "position",
            f"{table['position']!r} {units} is too far",
            f"within {MAX_TRANSMITTER_DISTANCE_M:g} m of the studio origin",
        )
    if "orientation" in table and "euler_deg" in table:
        raise _fail(source, prefix + "orientation", "given with euler_deg", "one of the two")
    if "euler_deg" in table:
        euler = table["euler_deg"]
        if not _numbers(euler, 3):
            raise _fail(source, prefix + "euler_deg", f"{euler!r} is not 3 numbers", expected)
        orientation = quat_from_euler_deg(*euler)
    else:
        orientation = table.get("orientation", [0.0, 1.0, 0.0, 0.0])
        if not _numbers(orientation, 4) or sum(v * v for v in orientation) < 1e-6:
            raise _fail(
                source, prefix + "orientation", f"{orientation!r} is not a quaternion", expected
            )
    return Placement(position, tuple(float(v) for v in orientation))


def _numbers(value, count: int) -> bool:
    return (
        isinstance(value, list)
        and len(value) == count
        and all(
            isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)
            for v in value
        )
    )


def single_source(url: str) -> StudioConfig:
    """A studio of one device, for ``lucy-bridge record --source URL``."""
    return from_dict(
        {"device": [_source_device(url, urls.parse(url, registry.FORMS).scheme)]}, f"--source {url}"
    )


def sources(url_list: list[str]) -> StudioConfig:
    """A studio of the ``--source`` URLs, for ``lucy-bridge run`` and ``record``. One URL
    is :func:`single_source`. Several make one performer per URL that carries a body, ids
    in the order given, named ``performer0``, ``performer1``, ... (devices ``sim0``,
    ``sim1``, ...: scheme and position), and a camera URL (``sim://camera``, ``freed``)
    the studio's camera, whose frames every performer's frames carry."""
    if len(url_list) == 1:
        return single_source(url_list[0])
    devices: list[dict] = []
    performers: list[dict] = []
    for index, url in enumerate(url_list):
        device = _source_device(url, f"{urls.parse(url, registry.FORMS).scheme}{index}")
        if CameraUpdate not in registry.make_reader(url).yields:
            device["performer"] = f"{DEFAULT_PERFORMER}{len(performers)}"
            performers.append({"name": device["performer"]})
        devices.append(device)
    data = {"performer": performers, "device": devices} if performers else {"device": devices}
    return from_dict(data, " ".join(f"--source {url}" for url in url_list))


def _source_device(url: str, name: str) -> dict:
    """The ``[[device]]`` table of a ``--source`` URL: a tracker's first stations on the
    body points in order; otherwise the reader's default point map applies (VMC:
    trackers named after the body points, or humanoid bones)."""
    device: dict = {"name": name, "url": url}
    reader = registry.make_reader(url)
    if reader.stations:
        device["points"] = {str(s): BODY_POINTS[i] for i, s in enumerate(reader.stations[:7])}
    return device
