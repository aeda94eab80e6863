"""The frame publisher: one UDP datagram per frame to loopback (default) or a multicast
group, and optionally the same datagram appended to a take."""

from __future__ import annotations

import time

from ..common import wire
from ..common.take import TakeError, TakeWriter
from .transports import udp


class Publisher:
    def __init__(
        self,
        address: str = "127.0.0.1",
        port: int = wire.DEFAULT_PORT,
        *,
        ttl: int = 1,
        take: TakeWriter | None = None,
    ) -> None:
        self.destination = (address, port)
        self.socket = udp.open_sender(address, port, ttl=ttl)
        self.take = take
        self.sent = 0
        self.send_errors = 0
        self.refused: dict[str, int] = {}  # frames the encoder refused, by reason
        self.last_latency_ns = 0
        # Called with the TakeError when the take cannot be written (a full disk): the
        # take stops, the frames go on being sent.
        self.on_take_failed = None

    def publish(self, frame: wire.Frame, *, live: bool = True) -> bytes:
        """Encode, send and record one frame; returns the datagram (empty when the
        encoder refused the frame: counted in :attr:`refused`, neither sent nor recorded)."""
        frame.sent_time_ns = time.monotonic_ns()
        try:
            datagram = wire.encode(frame)
        except (wire.WireError, OverflowError) as error:
            # OverflowError: a finite value beyond float32 (the assembler refuses them;
            # a frame that slipped by must not kill the clock's thread).
            reason = str(error)
            self.refused[reason] = self.refused.get(reason, 0) + 1
            return b""
        if live:
            try:
                self.socket.sendto(datagram, self.destination)
                self.sent += 1
            except OSError:
                # Nobody listening (ICMP unreachable on loopback) must not stop the bridge.
                self.send_errors += 1
        if self.take is not None:
            try:
                self.take.append_frame(datagram)
            except TakeError as error:
                self.take = None
                if self.on_take_failed is not None:
                    self.on_take_failed(error)
        return datagram

    def close(self) -> None:
        self.socket.close()
