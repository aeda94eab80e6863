"""BVH performers: the parser's errors, channel orders, the CMU conversions, sensors."""

from __future__ import annotations

import numpy as np
import pytest

from lucy_live.bridge.performers import open_performer
from lucy_live.bridge.performers.bvh import BvhError, forward_kinematics, parse_bvh, read_bvh
from lucy_live.common import rotation_arrays as rot

from ...conftest import mocap_clip_or_skip as mocap

TINY = """HIERARCHY
ROOT Hips
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation
  JOINT Arm
  {
    OFFSET 1 0 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    End Site
    {
      OFFSET 0 2 0
    }
  }
}
MOTION
Frames: 2
Frame Time: 0.5
0 0 0 0 0 0 0 0 0
1 2 3 0 90 0 90 0 0
"""


def test_tiny_file_forward_kinematics_in_blender_axes():
    clip = parse_bvh(TINY, "tiny.bvh")
    assert [j.name for j in clip.joints] == ["Hips", "Arm", "Arm/end"]
    assert clip.frame_time_s == 0.5
    positions, _ = forward_kinematics(clip, scale=1.0)
    # Frame 0: BVH (x, y, z) becomes Blender (x, -z, y): the end site 2 units up is +Z.
    np.testing.assert_allclose(positions[0, 2], [1, 0, 2], atol=1e-12)
    # Frame 1: root at BVH (1, 2, 3) -> Blender (1, -3, 2); root turned 90 deg about BVH Y
    # (Blender Z) carries the arm offset +X to BVH -Z = Blender +Y; the arm's Z rotation
    # of 90 deg turns its end site (BVH +Y) to BVH -X, then the root turn to BVH +Z.
    np.testing.assert_allclose(positions[1, 0], [1, -3, 2], atol=1e-12)
    np.testing.assert_allclose(positions[1, 1], [1, -3 + 1, 2], atol=1e-12)
    np.testing.assert_allclose(positions[1, 2], [1, -2 - 2, 2], atol=1e-12)


def test_crlf_line_endings_parse_the_same():
    lf = parse_bvh(TINY)
    crlf = parse_bvh(TINY.replace("\n", "\r\n"))
    np.testing.assert_array_equal(lf.motion, crlf.motion)


@pytest.mark.parametrize(
    "broken, line, reason",
    [
        (TINY.replace("OFFSET 1 0 0", "OFFSET 1 zero 0"), 8, "OFFSET needs three numbers"),
        (TINY.replace("CHANNELS 3 Zrotation", "CHANNELS 4 Zrotation"), 9, "CHANNELS 4"),
        (TINY.replace("1 2 3 0 90 0 90 0 0", "1 2 3 0 90 0 90 0"), 20, "has 8 values, expected 9"),
        (TINY.replace("1 2 3 0 90", "1 2 x 0 90"), 20, "not numeric"),
        (TINY.replace("Frames: 2", "Frames: 5"), 20, "Frames: 5 but only 2 data lines"),
        (TINY.replace("HIERARCHY", "HIERARCHIE"), 1, "expected HIERARCHY"),
        (TINY.replace("Frame Time: 0.5", "Frame Time: -1"), 18, "Frame Time must be positive"),
    ],
)
def test_malformed_files_name_file_and_line(broken, line, reason):
    with pytest.raises(BvhError, match=rf"^clip\.bvh:{line}: .*{reason}"):
        parse_bvh(broken, "clip.bvh")


def test_unreadable_file_names_the_path(tmp_path):
    with pytest.raises(BvhError, match=r"missing\.bvh: no such BVH file"):
        read_bvh(str(tmp_path / "missing.bvh"))


def test_unknown_skeleton_is_refused(tmp_path):
    path = tmp_path / "tiny.bvh"
    path.write_text(TINY)
    with pytest.raises(BvhError, match="skeleton not recognised"):
        open_performer(f"bvh://{path}")


def test_mb2_subject_13_dimensions_match_sources():
    performer = open_performer(f"bvh://{mocap('cmu_mb2/13_14.bvh')}?speed=max")
    assert performer.conversion == "mb2"
    assert performer.realtime is False
    assert performer.rate_hz == pytest.approx(120.0, rel=1e-3)
    d = performer.dims
    # SOURCES.md: thigh 0.430, shank 0.459, upper arm 0.305, forearm 0.208 m.
    assert d.thigh == pytest.approx(0.430, abs=0.002)
    assert d.shank == pytest.approx(0.459, abs=0.002)
    assert d.upper_arm == pytest.approx(0.305, abs=0.002)
    assert d.forearm == pytest.approx(0.208, abs=0.002)
    assert performer.frames == 2424  # the T-pose frame dropped
    # Its rest pose is a T-pose: the hand's reference orientation hangs the arm down,
    # a quarter turn about the forward axis.
    mount = np.array(performer.calibration()["sensors"]["hand.L"]["orientation_offset"])
    assert np.degrees(rot.angle(mount)) == pytest.approx(90.0, abs=1.0)
    arm = rot.rotate(mount, [1.0, 0.0, 0.0])
    np.testing.assert_allclose(arm, [0.0, 0.0, -1.0], atol=1e-6)
    assert performer.duration_s == pytest.approx(2424 / performer.rate_hz)


def test_daz_channel_order_and_centimetres():
    performer = open_performer(f"bvh://{mocap('cmu_daz/16_15.bvh')}")
    assert performer.conversion == "daz"
    assert performer.scale == 0.01
    # SOURCES.md: lThigh->lShin 36.82, lShin->lFoot 45.41 units.
    assert performer.dims.thigh == pytest.approx(0.3682, abs=0.001)
    assert performer.dims.shank == pytest.approx(0.4541, abs=0.001)
    times = performer.frame_times()
    truth = performer.ground_truth(times)
    # A walk: the performer starts facing -Y and walks that way, feet on the floor.
    travel = truth.joints["waist"][-1] - truth.joints["waist"][0]
    assert travel[1] < -1.0 and abs(travel[0]) < 0.5 * abs(travel[1])
    lowest = np.minimum(truth.joints["ankle.L"][:, 2], truth.joints["ankle.R"][:, 2])
    assert np.median(lowest) == pytest.approx(performer.dims.ankle_height, abs=0.03)
    assert truth.contacts["foot.L~floor"].any() and not truth.contacts["foot.L~floor"].all()


def test_virtual_sensors_follow_the_skeleton():
    performer = open_performer(f"bvh://{mocap('cmu_max/131_01.bvh')}")
    assert performer.conversion == "max"
    times = np.linspace(0, performer.duration_s, 50)
    s = performer.sample(times)
    truth = performer.ground_truth(times)
    np.testing.assert_allclose(s.positions[:, 3], truth.joints["wrist.L"], atol=1e-12)
    np.testing.assert_allclose(s.positions[:, 1], truth.joints["neck"], atol=1e-12)
    # The max conversion's rest pose already hangs the arms: no extra hand reference turn.
    mount = np.array(performer.calibration()["sensors"]["hand.L"]["orientation_offset"])
    assert rot.angle(mount) < 1e-9
    # Sensor orientations are the joints' own: a unit quaternion per sample.
    np.testing.assert_allclose(np.linalg.norm(s.orientations, axis=-1), 1.0, atol=1e-9)


def test_bvh_url_errors():
    with pytest.raises(ValueError, match="bvh URL without a file path"):
        open_performer("bvh://?scale=1")
    with pytest.raises(ValueError, match="unknown bvh parameter 'fps'"):
        open_performer("bvh://x.bvh?fps=30")
    with pytest.raises(ValueError, match="drop_first='yes'"):
        open_performer("bvh://x.bvh?drop_first=yes")


@pytest.mark.parametrize(
    "scale, unit", [(1.0, "CMU ASF units"), (0.01 * 0.056444, "CMU ASF units"), (0.0254, "CMU ASF")]
)
def test_impossible_stature_names_the_unit_mistake(scale, unit):
    path = mocap("cmu_max/131_01.bvh")
    with pytest.raises(BvhError, match=rf"tall at scale={scale:g}.*outside 1-2.3 m.*{unit}"):
        open_performer(f"bvh://{path}?scale={scale}")


def test_hip_landmark_is_placed_from_the_hip_joint():
    # The same anatomical rule as the simulated body's, on this skeleton's own hip joint
    # (131_01's root sits well above its hip joints).
    performer = open_performer(f"bvh://{mocap('cmu_max/131_01.bvh')}")
    profile = performer.calibration()
    h = profile["height"]
    for side, sign in (("L", 1.0), ("R", -1.0)):
        hip = np.array(profile["offsets"][f"hip.{side}"])
        landmark = profile["landmarks"][f"LM-hip.{side}"]
        assert landmark["segment"] == "pelvis"
        expected = hip + np.array([sign * 0.045 * h, 0.0, 0.055 * h])
        np.testing.assert_allclose(landmark["offset"], expected, atol=1e-12)
        times = np.linspace(0, performer.duration_s, 20)
        truth = performer.ground_truth(times)
        gap = truth.landmarks[f"LM-hip.{side}"] - truth.joints[f"hip.{side}"]
        assert np.all(np.linalg.norm(gap, axis=-1) < 0.12 * h)
