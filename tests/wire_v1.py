"""Wire format v1 datagrams packed by hand, for the tests that keep the old format read.

The encoder writes v2 only; takes recorded before v2 hold v1 datagrams, and receivers
still meet v1 bridges. These helpers pack v1 from the v1 table of ``docs/wire-format.md``
with ``struct`` alone (they import nothing of the project, so Blender tests may use them
too): a test of v1 decoding then does not lean on the code it tests.

v1 header, 32 bytes: magic ``LUCY``, u8 version 1, u8 flags (bit 0 camera), u16 length,
u32 sequence, i64 capture time (ns), i64 sent time (ns), u8 N points, u8 S strain (255 =
no strain block), u16 reserved. The blocks after it (points, strain, camera) and the
closing CRC-32 are as in v2.
"""

from __future__ import annotations

import struct
import zlib

import numpy as np

V1_HEADER = struct.Struct("<4sBBHIqqBBH")
V2_HEADER = struct.Struct("<4sBBHIIqqqBBBB")
V1_POINT = struct.Struct("<BBH3f4fI")
V1_STRAIN_HEADER = struct.Struct("<BBH")
V1_CAMERA = struct.Struct("<BBH3d3fIIHH")
ABSENT = 255


def _sealed(body: bytes) -> bytes:
    return body + struct.pack("<I", zlib.crc32(body))


def pack_v1(
    sequence: int,
    capture_ns: int,
    sent_ns: int,
    flags: int,
    n_points: int,
    n_strain: int,
    blocks: bytes,
) -> bytes:
    """A v1 datagram: the header for these values, ``blocks`` (the point, strain and
    camera blocks, as bytes) and the CRC-32."""
    length = V1_HEADER.size + len(blocks) + 4
    head = V1_HEADER.pack(
        b"LUCY",
        1,
        flags,
        length,
        sequence & 0xFFFFFFFF,
        capture_ns,
        sent_ns,
        n_points,
        n_strain,
        0,
    )
    return _sealed(head + blocks)


def encode_v1(frame) -> bytes:
    """The v1 datagram for a ``wire.Frame`` (read by attribute: sequence, times, status,
    positions, orientations (w, x, y, z), age_us, strain, strain_status, camera)."""
    carried = [i for i, status in enumerate(frame.status) if status != ABSENT]
    blocks = b"".join(
        V1_POINT.pack(
            i,
            int(frame.status[i]),
            0,
            *map(float, frame.positions[i]),
            *map(float, frame.orientations[i]),
            int(frame.age_us[i]),
        )
        for i in carried
    )
    n_strain = ABSENT
    if frame.strain_status != ABSENT:
        strain = np.asarray(frame.strain, "<f4")
        n_strain = len(strain)
        blocks += V1_STRAIN_HEADER.pack(frame.strain_status, 0, 0) + strain.tobytes()
    camera = frame.camera
    if camera is not None:
        blocks += V1_CAMERA.pack(
            camera.camera_id,
            camera.status,
            0,
            camera.pan,
            camera.tilt,
            camera.roll,
            *camera.position,
            camera.zoom,
            camera.focus,
            camera.user,
            0,
        )
    flags = 0x01 if camera is not None else 0
    return pack_v1(
        frame.sequence,
        frame.capture_time_ns,
        frame.sent_time_ns,
        flags,
        len(carried),
        n_strain,
        blocks,
    )


def v1_from_v2(datagram: bytes) -> bytes:
    """The v1 datagram of a v2 one: the same frame without its studio time, timecode and
    performer (the drop-frame flag cleared), the blocks after the header as they were."""
    (magic, version, flags, _, sequence, _, capture, sent, _, n_points, n_strain, _, _) = (
        V2_HEADER.unpack_from(datagram)
    )
    assert magic == b"LUCY" and version == 2, datagram[:8]
    blocks = bytes(datagram[V2_HEADER.size : -4])
    return pack_v1(sequence, capture, sent, flags & 0x01, n_points, n_strain, blocks)
