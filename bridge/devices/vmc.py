"""VMC protocol (OSC over UDP): trackers, root and bones, converted to Blender axes.

Unity space is left-handed, Y up, metres, the character facing +Z with its right hand
along +X. Blender is right-handed, Z up, the character facing -Y with its right hand
along -X. So a Unity point (x, y, z) is Blender (-x, -z, y), and a Unity quaternion
(x, y, z, w) is Blender (w, x, z, -y) (the axis is a pseudo-vector: it picks up the
reflection's sign).

Messages used: ``/VMC/Ext/Root/Pos`` (s name, 7 f), ``/VMC/Ext/Tra/Pos`` (s serial, 7 f:
a tracker in world space), ``/VMC/Ext/Bone/Pos`` (s Unity humanoid bone, 7 f: local pose,
kept as received), ``/VMC/Ext/Blend/Val`` (s name, f value) + ``/VMC/Ext/Blend/Apply``,
``/VMC/Ext/T`` (f seconds), ``/VMC/Ext/OK`` (i loaded, ...). Unknown addresses are
ignored; malformed messages are dropped and counted.
"""

from __future__ import annotations

import math

from ...common.body import BODY_POINTS
from ...common.rotation_floats import (
    Quaternion,
    Vector,
    quat_conjugate,
    quat_multiply,
    quat_rotate,
)
from ..samples import ParserStats, Plausibility, TrackerLimits, TrackerRecord
from ..text import printable
from .osc import OscError, OscMessage, encode_bundle, encode_message, parse_packet

DEFAULT_PORT = 39539

# Unity humanoid bones (HumanBodyBones names) and their parents. Optional bones
# (UpperChest, Neck, shoulders, toes) may be missing from a packet: a bone whose parent
# was not sent hangs from the nearest ancestor that was, as in Unity's own hierarchy.
HUMANOID_PARENTS: dict[str, str | None] = {
    "Hips": None,
    "Spine": "Hips",
    "Chest": "Spine",
    "UpperChest": "Chest",
    "Neck": "UpperChest",
    "Head": "Neck",
    **{
        f"{side}{bone}": parent.format(side=side)
        for side in ("Left", "Right")
        for bone, parent in (
            ("Shoulder", "UpperChest"),
            ("UpperArm", "{side}Shoulder"),
            ("LowerArm", "{side}UpperArm"),
            ("Hand", "{side}LowerArm"),
            ("UpperLeg", "Hips"),
            ("LowerLeg", "{side}UpperLeg"),
            ("Foot", "{side}LowerLeg"),
            ("Toes", "{side}Foot"),
        )
    },
}


HUMANOID_POINTS: dict[str, str] = {
    "Hips": "waist",
    "Neck": "neck",
    "Head": "head",
    "LeftHand": "hand.L",
    "RightHand": "hand.R",
    "LeftFoot": "foot.L",
    "RightFoot": "foot.R",
}
"""The humanoid bone standing for each body point, for senders that send only bones."""
DEFAULT_POINTS: dict[str, str] = {
    **{name: name for name in BODY_POINTS},
    **HUMANOID_POINTS,
}
"""A VMC device's points when the config names none: trackers named after the body
points (as the emulator sends them) and the humanoid bones."""


def bone_world_poses(packet: VmcPacket) -> dict[str, tuple[Vector, Quaternion]]:
    """World poses (Blender axes) of the bones in ``packet`` by forward kinematics from
    the root through each bone's local pose (Bone/Pos is relative to the parent bone;
    Hips is relative to the root). The Unity -> Blender change of axes is a fixed
    reflection, so converting local poses first and chaining them after is exact."""
    root = packet.root or ((0.0, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0))
    world: dict[str, tuple[Vector, Quaternion]] = {}

    def solve(name: str, depth: int = 0) -> tuple[Vector, Quaternion]:
        if name in world:
            return world[name]
        parent = HUMANOID_PARENTS.get(name)
        while parent is not None and parent not in packet.bones:
            parent = HUMANOID_PARENTS.get(parent)
        base = root if parent is None or depth > len(HUMANOID_PARENTS) else solve(parent, depth + 1)
        local_p, local_q = packet.bones[name]
        offset = quat_rotate(base[1], local_p)
        pose = (
            (base[0][0] + offset[0], base[0][1] + offset[1], base[0][2] + offset[2]),
            quat_multiply(base[1], local_q),
        )
        world[name] = pose
        return pose

    for name in packet.bones:
        solve(name)
    return world


def assembled_poses(
    packet: VmcPacket, plausibility: Plausibility
) -> dict[str, tuple[Vector, Quaternion]]:
    """:func:`bone_world_poses` of ``packet`` that pass the limits (``LIMITS``) as
    assembled: every link of a chain may be in range while the point it makes is not
    (root, hips and hand each 45 m along put the hand at 135 m), and each link may move
    under the step limit while the point moves three times as far. A bone outside the
    working range, or jumping from its last assembled pose, is left out and counted in
    the parser's ``stats`` (``plausibility``: the parser's own checker)."""
    poses = {}
    for name, (position, orientation) in bone_world_poses(packet).items():
        if math.isfinite(sum(position)) and math.hypot(*position) > LIMITS.max_range_m:
            plausibility.stats.count_rejected("assembled bone outside the working range")
            continue
        record = plausibility.check(
            TrackerRecord(0, position, orientation, " "), key=("assembled", name)
        )
        if record is not None:
            poses[name] = (record.position, record.orientation)
    return poses


def unity_to_blender_position(x: float, y: float, z: float) -> Vector:
    return (-x, -z, y)


def unity_to_blender_quaternion(x: float, y: float, z: float, w: float) -> Quaternion:
    """Unity (x, y, z, w) -> Blender (w, x, y, z)."""
    return (w, x, z, -y)


def blender_to_unity_position(x: float, y: float, z: float) -> tuple[float, float, float]:
    return (-x, z, -y)


def blender_to_unity_quaternion(q: Quaternion) -> tuple[float, float, float, float]:
    """Blender (w, x, y, z) -> Unity (x, y, z, w)."""
    w, x, y, z = q
    return (x, -z, y, w)


class VmcPacket:
    """What one datagram said, already in Blender axes."""

    __slots__ = ("blend", "bones", "ok", "root", "time_s", "trackers")

    def __init__(self) -> None:
        self.trackers: dict[str, TrackerRecord] = {}
        self.bones: dict[str, tuple[Vector, Quaternion]] = {}
        self.root: tuple[Vector, Quaternion] | None = None
        self.blend: dict[str, float] = {}
        self.time_s: float | None = None
        self.ok: bool | None = None


def _pose(args: tuple, address: str) -> tuple[str, Vector, Quaternion]:
    """(name, position, orientation) in Blender axes, the quaternion as sent (not yet
    normalised: the plausibility check wants to see its length)."""
    if len(args) < 8 or not isinstance(args[0], str):
        raise OscError(f"{address} needs (s name, f px py pz qx qy qz qw); got {len(args)} args")
    values = args[1:8]
    if not all(isinstance(v, float) for v in values):
        raise OscError(f"{address} has a non-float pose value")
    px, py, pz, qx, qy, qz, qw = values
    position = unity_to_blender_position(px, py, pz)
    orientation = unity_to_blender_quaternion(qx, qy, qz, qw)
    return args[0], position, orientation


LIMITS = TrackerLimits(max_range_m=50.0, max_step_m=1.0, max_turn_deg=120.0, unit_tolerance=0.05)
"""A VMC pose: within 50 m of the origin (a room, a stage), at most 1 m and 120 degrees
between two frames of one tracker or bone (60 frames/s), a unit quaternion."""
MAX_NAMES = 256
"""Trackers, bones or blend shapes one frame may name (VRM has about 60 blend shapes):
a sender naming more is refused, so memory fed from the network stays bounded. Blend
shapes wait for their Apply (at most this many names), and a frame holds one Apply's: a
second Apply before OK or T ends the frame, as a pose sent again does."""
FRAME_ADDRESSES = ("/VMC/Ext/OK", "/VMC/Ext/T")
POSE_ADDRESSES = {
    "/VMC/Ext/Tra/Pos": "trackers",
    "/VMC/Ext/Bone/Pos": "bones",
    "/VMC/Ext/Root/Pos": "root",
}


class VmcParser:
    """Parses VMC datagrams into frames; every bad datagram or message is dropped and
    counted, and every implausible pose or blend value refused and counted.

    Frames: a bundle is one frame as senders send it; messages sent one per datagram
    gather into a frame that is complete when ``/VMC/Ext/OK`` or ``/VMC/Ext/T`` (the
    first messages of each frame) arrives, or when a tracker or bone already in it
    arrives again. A datagram that adds no pose and no blend shapes makes no frame, so
    junk never clocks frames by itself.
    """

    def __init__(self) -> None:
        self.stats = ParserStats()
        self.plausibility = Plausibility(self.stats, tracker=LIMITS)  # also as assembled
        self._pending = VmcPacket()
        self._pending_blend: dict[str, float] = {}

    @property
    def blend_names_waiting(self) -> int:
        """Blend-shape values received but not yet applied (an Apply takes them into
        the frame); never more than :data:`MAX_NAMES`."""
        return len(self._pending_blend)

    @property
    def blend_names_in_frame(self) -> int:
        """Blend-shape names in the frame being gathered; never more than
        :data:`MAX_NAMES`."""
        return len(self._pending.blend)

    def feed_datagram(self, datagram: bytes) -> list[VmcPacket]:
        """Every frame this datagram completes (usually none or one)."""
        self.stats.bytes_seen += len(datagram)
        try:
            messages = parse_packet(datagram)
        except (OscError, UnicodeDecodeError):
            self.stats.count_error("malformed packet", len(datagram))
            return []
        complete: list[VmcPacket] = []
        for message in messages:
            if message.address in FRAME_ADDRESSES:
                self._complete(complete)
            try:
                self._apply(message, complete)
            except (OscError, ValueError):
                self.stats.count_error(f"bad {printable(message.address, 64)}")
        if datagram[:8] == b"#bundle\0":
            self._complete(complete)
        return complete

    def _complete(self, out: list[VmcPacket]) -> None:
        packet = self._pending
        if packet.trackers or packet.bones or packet.root or packet.blend:
            self.stats.records += len(packet.trackers) + len(packet.bones)
            out.append(packet)
            self._pending = VmcPacket()

    def _apply(self, message: OscMessage, complete: list) -> None:
        address, args = message
        pose_table = POSE_ADDRESSES.get(address)
        if pose_table is not None:
            name, position, orientation = _pose(args, address)
            packet = self._pending
            table = getattr(packet, pose_table) if pose_table != "root" else None
            if (packet.root is not None) if table is None else (name in table):
                # The same pose again: the sender's frame ended without OK or T.
                self._complete(complete)
                packet = self._pending
                table = getattr(packet, pose_table) if pose_table != "root" else None
            if table is not None and len(table) >= MAX_NAMES:
                raise OscError(f"{address}: more than {MAX_NAMES} names in one frame")
            record = self.plausibility.check(
                TrackerRecord(0, position, orientation, " "), key=(pose_table, name)
            )
            if record is None:
                return
            if pose_table == "trackers":
                table[name] = record
            elif pose_table == "bones":
                table[name] = (record.position, record.orientation)
            else:
                packet.root = (record.position, record.orientation)
            return
        packet = self._pending
        if address == "/VMC/Ext/Blend/Val":
            if len(args) < 2 or not isinstance(args[0], str) or not isinstance(args[1], float):
                raise OscError(f"{address} needs (s name, f value)")
            name, value = args[0], args[1]
            if not math.isfinite(value) or not 0.0 <= value <= 1.0:
                self.stats.count_rejected("blend value outside 0..1")
                return
            if name not in self._pending_blend and len(self._pending_blend) >= MAX_NAMES:
                raise OscError(f"{address}: more than {MAX_NAMES} blend shapes before an Apply")
            self._pending_blend[name] = value
        elif address == "/VMC/Ext/Blend/Apply":
            if packet.blend and self._pending_blend:
                # Applied again: the sender's frame ended without OK or T (as a pose sent
                # again says), so one frame never gathers more than one Apply's names.
                self._complete(complete)
                packet = self._pending
            packet.blend.update(self._pending_blend)
            self._pending_blend.clear()
        elif address == "/VMC/Ext/T":
            if args and isinstance(args[0], float) and math.isfinite(args[0]):
                packet.time_s = args[0]
        elif address == "/VMC/Ext/OK" and args and isinstance(args[0], int):
            packet.ok = args[0] == 1
        # Anything else is another VMC extension this bridge does not use.


def encode_frame(
    trackers: dict[str, tuple[Vector, Quaternion]],
    *,
    time_s: float,
    blend: dict[str, float] | None = None,
    root: tuple[Vector, Quaternion] = ((0.0, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0)),
    bones: dict[str, tuple[Vector, Quaternion]] | None = None,
) -> bytes:
    """One VMC bundle as a performer app sends it: OK, time, root, trackers, blend shapes.
    Positions in metres, Blender axes; quaternions (w, x, y, z), Blender axes."""

    def pose(address: str, name: str, position: Vector, orientation: Quaternion) -> bytes:
        px, py, pz = blender_to_unity_position(*position)
        qx, qy, qz, qw = blender_to_unity_quaternion(orientation)
        values = (float(px), float(py), float(pz), float(qx), float(qy), float(qz), float(qw))
        return encode_message(address, name, *values)

    messages = [encode_message("/VMC/Ext/OK", 1), encode_message("/VMC/Ext/T", float(time_s))]
    messages.append(pose("/VMC/Ext/Root/Pos", "root", *root))
    for name, (position, orientation) in trackers.items():
        messages.append(pose("/VMC/Ext/Tra/Pos", name, position, orientation))
    for name, (position, orientation) in (bones or {}).items():
        messages.append(pose("/VMC/Ext/Bone/Pos", name, position, orientation))
    if blend:
        for name, value in blend.items():
            messages.append(encode_message("/VMC/Ext/Blend/Val", name, float(value)))
        messages.append(encode_message("/VMC/Ext/Blend/Apply"))
    return encode_bundle(messages)


def local_pose(
    parent: tuple[Vector, Quaternion], child: tuple[Vector, Quaternion]
) -> tuple[Vector, Quaternion]:
    """``child``'s pose relative to ``parent`` (both world poses), as Bone/Pos carries it."""
    inverse = quat_conjugate(parent[1])
    d = (child[0][0] - parent[0][0], child[0][1] - parent[0][1], child[0][2] - parent[0][2])
    return quat_rotate(inverse, d), quat_multiply(inverse, child[1])
