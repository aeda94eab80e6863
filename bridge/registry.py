"""The one table of devices: a :class:`DeviceSpec` per URL scheme.

Everything that needs to know the devices reads this table and nothing else: the URL
parser's list of forms (``FORMS``, quoted when a URL has an unknown scheme), the readers
(``make_reader``), the studio config (which devices can be emulated, and how), the CLI
(``lucy-bridge emulate DEVICE`` and each emulator's default points), and the running
bridge (through what each reader declares it yields). A new device is one module (its
parser, reader and emulator) plus one line in ``DEVICES``; docs/bridge.md shows how.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..common import urls
from ..common.body import BODY_POINTS
from .devices import adc, fastrak, flock, freed, glove5dt, liberty, vmc
from .emulators import serial_devices, udp_devices
from .readers import (
    AdcReader,
    FastrakReader,
    FlockReader,
    FreedSerialReader,
    FreedUdpReader,
    Glove5dtReader,
    LibertyReader,
    PerformerReader,
    Reader,
    UdpReader,
    VmcUdpReader,
)

ALL_POINTS = ",".join(BODY_POINTS)


@dataclass(frozen=True)
class DeviceSpec:
    """One URL scheme's registration.

    ``reader``: the class that reads a URL of this scheme (it declares the update types it
    yields); ``parser``: the protocol parser it runs (None for virtual sources);
    ``url_form``: the form every error about such a URL quotes; ``emulator``: the class
    ``lucy-bridge emulate`` and ``run --emulate`` use (None: not emulated), named on the
    command line by its ``device``; ``emulator_points``: the body points an emulated unit
    carries by default, comma-separated in station order.
    """

    scheme: str
    reader: type[Reader]
    parser: type | None
    url_form: str
    emulator: type | None = None
    emulator_points: str = ""

    @property
    def yields(self) -> frozenset[type]:
        """The update types this scheme's reader yields (:mod:`bridge.updates`)."""
        return self.reader.yields

    @property
    def emulate_as(self) -> str | None:
        """The DEVICE name of ``lucy-bridge emulate`` for this scheme (None: none)."""
        return None if self.emulator is None else self.emulator.device

    @property
    def over_udp(self) -> bool:
        """Whether the device talks UDP (its emulator needs ``--to HOST:PORT``, its URL is
        ``HOST:PORT``) rather than a serial line (``--link PATH``, a device path)."""
        return issubclass(self.reader, UdpReader)

    @property
    def short_form(self) -> str:
        """The form in a list of every scheme: ``scheme://TARGET`` and ``?...`` when it
        takes parameters."""
        head = self.url_form.split(" ")[0]
        target, query, _ = head.partition("?")
        return target + ("?..." if query else "")


DEVICES: tuple[DeviceSpec, ...] = (
    DeviceSpec(
        "fastrak",
        FastrakReader,
        fastrak.FastrakParser,
        "fastrak://DEVICE?baud=115200&format=binary|ascii&stations=1,2,3,4&units=in|cm&list=2,11,1",
        serial_devices.FastrakEmulator,
        "waist,neck,head,hand.L",
    ),
    DeviceSpec(
        "liberty",
        LibertyReader,
        liberty.LibertyParser,
        "liberty://DEVICE?baud=115200&stations=1,...,16&list=2,7&model=liberty|patriot|latus",
        serial_devices.LibertyEmulator,
        ALL_POINTS,
    ),
    DeviceSpec(
        "flock",
        FlockReader,
        flock.FlockParser,
        "flock://DEVICE?baud=115200&birds=7&scale=36|72&mode=position_angles|"
        "position_quaternion&reset=1|0&hemisphere=forward",
        serial_devices.FlockEmulator,
        ALL_POINTS,
    ),
    DeviceSpec(
        "glove5dt",
        Glove5dtReader,
        glove5dt.Glove5dtParser,
        "glove5dt://DEVICE?baud=19200&checksum=sum|none&frame_length=9|10",
        serial_devices.Glove5dtEmulator,
        "hand.R",
    ),
    DeviceSpec(
        "adc",
        AdcReader,
        adc.AdcParser,
        "adc://DEVICE?baud=115200&channels=9&full_scale=1023",
        serial_devices.AdcEmulator,
    ),
    DeviceSpec(
        "freed",
        FreedSerialReader,
        freed.FreedParser,
        "freed://DEVICE?baud=38400&camera=255 (8 data bits, odd parity, 1 stop bit)",
        serial_devices.FreedSerialEmulator,
    ),
    DeviceSpec(
        "freed+udp",
        FreedUdpReader,
        freed.FreedParser,
        "freed+udp://HOST:PORT?camera=255 (common ports 40000, 1111, 52380, 8001, 6301)",
        udp_devices.FreedUdpEmulator,
    ),
    DeviceSpec(
        "vmc+udp",
        VmcUdpReader,
        vmc.VmcParser,
        f"vmc+udp://HOST:PORT (VMC's default port is {vmc.DEFAULT_PORT})",
        udp_devices.VmcUdpEmulator,
        ALL_POINTS,
    ),
    DeviceSpec(
        "sim",
        PerformerReader,
        None,
        "sim://MOTION?height=H&seed=N&speed=1|max (sim://camera?seed=N: the camera operator)",
    ),
    DeviceSpec("bvh", PerformerReader, None, "bvh://FILE?scale=S&speed=1|max&drop_first=auto|0|1"),
)

BY_SCHEME: dict[str, DeviceSpec] = {spec.scheme: spec for spec in DEVICES}

FORMS = ", ".join(spec.short_form for spec in DEVICES)
"""Every scheme's form in one line, quoted when a URL names no known scheme."""

EMULATED_DEVICES: list[str] = sorted({spec.emulate_as for spec in DEVICES if spec.emulator})
"""The DEVICE names of ``lucy-bridge emulate``."""


def make_reader(text: str) -> Reader:
    """The reader for a device URL (checked now; nothing is opened until ``connect``)."""
    url = urls.parse(text, FORMS)
    spec = BY_SCHEME.get(url.scheme)
    if spec is None:
        raise urls.UrlError(f"{text}: unknown scheme {url.scheme!r} (expected {FORMS})")
    return spec.reader(url, spec)


def emulator_spec(device: str, *, over_udp: bool) -> DeviceSpec | None:
    """The registration whose emulator ``lucy-bridge emulate DEVICE`` runs, on a pty
    (``over_udp`` False) or sending UDP; None when DEVICE has no such emulator."""
    for spec in DEVICES:
        if spec.emulator is not None and spec.emulate_as == device and spec.over_udp == over_udp:
            return spec
    return None


def url_table() -> str:
    """The URL forms as the reStructuredText/Markdown-friendly table docs/bridge.md
    carries (a test holds the doc to it)."""
    lines = ["| URL form | reader | emulated as |", "|---|---|---|"]
    for spec in DEVICES:
        emulated = f"`{spec.emulate_as}`" if spec.emulator else "-"
        form = spec.url_form.replace("|", "\\|")
        lines.append(f"| `{form}` | `{spec.reader.__name__}` | {emulated} |")
    return "\n".join(lines)
