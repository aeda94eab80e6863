"""OSC 1.0 packets (messages and bundles) as VMC sends them over UDP.

A message is an address string, a type-tag string starting with ``,``, then the
arguments; strings are NUL-terminated and padded to 4 bytes; ``i`` int32, ``f`` float32,
``d`` float64, ``h`` int64, ``t`` timetag, all big-endian; ``s`` string; ``b`` blob
(int32 size, bytes, padding); ``T``/``F``/``N``/``I`` carry no bytes. A bundle is
``#bundle\\0``, an 8-byte timetag, then elements each prefixed by an int32 size.
Nothing here evaluates anything from the wire; every size is checked before use.
"""

from __future__ import annotations

import struct
from typing import NamedTuple

MAX_DEPTH = 8


class OscError(ValueError):
    """A malformed OSC packet; names the byte offset and what was expected there."""


class OscMessage(NamedTuple):
    address: str
    args: tuple


def _read_string(data: bytes, offset: int, end: int) -> tuple[str, int]:
    terminator = data.find(b"\0", offset, end)
    if terminator < 0:
        raise OscError(f"byte {offset}: string has no NUL terminator before byte {end}")
    text = data[offset:terminator].decode("utf-8", "replace")
    next_offset = (terminator + 4) & ~3
    if next_offset > end:
        raise OscError(f"byte {offset}: string padding runs past the end (byte {end})")
    return text, next_offset


def _parse_message(data: bytes, offset: int, end: int) -> OscMessage:
    address, offset = _read_string(data, offset, end)
    if not address.startswith("/"):
        raise OscError(f"address {address!r} does not start with '/'")
    if offset >= end:
        return OscMessage(address, ())  # OSC 1.0 allows a message with no type tags
    tags, offset = _read_string(data, offset, end)
    if not tags.startswith(","):
        raise OscError(f"byte {offset}: type tags {tags!r} do not start with ','")
    args = []
    for tag in tags[1:]:
        if tag in "if":
            if offset + 4 > end:
                raise OscError(f"byte {offset}: argument '{tag}' needs 4 bytes")
            args.append(struct.unpack_from(">i" if tag == "i" else ">f", data, offset)[0])
            offset += 4
        elif tag in "dht":
            if offset + 8 > end:
                raise OscError(f"byte {offset}: argument '{tag}' needs 8 bytes")
            fmt = {"d": ">d", "h": ">q", "t": ">Q"}[tag]
            args.append(struct.unpack_from(fmt, data, offset)[0])
            offset += 8
        elif tag == "s":
            text, offset = _read_string(data, offset, end)
            args.append(text)
        elif tag == "b":
            if offset + 4 > end:
                raise OscError(f"byte {offset}: blob size needs 4 bytes")
            (size,) = struct.unpack_from(">i", data, offset)
            if size < 0 or offset + 4 + size > end:
                raise OscError(f"byte {offset}: blob size {size} runs past the end")
            args.append(bytes(data[offset + 4 : offset + 4 + size]))
            offset = (offset + 4 + size + 3) & ~3
        elif tag in "TFNI":
            args.append({"T": True, "F": False, "N": None, "I": float("inf")}[tag])
        else:
            raise OscError(f"type tag {tag!r} is unknown; expected one of i f d h t s b T F N I")
    return OscMessage(address, tuple(args))


def parse_packet(data: bytes) -> list[OscMessage]:
    """All messages in one packet (bundles flattened, in order)."""
    messages: list[OscMessage] = []
    _parse_element(bytes(data), 0, len(data), messages, 0)
    return messages


def _parse_element(data: bytes, offset: int, end: int, out: list, depth: int) -> None:
    if depth > MAX_DEPTH:
        raise OscError(f"bundles nested deeper than {MAX_DEPTH}")
    if data.startswith(b"#bundle\0", offset):
        offset += 16  # tag and timetag
        if offset > end:
            raise OscError(f"byte {offset}: bundle header needs 16 bytes")
        while offset < end:
            if offset + 4 > end:
                raise OscError(f"byte {offset}: bundle element size needs 4 bytes")
            (size,) = struct.unpack_from(">i", data, offset)
            offset += 4
            if size <= 0 or size % 4 or offset + size > end:
                raise OscError(f"byte {offset - 4}: bundle element size {size} is invalid")
            _parse_element(data, offset, offset + size, out, depth + 1)
            offset += size
        return
    out.append(_parse_message(data, offset, end))


def _pad_string(text: str) -> bytes:
    raw = text.encode("utf-8") + b"\0"
    return raw + b"\0" * (-len(raw) % 4)


def encode_message(address: str, *args) -> bytes:
    """One OSC message; ints become ``i``, floats ``f``, strings ``s``."""
    tags = ","
    payload = []
    for arg in args:
        if isinstance(arg, bool) or arg is None:
            raise OscError(f"argument {arg!r}: booleans and None are not encoded here")
        if isinstance(arg, int):
            tags += "i"
            payload.append(struct.pack(">i", arg))
        elif isinstance(arg, float):
            tags += "f"
            payload.append(struct.pack(">f", arg))
        elif isinstance(arg, str):
            tags += "s"
            payload.append(_pad_string(arg))
        else:
            raise OscError(f"argument {arg!r} has a type OSC encoding here does not support")
    return _pad_string(address) + _pad_string(tags) + b"".join(payload)


def encode_bundle(messages: list[bytes], timetag: int = 1) -> bytes:
    """A bundle of already-encoded messages (timetag 1 = immediately)."""
    parts = [b"#bundle\0", struct.pack(">Q", timetag)]
    for message in messages:
        parts.append(struct.pack(">i", len(message)))
        parts.append(message)
    return b"".join(parts)
