"""URLs and ``HOST:PORT``: ``scheme://target?key=value&...`` parsed with errors that quote
the form and name the bad part. The one parser of both programs (pure stdlib): the bridge's
device, performer and emulator URLs, and the add-on's ``udp://HOST:PORT`` live source.

Serial targets are device paths (``fastrak:///dev/ttyUSB0`` or ``fastrak://COM3``); UDP
targets are ``HOST:PORT``; file targets are paths. Each device states its form in its
registration (``bridge/registry.py``) and every error about its URL repeats it, as
pyserial's URL handlers do.
"""

from __future__ import annotations

import ipaddress
from dataclasses import dataclass
from urllib.parse import parse_qsl, unquote


class UrlError(ValueError):
    """A device URL that does not match its scheme's form (the form is in the message)."""


@dataclass(frozen=True)
class DeviceUrl:
    text: str
    scheme: str
    target: str  # device path, HOST:PORT, file path or motion name
    params: dict[str, str]

    def get(self, key: str, default: str | None = None) -> str | None:
        return self.params.get(key, default)

    def number(self, key: str, default: float, form: str, *, low=None, high=None) -> float:
        raw = self.params.get(key)
        if raw is None:
            return default
        try:
            value = float(raw)
        except ValueError:
            raise UrlError(
                f"{self.text}: {key}={raw!r} is not a number (expected {form})"
            ) from None
        if (low is not None and value < low) or (high is not None and value > high):
            raise UrlError(f"{self.text}: {key}={raw} is out of range {low}..{high} ({form})")
        return value

    def integer(self, key: str, default: int, form: str, *, low=None, high=None) -> int:
        value = self.number(key, default, form, low=low, high=high)
        if value != int(value):
            raise UrlError(f"{self.text}: {key}={value} is not a whole number (expected {form})")
        return int(value)

    def choice(self, key: str, default: str, choices: tuple[str, ...], form: str) -> str:
        value = self.params.get(key, default)
        if value not in choices:
            raise UrlError(
                f"{self.text}: {key}={value!r} is not one of {', '.join(choices)} ({form})"
            )
        return value

    def check_known(self, known: set[str], form: str) -> None:
        unknown = sorted(set(self.params) - known)
        if unknown:
            raise UrlError(f"{self.text}: unknown parameter {', '.join(unknown)} (expected {form})")

    def number_or(self, key: str, word: str, form: str) -> float | None:
        """``key`` as a number, or None when it is ``word`` (``speed=1|max``); the key
        must be given (check ``key in url.params`` first)."""
        raw = self.params[key]
        if raw == word:
            return None
        try:
            return float(raw)
        except ValueError:
            raise UrlError(
                f"{self.text}: {key}={raw!r}: expected a number or {word} ({form})"
            ) from None

    def host_port(self, form: str, default_host: str | None = "127.0.0.1") -> tuple[str, int]:
        """The target as ``(host, port)`` (see :func:`host_port`)."""
        return _split_host_port(self.text, self.target, form, default_host)


def host_port(text: str, form: str, default_host: str | None = None) -> tuple[str, int]:
    """``HOST:PORT`` (``[::1]:PORT`` for IPv6) as ``(host, port)``, port 1..65535. An
    empty host is ``default_host``, or an error when that is None."""
    return _split_host_port(text, text, form, default_host)


def _split_host_port(
    text: str, target: str, form: str, default_host: str | None
) -> tuple[str, int]:
    host, sep, port = target.rpartition(":")
    if not sep:
        raise UrlError(f"{text}: no port in {target!r} (expected {form})")
    try:
        number = int(port)
    except ValueError:
        raise UrlError(f"{text}: port {port!r} is not a number (expected {form})") from None
    if not 0 < number < 65536:
        raise UrlError(f"{text}: port {number} is out of range 1..65535 ({form})")
    host = host.strip("[]")
    if not host:
        if default_host is None:
            raise UrlError(f"{text}: no host before the port (expected {form})")
        host = default_host
    return host, number


def parse(text: str, form: str) -> DeviceUrl:
    """Split ``text``; ``form`` is quoted in the error when it has no ``scheme://``."""
    scheme, sep, rest = text.partition("://")
    if not sep or not scheme:
        raise UrlError(f"{text!r} is not a device URL: it has no scheme (expected {form})")
    target, _, query = rest.partition("?")
    try:
        pairs = parse_qsl(query, keep_blank_values=True, strict_parsing=bool(query))
    except ValueError:
        raise UrlError(f"{text}: query {query!r} is not key=value&... (expected {form})") from None
    params: dict[str, str] = {}
    for key, value in pairs:
        if key in params:
            raise UrlError(f"{text}: parameter {key} is given twice (expected {form})")
        params[key] = value
    return DeviceUrl(text, scheme.lower(), unquote(target), params)


def is_multicast(host: str) -> bool:
    """Whether ``host`` is a multicast group address (a host name never is)."""
    try:
        return ipaddress.ip_address(host).is_multicast
    except ValueError:
        return False


@dataclass(frozen=True)
class UdpListen:
    """Where a receiver listens: bind ``host`` (empty: every interface) and ``port``;
    ``group`` is the multicast group to join (``host`` itself), or None."""

    host: str
    port: int
    group: str | None


def udp_listen(text: str, form: str) -> UdpListen:
    """``udp://HOST:PORT`` for a receiver (frames, control, node status): a multicast
    HOST is joined. Raises :class:`UrlError` naming ``text`` and ``form``."""
    url = parse(text, form)
    if url.scheme != "udp":
        raise UrlError(f"{text}: scheme {url.scheme!r} is not udp (expected {form})")
    url.check_known(set(), form)
    host, port = url.host_port(form, default_host="")
    return UdpListen(host, port, host if is_multicast(host) else None)
