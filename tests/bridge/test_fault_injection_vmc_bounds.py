"""VMC gates the inputs alone did not close (issue 21): bone chains whose every link is in
range but whose assembled points are not, and blend shapes applied with ever-new names
and no OK/T to end the frame."""

from __future__ import annotations

import math
import socket
import time
import tracemalloc

import numpy as np

from lucy_live.bridge import config
from lucy_live.bridge.devices import osc, vmc
from lucy_live.bridge.runtime import Bridge
from lucy_live.common import wire
from lucy_live.common.body import BODY_POINTS

from ..ports import free_udp_port

HAND_L = BODY_POINTS.index("hand.L")
WAIST = BODY_POINTS.index("waist")


def _pose(address: str, name: str, unity_x: float) -> bytes:
    # Unity (x, y, z), (qx, qy, qz, qw): an identity rotation, x metres along Unity's +X.
    return osc.encode_message(address, name, unity_x, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0)


def _chain(step_m: float, time_s: float) -> bytes:
    """Root, Hips and LeftHand each ``step_m`` along the one before (no arm bones: the
    hand hangs from the hips), so the hand is assembled at 3 * ``step_m`` from the origin."""
    return osc.encode_bundle(
        [
            osc.encode_message("/VMC/Ext/OK", 1),
            osc.encode_message("/VMC/Ext/T", time_s),
            _pose("/VMC/Ext/Root/Pos", "root", step_m),
            _pose("/VMC/Ext/Bone/Pos", "Hips", step_m),
            _pose("/VMC/Ext/Bone/Pos", "LeftHand", step_m),
        ]
    )


def _run_vmc_studio(datagrams: list[bytes]) -> tuple[Bridge, list[wire.Frame]]:
    vmc_port, out_port = free_udp_port(), free_udp_port()
    studio = config.loads(
        f"""
[output]
port = {out_port}
rate_hz = 50
clock = "vmc"
[[device]]
name = "vmc"
url = "vmc+udp://127.0.0.1:{vmc_port}"
"""
    )
    bridge = Bridge(studio, status_port=0, publish_live=False)
    frames: list[wire.Frame] = []
    bridge.on_frame.append(frames.append)
    bridge.start()
    try:
        runner = bridge.runners[0]
        deadline = time.monotonic() + 20
        # The runner binds its port on its own thread: a datagram sent before is lost.
        while not runner.state.connected:
            assert time.monotonic() < deadline, "the VMC port was never bound"
            bridge.wait(0.01)
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sender:
            for datagram in datagrams:
                sender.sendto(datagram, ("127.0.0.1", vmc_port))
                time.sleep(0.025)  # a sender's own frame rate (the bridge merges faster)
        while runner.reader.stats.bytes_seen < sum(len(d) for d in datagrams):
            assert time.monotonic() < deadline, "datagrams did not arrive"
            bridge.wait(0.05)
        bridge.wait(0.1)
    finally:
        bridge.stop()
    return bridge, frames


def test_a_bone_chain_assembled_outside_the_working_range_never_reaches_a_frame():
    # The issue: root, hips and hand each at 45 m (each within the 50 m limit) put hand.L
    # at 135 m in every frame.
    bridge, frames = _run_vmc_studio([_chain(45.0, k / 60) for k in range(10)])
    stats = bridge.runners[0].reader.stats
    assert frames
    for frame in frames:
        for point in (WAIST, HAND_L):
            if frame.status[point] == wire.STATUS_OK:
                assert math.hypot(*frame.positions[point]) <= vmc.LIMITS.max_range_m, frame
    assert stats.details.get("assembled bone outside the working range", 0) >= 10
    assert stats.rejected >= 10


def test_a_bone_chain_inside_the_working_range_still_arrives():
    bridge, frames = _run_vmc_studio([_chain(10.0, k / 60) for k in range(10)])
    ok = [f for f in frames if f.status[HAND_L] == wire.STATUS_OK]
    assert ok
    assert np.allclose(ok[-1].positions[HAND_L], (-30.0, 0.0, 0.0), atol=1e-4)
    assert bridge.runners[0].reader.stats.rejected == 0


def test_blend_shapes_applied_with_ever_new_names_and_no_ok_or_t_stay_bounded():
    # The issue: /VMC/Ext/Blend/Val with ever-new names, each applied, and no OK/T: the
    # frame being gathered kept every name (10,240 after 10 s) and the bridge grew from
    # 45 to 168 MB, though the doc promises 256 names.
    parser = vmc.VmcParser()
    frames = largest = 0
    tracemalloc.start()
    try:
        before = tracemalloc.get_traced_memory()[0]
        for i in range(10_240):
            parser.feed_datagram(osc.encode_message("/VMC/Ext/Blend/Val", f"shape{i:05d}", 0.5))
            # The frames an Apply completes go on (to the assembler), as in the bridge.
            for frame in parser.feed_datagram(osc.encode_message("/VMC/Ext/Blend/Apply")):
                frames += 1
                largest = max(largest, len(frame.blend))
        grown = tracemalloc.get_traced_memory()[0] - before
    finally:
        tracemalloc.stop()
    assert parser.blend_names_in_frame <= vmc.MAX_NAMES
    assert parser.blend_names_waiting <= vmc.MAX_NAMES
    assert largest <= vmc.MAX_NAMES
    assert grown < 200_000  # the parser's stats and one frame of names, not 10,240
    # Each Apply of a new set ended the frame before it (as a pose sent again does).
    assert frames >= 10_240 // vmc.MAX_NAMES


def test_more_new_blend_names_in_one_applied_frame_than_the_bound_are_refused_and_counted():
    parser = vmc.VmcParser()
    messages = [
        osc.encode_message("/VMC/Ext/Blend/Val", f"shape{i}", 0.5) for i in range(3 * vmc.MAX_NAMES)
    ]
    for message in messages:
        parser.feed_datagram(message)
    parser.feed_datagram(osc.encode_message("/VMC/Ext/Blend/Apply"))
    (frame,) = parser.feed_datagram(osc.encode_message("/VMC/Ext/OK", 1))
    assert len(frame.blend) == vmc.MAX_NAMES
    assert parser.stats.errors == 2 * vmc.MAX_NAMES


def test_a_bone_chain_whose_links_each_step_under_the_limit_cannot_jump_the_point():
    # Each link moves 0.9 m a frame (under the 1 m limit): the hand, three links out,
    # 2.7 m a frame. As assembled that is a jump, refused and counted.
    from lucy_live.bridge import registry
    from lucy_live.bridge.updates import PointUpdate

    reader = registry.make_reader("vmc+udp://127.0.0.1:9")
    hands = []
    for k in range(10):
        packets = reader.parser.feed_datagram(_chain(0.9 * k, k / 60))
        for update in reader.updates(packets, {"LeftHand": HAND_L}):
            if isinstance(update, PointUpdate) and update.key == "LeftHand":
                hands.append(update.position)
    stats = reader.parser.stats
    assert stats.details.get("jump between consecutive records", 0) >= 9
    assert hands == [(0.0, 0.0, 0.0)]  # only the first, at rest
