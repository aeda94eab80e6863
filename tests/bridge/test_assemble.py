"""The assembler: newest values, stale and lost marking, strain slots, sequence numbers."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from lucy_live.bridge.assemble import Assembler
from lucy_live.bridge.camera_sim import open_camera
from lucy_live.bridge.placement import Placement
from lucy_live.common import wire
from lucy_live.common.rotation_floats import quat_angle_deg, quat_normalise, quat_positive_w
from lucy_live.common.urls import UrlError, parse

SECOND = 1_000_000_000


def test_newest_sample_wins_and_age_is_reported():
    assembler = Assembler(stale_after_s=0.1)
    assembler.expect_points([0, 1])
    assembler.update_point(0, (1.0, 2.0, 3.0), (1.0, 0, 0, 0), wire.STATUS_OK, 10 * SECOND)
    assembler.update_point(0, (4.0, 5.0, 6.0), None, wire.STATUS_WARNING, 11 * SECOND)
    frame = assembler.frame(11 * SECOND + 50_000_000)
    assert list(frame.positions[0]) == [4.0, 5.0, 6.0]
    assert frame.status[0] == wire.STATUS_WARNING and frame.age_us[0] == 50_000
    assert frame.status[1] == wire.STATUS_LOST  # expected, never seen
    assert frame.status[2] == wire.STATUS_ABSENT  # no device carries it
    later = assembler.frame(12 * SECOND)
    assert later.status[0] == wire.STATUS_STALE and later.sequence == frame.sequence + 1


def test_lost_device_marks_its_points_and_strain():
    assembler = Assembler()
    assembler.update_point(3, (0, 0, 1), (1, 0, 0, 0), wire.STATUS_OK, SECOND)
    assembler.update_strain([0, 1, 2], [0.1, 0.2, 0.3], SECOND)
    assembler.device_lost([3], strain=True)
    frame = assembler.frame(SECOND)
    assert frame.status[3] == wire.STATUS_LOST and frame.strain_status == wire.STATUS_LOST


def test_strain_slots_average_shared_channels_and_skip_unused():
    assembler = Assembler()
    assembler.update_strain([4, 5, 6, 7, 7, -1], [0.1, 0.2, 0.3, 0.4, 0.6, 0.9], SECOND)
    frame = assembler.frame(SECOND)
    assert frame.strain[4:8] == pytest.approx([0.1, 0.2, 0.3, 0.5])
    assert frame.strain[8] == 0.0 and frame.strain_status == wire.STATUS_OK


def test_sequence_wraps_at_32_bits():
    assembler = Assembler()
    assembler.sequence = 0xFFFFFFFF
    assert [assembler.frame(0).sequence for _ in range(2)] == [0xFFFFFFFF, 0]


vectors = st.tuples(*[st.floats(-3, 3)] * 3)
quaternions = st.tuples(*[st.floats(-1, 1)] * 4).filter(lambda q: sum(v * v for v in q) > 0.01)


@settings(max_examples=200, deadline=None)
@given(vectors, quaternions, vectors, quaternions)
def test_placement_round_trip(position, orientation, transmitter_at, transmitter_q):
    placement = Placement(transmitter_at, transmitter_q)
    q = quat_positive_w(quat_normalise(orientation))
    device_p, device_q = placement.to_device(position, q)
    back_p, back_q = placement.to_studio(device_p, device_q)
    assert np.allclose(back_p, position, atol=1e-9)
    assert quat_angle_deg(back_q, q) < 1e-6


def test_default_transmitter_turns_polhemus_z_down_into_blender_z_up():
    placement = Placement()
    studio, _ = placement.to_studio((0.0, 0.0, 0.5), None)  # half a metre "down" the Z axis
    assert studio == pytest.approx((0.0, 0.0, 0.5))  # 1 m high transmitter -> 0.5 m


def test_camera_operator_is_deterministic_and_in_range():
    url = parse("sim://camera?seed=4&speed=max&zoom_min=0&zoom_max=65535", "")
    a, b = open_camera(url), open_camera(url)
    times = np.linspace(0, 60, 601)
    sa, sb = a.sample(times), b.sample(times)
    assert np.array_equal(sa.pan, sb.pan) and np.array_equal(sa.zoom, sb.zoom)
    assert sa.zoom.min() >= 0 and sa.zoom.max() <= 65535 and sa.zoom.max() - sa.zoom.min() > 30000
    assert np.abs(np.diff(sa.pan)).max() < 2.0  # 0.1 s steps: a smooth operator, not a jump
    assert not a.realtime
    with pytest.raises(UrlError, match=r"unknown parameter colour"):
        open_camera(parse("sim://camera?colour=red", ""))
