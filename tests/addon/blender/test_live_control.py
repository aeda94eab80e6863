"""The control channel in the real bpy: an operator's LiveSession publishes what it
changes (tables, delays, lens, method, profile) over real UDP on loopback; a render
node's LiveSession with a listener applies each within one tick; a node started late
gets the current state; a foreign datagram is counted and shown, never applied.

Both sessions run in this one Blender (two Lucy rigs in one scene: the operator drives
one, the node the other); no frames are streamed, as none are needed to change the
picture's settings."""

from __future__ import annotations

import json
import socket
import subprocess
import sys
import time

import pytest

from ...conftest import run_lucy
from ...ports import free_udp_port

pytestmark = pytest.mark.blender

PERFORMER = "sim://calisthenics?height=1.70&seed=1"
LOOPBACK = "127.0.0.1"
WAIT_S = 10.0


def _wait(predicate, what: str, tick=None):
    deadline = time.monotonic() + WAIT_S
    while time.monotonic() < deadline:
        if tick is not None:
            tick()
        if predicate():
            return
        time.sleep(0.01)
    pytest.fail(f"gave up after {WAIT_S} s waiting for {what}")


@pytest.fixture
def studio(bpy, empty_scene, ext_module):
    """(operator session publishing, node session listening, the modules), both
    stopped (sockets closed) after the test."""
    build = ext_module("rigs.build_lucy").build_lucy_rig
    operator_rig = build(empty_scene)
    operator_rig.name = "Lucy (operator)"  # so that a second Lucy can be built beside her
    node_rig = build(empty_scene)
    assert operator_rig.name != node_rig.name
    live = ext_module("addon.blender.live_session")
    control = ext_module("addon.program.control")
    profile_cls = ext_module("addon.core.profile").PerformerProfile
    performers = ext_module("bridge.performers")
    profile = profile_cls.from_dict(performers.open_performer(PERFORMER).calibration())
    node = live.LiveSession(node_rig.name, port=0).start()
    node.control = control.ControlListener(0, LOOPBACK, source=LOOPBACK).start()
    operator = live.LiveSession(operator_rig.name, profile, port=0).start()
    operator.control = control.ControlPublisher(LOOPBACK, node.control.port)
    yield operator, node, ext_module
    operator.stop()
    node.stop()


def test_the_node_applies_what_the_operator_changes_within_one_tick(bpy, studio):
    operator, node, ext_module = studio
    scene = bpy.context.scene
    delays_cls = ext_module("addon.core.delays").LiveDelays
    lens_cls = ext_module("addon.core.lens").LensCalibration
    tables_mod = ext_module("addon.core.tables")
    methods = ext_module("addon.core.methods")
    tables_editor = ext_module("addon.blender.tables_editor")

    operator.tick(scene)  # prepares its rig (its default tables), publishes revision 1
    assert operator.control.revision == 1 and operator.tables is not None
    _wait(lambda: node.control.latest() is not None, "the node to receive revision 1")
    assert node.profile is None  # nothing applied before the node's tick
    node.tick(scene)
    assert node.profile is not None and node.profile.to_dict() == operator.profile.to_dict()
    assert node.tables.to_dict() == operator.tables.to_dict()  # to the last bit
    far_row = tables_mod.Row("user:elsewhere", 5.0, 5.0)
    # Tables stored on the node's rig (say, by its .blend) no longer replace the operator's.
    node_rig = bpy.data.objects[node.rig_name]
    tables_editor.store_tables(node_rig, operator.tables.with_row("hand.L.x", far_row))
    node.forget_scene()
    node.tick(scene)
    assert node.tables.to_dict() == operator.tables.to_dict()
    assert node.status.control.startswith("control: revision 1 of session ")

    # The operator changes everything that changes the picture, at once.
    rows = operator.tables.rows("hand.L.x")
    operator.tables = operator.tables.with_row(
        "hand.L.x",
        tables_mod.Row("user:captured", rows[0].performer - 0.5, rows[0].character - 0.4),
    )
    operator.delays = delays_cls(3.0, 2.5, 1.0)
    operator.lens = lens_cls(sensor_width_mm=8.8, mount_offset_m=(0.0, 0.05, 0.1))
    operator.method = methods.RetargetMethod.NAIVE
    operator.forget_scene()  # a method change re-reads the rig, as the Live panel does
    operator.tick(scene)
    assert operator.control.revision == 2
    _wait(lambda: node.control.stats().revision == 2, "the node to receive revision 2")
    node.tick(scene)  # one tick
    assert node.delays == delays_cls(3.0, 2.5, 1.0)
    assert node.lens.sensor_width_mm == 8.8 and node.lens.mount_offset_m == (0.0, 0.05, 0.1)
    assert node.method == methods.RetargetMethod.NAIVE
    assert node.tables.to_dict() == operator.tables.to_dict()
    assert node.tables.rows("hand.L.x")[0].name == "user:captured"
    changes = [line for line in node.control_log if line.startswith("revision 2: ")]
    assert sorted(c.split(": ", 1)[1].split(" ")[0] for c in changes) == [
        "delays",
        "lens",
        "method",
        "tables",
    ], node.control_log
    assert not any("profile" in line for line in changes)  # unchanged: not re-applied

    # Nothing new: a tick applies nothing and logs nothing.
    logged = len(node.control_log)
    node.tick(scene)
    assert len(node.control_log) == logged

    # The animator edits the operator rig's tables: its edit revision goes with them.
    operator.method = methods.RetargetMethod.TABLES
    operator.forget_scene()
    operator_rig = bpy.data.objects[operator.rig_name]
    edited = operator.tables.with_row("hand.L.x", far_row)
    tables_editor.store_tables(operator_rig, edited)
    operator.tick(scene)
    revision = operator_rig.data.lucy.tables_revision
    assert revision >= 1 and operator.primary.rig_tables_revision == revision
    _wait(lambda: node.control.stats().revision == 3, "the node to receive revision 3")
    node.tick(scene)
    assert node.tables.rows("hand.L.x")[-1].name == "user:elsewhere"
    assert node.control.latest().tables_revisions == {0: revision}
    assert f"revision 3: tables of performer 0 (operator's revision {revision})" in (
        node.control_log
    )


def test_a_node_started_late_gets_the_current_state(bpy, studio):
    operator, node, ext_module = studio
    scene = bpy.context.scene
    control = ext_module("addon.program.control")
    delays_cls = ext_module("addon.core.delays").LiveDelays
    port = node.control.port
    node.control.close()  # the node is not there yet when the operator publishes
    operator.delays = delays_cls(5.0, 4.0, 3.0)
    operator.tick(scene)
    time.sleep(0.1)
    node.control = control.ControlListener(port, LOOPBACK, source=LOOPBACK).start()
    started = time.monotonic()

    def both_tick():
        operator.tick(scene)  # the operator's timer: the state is repeated every 0.5 s
        node.tick(scene)

    _wait(lambda: node.delays == delays_cls(5.0, 4.0, 3.0), "the late node's state", both_tick)
    assert time.monotonic() - started <= control.REPEAT_S + 0.5
    assert node.profile is not None and node.profile.to_dict() == operator.profile.to_dict()
    assert operator.control.revision == 1  # the same revision, repeated


def test_a_foreign_source_is_shown_and_never_applied(bpy, studio):
    operator, node, ext_module = studio
    scene = bpy.context.scene
    control = ext_module("addon.program.control")
    delays_cls = ext_module("addon.core.delays").LiveDelays
    live_control = ext_module("addon.blender.live_control")
    operator.tick(scene)
    _wait(lambda: node.control.latest() is not None, "the operator's state")
    node.tick(scene)
    applied = node.delays
    forged = live_control.state_of(operator)
    forged = type(forged)(**{**vars(forged), "delays": delays_cls(9.0, 9.0, 9.0)})
    intruder = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    intruder.bind(("127.0.0.2", 0))
    try:
        datagram = control.encode_message("intruder", 0, 99, control.state_json(forged))
        intruder.sendto(datagram, (LOOPBACK, node.control.port))
        intruder.sendto(b"{not json", (LOOPBACK, node.control.port))  # from 127.0.0.2 too
        _wait(lambda: node.control.stats().foreign == 2, "two foreign datagrams counted")
    finally:
        intruder.close()
    node.tick(scene)
    assert node.delays == applied != delays_cls(9.0, 9.0, 9.0)
    assert "2 from a foreign source (last: 127.0.0.2:" in node.status.control
    assert node.control.stats().malformed == 0  # a foreign datagram is never even parsed


def test_lucy_live_control_publishes_to_a_node(built_rig_file, tmp_path, ext_module):
    """``lucy live --control udp://127.0.0.1:PORT``: the operator's command publishes its
    state (here the profile given and its rig's tables: no frames needed); a bad URL is
    one line naming it."""
    control = ext_module("addon.program.control")
    profile = tmp_path / "performer.json"
    made = subprocess.run(
        [sys.executable, "-m", "lucy_live.bridge", "profile", PERFORMER, "--out", str(profile)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert made.returncode == 0, made.stderr
    summary = tmp_path / "live.json"
    with control.ControlListener(0, LOOPBACK, source=LOOPBACK) as node:
        result = run_lucy(
            "live",
            "--source",
            f"udp://127.0.0.1:{free_udp_port()}",
            "--rig",
            str(built_rig_file),
            "--profile",
            str(profile),
            "--seconds",
            "1.5",
            "--control",
            f"udp://{LOOPBACK}:{node.port}",
            "--summary",
            str(summary),
        )
        assert result.returncode == 0, result.stderr
        state = node.latest()
        stats = node.stats()
    assert state is not None, stats
    assert state.profiles[0]["height"] == pytest.approx(1.70, abs=0.05)
    assert set(state.tables) == {0} and state.method.value == "tables"
    assert stats.malformed == 0 and stats.applied == 1 and stats.repeated >= 1
    sent = json.loads(summary.read_text())["control"]
    assert sent["revision"] == 1 and sent["sent"] == stats.received and sent["send_errors"] == 0
    bad = run_lucy("live", "--source", "udp://127.0.0.1:9", "--control", "tcp://x:1")
    assert bad.returncode == 2
    assert bad.stderr.strip().splitlines()[-1] == (
        "lucy live: error: tcp://x:1: scheme 'tcp' is not udp (expected udp://HOST_OR_GROUP:PORT "
        "(render nodes' control channel, e.g. udp://239.255.76.67:47476))"
    )


def test_publishing_from_every_operator_tick_is_cheap(bpy, studio, ext_module):
    """What the control channel adds to each operator tick: reading the session's state
    (the dict forms made once per object) and comparing it with the last one published."""
    operator, _node, _ = studio
    live_control = ext_module("addon.blender.live_control")
    operator.tick(bpy.context.scene)
    operator.control.repeat_s = 1e9  # time the comparison, not the twice-a-second send
    count = 2000
    started = time.perf_counter()
    for _ in range(count):
        live_control.publish_control(operator)
    per_tick_us = (time.perf_counter() - started) / count * 1e6
    print(f"publish_control: {per_tick_us:.1f} us per tick")
    assert operator.control.revision == 1
    assert per_tick_us < 500, f"{per_tick_us:.1f} us per tick"
