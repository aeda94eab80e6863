"""The live receiver tests' fixture. It imports the project only inside the fixture: the
Blender-side run loads every conftest.py too, and must not load ``lucy_live`` under the
name the pure side uses (helpers live in ``helpers.py``, imported by the test files)."""

from __future__ import annotations

import pytest


@pytest.fixture
def sender_to():
    """``sender_to(port)``: a plain UDP sender on loopback, closed after the test."""
    from .helpers import Sender

    senders = []

    def make(port: int) -> Sender:
        sender = Sender(port)
        senders.append(sender)
        return sender

    yield make
    for sender in senders:
        sender.close()
