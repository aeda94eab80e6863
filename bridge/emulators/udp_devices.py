"""FreeD and VMC senders over UDP, as a camera head or a VMC performer app sends them."""

from __future__ import annotations

import socket
import threading
import time

from ...common.body import BODY_POINTS
from ..devices import freed, vmc
from .base import PoseSource, emulator_rate
from .faults import Faults


class UdpEmulator:
    """Sends one datagram per sample to ``address`` at ``rate_hz`` (in real time unless the
    motion plays at speed=max). ``--drop`` loses whole datagrams, ``--noise``,
    ``--truncate`` and ``--flip`` damage them, ``--vanish`` stops sending for a while;
    every one is counted in ``faults.injected`` (a lost datagram is one ``drop``)."""

    device = "udp"
    default_rate_hz = 50.0
    camera = False  # True: driven by the camera operator (sim://camera), not a performer

    def __init__(
        self,
        address: tuple[str, int],
        motion,
        *,
        faults: Faults | None = None,
        rate_hz: float | None = None,
    ) -> None:
        self.address = address
        self.motion = motion
        self.faults = faults or Faults()
        self.rate_hz = emulator_rate(rate_hz, self.default_rate_hz)
        self.realtime = bool(getattr(motion, "realtime", True))
        self.sent = 0
        self.sample_index = 0
        family = socket.AF_INET6 if ":" in address[0] else socket.AF_INET
        self.socket = socket.socket(family, socket.SOCK_DGRAM)

    @classmethod
    def cli_options(cls, points: list[int], bones: bool) -> dict:
        """Keyword arguments of this emulator that ``lucy-bridge emulate`` derives from
        its ``--points`` (body point indices) and ``--bones`` (none by default)."""
        return {}

    def datagram(self, k: int) -> bytes:
        raise NotImplementedError

    def run(self, stop: threading.Event, duration_s: float | None = None) -> None:
        start = time.monotonic()
        try:
            while not stop.is_set():
                k = self.sample_index
                if duration_s is not None and k / self.rate_hz > duration_s:
                    break
                if self.realtime:
                    delay = start + k / self.rate_hz - time.monotonic()
                    if delay > 0:
                        stop.wait(delay)
                elif k % 64 == 63:
                    time.sleep(0.0005)  # a receiver's socket buffer is finite
                self.sample_index += 1
                if self.faults.vanished(time.monotonic() - start):
                    continue
                data = self.datagram(k)
                if self.faults.drop and self.faults.rng.random() < self.faults.drop:
                    self.faults.injected["drop"] += 1
                    continue
                if self.faults.noise or self.faults.truncate or self.faults.flip:
                    damage = Faults(
                        noise=self.faults.noise,
                        truncate=self.faults.truncate,
                        flip=self.faults.flip,
                        seed=int(self.faults.rng.integers(1 << 31)),
                    )
                    data = damage.apply(data)
                    for name in ("noise", "truncate", "flip"):
                        self.faults.injected[name] += damage.injected[name]
                try:
                    self.socket.sendto(data, self.address)
                    self.sent += 1
                except OSError:
                    pass  # nobody listening yet (ICMP port unreachable): keep sending
        finally:
            self.socket.close()


class FreedUdpEmulator(UdpEmulator):
    """A camera head: FreeD D1 per video field, driven by ``sim://camera``."""

    device = "freed"
    default_rate_hz = 50.0
    camera = True

    def datagram(self, k: int) -> bytes:
        t = k / self.rate_hz
        return freed.encode_d1(self.motion.sample([t]).record(0, self.motion.camera_id))


class VmcUdpEmulator(UdpEmulator):
    """A VMC performer app: one bundle per frame with a tracker per body point (tracker
    serial = body point name) and the strain channels as blend shapes."""

    device = "vmc"
    default_rate_hz = 60.0

    @classmethod
    def cli_options(cls, points: list[int], bones: bool) -> dict:
        return {"points": points, "bones": bones}

    def __init__(
        self, *args, points: list[int] | None = None, bones: bool = False, **kwargs
    ) -> None:
        super().__init__(*args, **kwargs)
        self.points = points if points is not None else list(range(len(BODY_POINTS)))
        self.bones = bones
        self._poses = PoseSource(self.motion, self.rate_hz)

    def datagram(self, k: int) -> bytes:
        positions, orientations, valid, strain = self._poses.at(k)
        world = {
            BODY_POINTS[p]: (tuple(map(float, positions[p])), tuple(map(float, orientations[p])))
            for p in self.points
            if valid[p]
        }
        blend = {f"strain{i}": float(v) for i, v in enumerate(strain)}
        if not self.bones:
            return vmc.encode_frame(world, time_s=self._poses.time_of(k), blend=blend)
        return vmc.encode_frame(
            {}, time_s=self._poses.time_of(k), blend=blend, bones=humanoid_locals(world)
        )


IDENTITY_POSE = ((0.0, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0))


def humanoid_locals(world: dict) -> dict:
    """Bone/Pos local poses of a humanoid whose Hips, Neck, Head, hands and feet sit at the
    given body points' world poses; the bones between them are identity (zero length), so
    the receiver's forward kinematics has real chains to walk."""
    hips = world.get("waist", IDENTITY_POSE)
    bones = {"Hips": hips, "Spine": IDENTITY_POSE, "Chest": IDENTITY_POSE}
    if "neck" in world:
        bones["Neck"] = vmc.local_pose(hips, world["neck"])
        if "head" in world:
            bones["Head"] = vmc.local_pose(world["neck"], world["head"])
    elif "head" in world:
        bones["Head"] = vmc.local_pose(hips, world["head"])
    for side, suffix in (("Left", "L"), ("Right", "R")):
        for chain, end, point in (
            (("Shoulder", "UpperArm", "LowerArm"), "Hand", f"hand.{suffix}"),
            (("UpperLeg", "LowerLeg"), "Foot", f"foot.{suffix}"),
        ):
            if point not in world:
                continue
            for bone in chain:
                bones[side + bone] = IDENTITY_POSE
            bones[side + end] = vmc.local_pose(hips, world[point])
    return bones
