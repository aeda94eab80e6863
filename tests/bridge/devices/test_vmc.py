"""VMC over OSC: packet codec, Unity -> Blender axes, malformed input dropped and counted."""

from __future__ import annotations

import math
import struct

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from lucy_live.bridge.devices import osc, vmc
from lucy_live.common.rotation_floats import quat_rotate


def test_osc_message_bytes_are_padded_big_endian():
    data = osc.encode_message("/VMC/Ext/T", 1.5)
    assert data == b"/VMC/Ext/T\0\0" + b",f\0\0" + struct.pack(">f", 1.5)
    assert osc.parse_packet(data) == [osc.OscMessage("/VMC/Ext/T", (1.5,))]


def test_bundle_is_flattened_in_order():
    inner = osc.encode_bundle([osc.encode_message("/b", 2)])
    packet = osc.encode_bundle([osc.encode_message("/a", "x"), inner])
    assert [m.address for m in osc.parse_packet(packet)] == ["/a", "/b"]


def test_unity_axes_map_to_blender_axes():
    # Unity: the character faces +Z, right hand +X, up +Y. Blender: faces -Y, right -X, up +Z.
    assert vmc.unity_to_blender_position(0, 0, 1) == (0, -1, 0)
    assert vmc.unity_to_blender_position(1, 0, 0) == (-1, 0, 0)
    assert vmc.unity_to_blender_position(0, 1, 0) == (0, 0, 1)


def _unity_rotate(q_xyzw, v):
    # Rotation matrix of a quaternion is the same formula in either handedness.
    x, y, z, w = q_xyzw
    return quat_rotate((w, x, y, z), v)


@settings(max_examples=100, deadline=None)
@given(
    st.tuples(*[st.floats(-1, 1)] * 4).filter(lambda q: sum(c * c for c in q) > 0.1),
    st.tuples(*[st.floats(-2, 2)] * 3),
)
def test_quaternion_conversion_agrees_with_the_point_conversion(q, v):
    norm = math.sqrt(sum(c * c for c in q))
    q = tuple(c / norm for c in q)
    rotated_then_converted = vmc.unity_to_blender_position(*_unity_rotate(q, v))
    converted_then_rotated = quat_rotate(
        vmc.unity_to_blender_quaternion(*q), vmc.unity_to_blender_position(*v)
    )
    assert np.allclose(rotated_then_converted, converted_then_rotated, atol=1e-9)
    assert np.allclose(vmc.blender_to_unity_quaternion(vmc.unity_to_blender_quaternion(*q)), q)


def test_frame_round_trip_in_blender_axes():
    q = (math.cos(0.3), 0.0, 0.0, math.sin(0.3))
    data = vmc.encode_frame({"hand.L": ((0.3, -0.1, 1.2), q)}, time_s=2.5, blend={"A": 0.5})
    parser = vmc.VmcParser()
    (packet,) = parser.feed_datagram(data)
    position, orientation = (
        packet.trackers["hand.L"].position,
        packet.trackers["hand.L"].orientation,
    )
    assert position == pytest.approx((0.3, -0.1, 1.2), abs=1e-6)
    assert orientation == pytest.approx(q, abs=1e-6)
    assert packet.time_s == 2.5 and packet.ok is True and packet.blend == {"A": 0.5}
    assert parser.stats.errors == 0


def test_bone_messages_are_kept_and_unknown_addresses_ignored():
    data = osc.encode_bundle(
        [
            osc.encode_message("/VMC/Ext/Bone/Pos", "Hips", 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0),
            osc.encode_message("/VMC/Ext/Cam", "c", 1.0),
        ]
    )
    parser = vmc.VmcParser()
    (packet,) = parser.feed_datagram(data)
    assert packet.bones["Hips"][0] == pytest.approx((0.0, 0.0, 1.0))
    assert parser.stats.errors == 0


def test_malformed_messages_are_counted():
    parser = vmc.VmcParser()
    parser.feed_datagram(osc.encode_message("/VMC/Ext/Tra/Pos", "t", 1.0))
    parser.feed_datagram(b"/VMC\0\0\0\0,q\0\0")
    parser.feed_datagram(b"#bundle\0" + b"\0" * 8 + struct.pack(">i", 1000))
    assert parser.stats.errors == 3


@settings(max_examples=200, deadline=None)
@given(st.binary(max_size=300))
def test_arbitrary_datagrams_never_raise(data):
    vmc.VmcParser().feed_datagram(data)
    vmc.VmcParser().feed_datagram(b"#bundle\0" + data)
