"""Fault injection for emulated devices: noise, lost bytes, truncated records, vanishing.

Rates are probabilities: ``noise`` per byte (a random byte inserted before it), ``drop``
per byte (the byte lost), ``truncate`` per record (cut at a random point), ``flip`` per
byte (one of its bits inverted: framing survives, the value does not). Deterministic
for a given seed so that a failing test can be replayed.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class Faults:
    noise: float = 0.0
    drop: float = 0.0
    truncate: float = 0.0
    flip: float = 0.0
    vanish_s: float = 0.0  # how long the device disappears
    vanish_at_s: float = 2.0  # after how long it first disappears
    vanish_every_s: float = 0.0  # 0: once; otherwise it disappears again this often
    seed: int = 0
    rng: np.random.Generator = field(init=False, repr=False)
    injected: dict[str, int] = field(default_factory=dict)

    def __post_init__(self) -> None:
        for name in ("noise", "drop", "truncate", "flip"):
            value = getattr(self, name)
            if not 0.0 <= value <= 1.0:
                raise ValueError(f"--{name} {value} is not a rate; expected 0..1")
        if self.vanish_s < 0:
            raise ValueError(f"--vanish {self.vanish_s} must be seconds >= 0")
        self.rng = np.random.default_rng(self.seed)
        self.injected = {"noise": 0, "drop": 0, "truncate": 0, "flip": 0, "vanish": 0}

    @property
    def active(self) -> bool:
        return bool(self.noise or self.drop or self.truncate or self.flip)

    def apply(self, record: bytes) -> bytes:
        """``record`` as it reaches the host through a faulty line."""
        if not self.active or not record:
            return record
        rng = self.rng
        if self.truncate and rng.random() < self.truncate:
            record = record[: int(rng.integers(0, len(record)))]
            self.injected["truncate"] += 1
        if self.drop:
            keep = rng.random(len(record)) >= self.drop
            dropped = len(record) - int(keep.sum())
            if dropped:
                record = bytes(np.frombuffer(record, np.uint8)[keep])
                self.injected["drop"] += dropped
        if self.flip:
            flips = rng.random(len(record)) < self.flip
            count = int(flips.sum())
            if count:
                data = np.frombuffer(record, np.uint8).copy()
                bits = rng.integers(0, 8, count).astype(np.uint8)
                data[flips] ^= (np.uint8(1) << bits).astype(np.uint8)
                record = data.tobytes()
                self.injected["flip"] += count
        if self.noise:
            inserts = rng.random(len(record)) < self.noise
            count = int(inserts.sum())
            if count:
                out = bytearray()
                noise = rng.integers(0, 256, count, dtype=np.uint8)
                k = 0
                for byte, insert in zip(record, inserts, strict=True):
                    if insert:
                        out.append(int(noise[k]))
                        k += 1
                    out.append(byte)
                record = bytes(out)
                self.injected["noise"] += count
        return record

    def vanished(self, elapsed_s: float) -> bool:
        """Whether the device is unplugged ``elapsed_s`` after the emulator started."""
        if self.vanish_s <= 0 or elapsed_s < self.vanish_at_s:
            return False
        since = elapsed_s - self.vanish_at_s
        if self.vanish_every_s > 0:
            since %= self.vanish_every_s
        elif since >= self.vanish_s:
            return False
        return since < self.vanish_s
