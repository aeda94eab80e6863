"""The calibration wizard's controls on a live session, headless: bpy.ops, the properties
and the panel on a stub layout. (The calibration itself is tested in
tests/addon/core/test_calibration.py, offline and frame by frame.)"""

from __future__ import annotations

import pytest

from ...ports import free_udp_port
from .stub_layout import draw

pytestmark = pytest.mark.blender


def test_start_redo_and_cancel_the_wizard(bpy, lucy_rig, ext_module):
    live = ext_module("addon.blender.live_session")
    settings = bpy.context.scene.lucy.live
    settings.port = free_udp_port()
    settings.calibration_countdown = 2.5
    assert bpy.ops.lucy.live_start() == {"FINISHED"}
    try:
        assert not bpy.ops.lucy.calibrate_redo.poll()
        labels = [e for e in draw(bpy, "LUCY_PT_calibration") if e[0] == "operator"]
        assert ("operator", "lucy.calibrate_start", "") in labels
        assert bpy.ops.lucy.calibrate_start() == {"FINISHED"}
        session = live.active_session()
        wizard = session.calibration
        assert wizard.countdown_s == 2.5 and wizard.countdown_left() > 0.0
        log = draw(bpy, "LUCY_PT_calibration")
        texts = [e[1] for e in log if e[0] == "label"]
        assert "Step 1 of 12: reference" in texts
        assert any(text.startswith("Get into the pose: ") for text in texts), texts
        assert not bpy.ops.lucy.calibrate_start.poll()  # one calibration at a time
        # No frames: the tick waits, the wizard stays at its first step.
        live.timer_tick()
        assert wizard.session.index == 0
        assert bpy.ops.lucy.calibrate_redo(step="hands_on_hips") == {"FINISHED"}
        assert wizard.session.current.name == "hands_on_hips"
        with pytest.raises(RuntimeError, match="unknown step 'no_such_step'"):
            bpy.ops.lucy.calibrate_redo(step="no_such_step")
        assert bpy.ops.lucy.calibrate_cancel() == {"FINISHED"}
        assert session.calibration is None
    finally:
        live.stop_session()
